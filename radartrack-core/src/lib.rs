#![doc = include_str!("../README.md")]

mod cloud;
mod doppler;
mod dsp;
mod estimate;
pub mod phase;
mod pipeline;

pub use crate::{
    cloud::Point,
    doppler::{
        DopplerEgo, DopplerParams, EgoVelocity, NoEstimate, PointClass, SplitCounts,
        rep103_from_radar, split_kde, split_mad,
    },
    dsp::{
        AzimuthElement, CfarMode, CfarParams, DspError, DspOutput, DspParams, DspPlan,
        HANN_COHERENT_GAIN, RangeCube,
    },
    estimate::{SpeedEstimate, radar_to_rep103, radar_to_rep103_covariance},
    phase::{
        PhaseEstimator, PhaseMethod, PhaseNoEstimate, PhaseOptions, PhaseSpeed, StaticReflector,
    },
    pipeline::{Estimators, Pipeline, PipelineOptions},
};
