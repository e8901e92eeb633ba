//! The derived figures of a configuration, as `radartrack info` reports them.

use radar_hal::RadarConfig;

/// What a configuration yields, in SI units.
///
/// Velocity figures follow TI's convention (wavelength at the ramp's start frequency), which is what
/// TI's tools, the RadarTrack paper and `shared/fixtures/README.md` quote; the `*_centre_*` fields
/// give them at the centre of the sampled band, the wavelength the physics uses
/// ([`RadarConfig::wavelength_m`]).
///
/// # Examples
///
/// ```
/// let f = iwr1843_config::Figures::of(&radar_hal::RadarConfig::radartrack());
/// assert_eq!(f.frame_bytes, 2_236_416);
/// assert!((f.max_velocity_mps - 4.5).abs() < 0.01);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Figures {
    /// Range resolution, m.
    pub range_resolution_m: f64,
    /// Maximum range (complex baseband), m.
    pub max_range_m: f64,
    /// Radial-velocity resolution at the start-frequency wavelength, m/s.
    pub velocity_resolution_mps: f64,
    /// Maximum unambiguous radial speed at the start-frequency wavelength, m/s.
    pub max_velocity_mps: f64,
    /// Radial-velocity resolution at the sampled band's centre wavelength, m/s.
    pub velocity_resolution_centre_mps: f64,
    /// Maximum unambiguous radial speed at the sampled band's centre wavelength, m/s.
    pub max_velocity_centre_mps: f64,
    /// Idle plus ramp time of one chirp, s.
    pub chirp_period_s: f64,
    /// Time between two chirps of the same TX, s.
    pub loop_period_s: f64,
    /// Chirps per frame.
    pub chirps_per_frame: usize,
    /// Bytes per frame on the wire.
    pub frame_bytes: usize,
    /// Average data rate, bit/s.
    pub data_rate_bps: f64,
}

impl Figures {
    /// The figures of `config`.
    pub fn of(config: &RadarConfig) -> Self {
        Self {
            range_resolution_m: config.range_resolution_m(),
            max_range_m: config.max_range_m(),
            velocity_resolution_mps: config.nominal_velocity_resolution_mps(),
            max_velocity_mps: config.nominal_max_radial_velocity_mps(),
            velocity_resolution_centre_mps: config.velocity_resolution_mps(),
            max_velocity_centre_mps: config.max_radial_velocity_mps(),
            chirp_period_s: config.chirp_period_s(),
            loop_period_s: config.loop_period_s(),
            chirps_per_frame: config.chirps_per_frame(),
            frame_bytes: config.frame_bytes(),
            data_rate_bps: config.data_rate_bps(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{testutil::radartrack_cfg, to_radar_config};

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    #[test]
    fn radartrack_figures_agree_with_the_fixtures_readme() {
        let f = Figures::of(&to_radar_config(&radartrack_cfg()).unwrap());
        assert!(close(f.range_resolution_m, 0.0429, 0.002) && close(f.max_range_m, 10.99, 0.001));
        assert!(
            close(f.velocity_resolution_mps, 0.0496, 0.002)
                && close(f.max_velocity_mps, 4.5, 0.002)
        );
        assert!(f.max_velocity_centre_mps < f.max_velocity_mps);
        assert!(close(f.chirp_period_s, 72e-6, 1e-9) && close(f.loop_period_s, 216e-6, 1e-9));
        assert_eq!((f.chirps_per_frame, f.frame_bytes), (546, 2_236_416));
        assert!(close(f.data_rate_bps, 22.4e6 * 8.0, 0.002));
    }

    #[test]
    fn figures_serialise_with_the_info_json_keys() {
        let text = serialised(&Figures::of(&radar_hal::RadarConfig::radartrack()));
        for key in [
            "range_resolution_m",
            "max_range_m",
            "velocity_resolution_mps",
            "max_velocity_mps",
            "chirp_period_s",
            "loop_period_s",
            "frame_bytes",
            "data_rate_bps",
        ] {
            assert!(text.contains(&format!("{key} = ")), "{key} missing from {text}");
        }
    }

    /// The struct through serde (TOML, the serialiser this crate already has).
    fn serialised(f: &Figures) -> String {
        toml::to_string(f).unwrap()
    }
}
