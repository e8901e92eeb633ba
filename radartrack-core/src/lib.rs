#![doc = include_str!("../README.md")]

mod cloud;
mod doppler;
mod dsp;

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
};
