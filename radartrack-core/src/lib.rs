#![doc = include_str!("../README.md")]

mod estimate;

pub use crate::estimate::{SpeedEstimate, radar_to_rep103, radar_to_rep103_covariance};
