#![doc = include_str!("../README.md")]

mod cloud;
mod doppler;
mod dsp;
mod estimate;
pub mod phase;

pub use crate::{
    cloud::Point,
    doppler::{
        DopplerEgo, DopplerParams, EgoVelocity, NoEstimate, PointClass, SplitCounts,
        rep103_from_radar, split_kde, split_mad,
    },
    dsp::{
        AzimuthElement, CfarParams, DopplerCube, DspError, DspOutput, DspParams, DspPlan,
        ELEMENT_SPACING_M, HANN_COHERENT_GAIN, RangeCube,
    },
    estimate::{SpeedEstimate, radar_to_rep103, radar_to_rep103_covariance},
    phase::{PhaseEstimator, PhaseMethod, PhaseNoEstimate, PhaseOptions, PhaseSpeed, StaticReflector},
};
