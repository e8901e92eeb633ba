//! The derived figures of a configuration, as `radartrack info` reports them.

use radar_hal::RadarConfig;

/// What a configuration yields, in SI units: the figures `radartrack info` prints, under the keys of its
/// `--json` output.
///
/// The names follow [`RadarConfig`]: velocity figures without a prefix use the wavelength at the centre of
/// the sampled band ([`RadarConfig::wavelength_m`]), the one the range-FFT phase responds to and the
/// physics uses; the `nominal_*` ones use the wavelength at the ramp's start frequency, TI's convention,
/// which TI's tools, the RadarTrack paper and `shared/fixtures/README.md` quote.
///
/// # Examples
///
/// ```
/// let f = iwr1843_config::Figures::of(&radar_hal::RadarConfig::radartrack());
/// assert_eq!(f.frame_bytes, 2_236_416);
/// assert!((f.nominal_max_velocity_mps - 4.5).abs() < 0.01);
/// assert!(f.max_velocity_mps < f.nominal_max_velocity_mps); // 79.1 GHz at the band centre, not 77 GHz
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Figures {
    /// Range resolution, m.
    pub range_resolution_m: f64,
    /// Maximum range (complex baseband), m.
    pub max_range_m: f64,
    /// Radial-velocity resolution at the sampled band's centre wavelength, m/s.
    pub velocity_resolution_mps: f64,
    /// Maximum unambiguous radial speed at the sampled band's centre wavelength, m/s.
    pub max_velocity_mps: f64,
    /// Radial-velocity resolution at the start-frequency wavelength (TI's figure), m/s.
    pub nominal_velocity_resolution_mps: f64,
    /// Maximum unambiguous radial speed at the start-frequency wavelength (TI's figure), m/s.
    pub nominal_max_velocity_mps: f64,
    /// Wavelength at the centre of the sampled band, m.
    pub wavelength_m: f64,
    /// Wavelength at the ramp's start frequency, m.
    pub nominal_wavelength_m: f64,
    /// Idle plus ramp time of one chirp, s.
    pub chirp_period_s: f64,
    /// Time between two chirps of the same TX, s.
    pub loop_period_s: f64,
    /// Time from one frame's start to the next, s.
    pub frame_period_s: f64,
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
            velocity_resolution_mps: config.velocity_resolution_mps(),
            max_velocity_mps: config.max_radial_velocity_mps(),
            nominal_velocity_resolution_mps: config.nominal_velocity_resolution_mps(),
            nominal_max_velocity_mps: config.nominal_max_radial_velocity_mps(),
            wavelength_m: config.wavelength_m(),
            nominal_wavelength_m: config.nominal_wavelength_m(),
            chirp_period_s: config.chirp_period_s(),
            loop_period_s: config.loop_period_s(),
            frame_period_s: config.frame_period_s,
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
            close(f.nominal_velocity_resolution_mps, 0.0496, 0.002)
                && close(f.nominal_max_velocity_mps, 4.5, 0.002)
        );
        // The sampled band of this profile is centred at 79.1 GHz, 2.1 GHz above the 77 GHz start.
        assert!(close(f.nominal_wavelength_m / f.wavelength_m, 79.1 / 77.0, 0.002));
        assert!(close(f.max_velocity_mps / f.nominal_max_velocity_mps, 77.0 / 79.1, 0.002));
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
            "nominal_velocity_resolution_mps",
            "nominal_max_velocity_mps",
            "wavelength_m",
            "nominal_wavelength_m",
            "chirp_period_s",
            "loop_period_s",
            "frame_period_s",
            "chirps_per_frame",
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
