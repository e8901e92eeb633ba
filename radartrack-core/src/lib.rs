#![doc = include_str!("../README.md")]

pub mod phase;

pub use crate::phase::{
    PhaseEstimator, PhaseMethod, PhaseNoEstimate, PhaseOptions, PhaseSpeed, StaticReflector,
};
