//! Configurations described by what a person wants (resolutions, ranges, speeds, frame rate)
//! rather than by registers.

use radar_hal::{IqOrder, RadarConfig, SPEED_OF_LIGHT_MPS, SampleFormat};

use crate::{
    CfgFile, ConvertError, Firmware, Violation, from_radar_config,
    validate::{
        self,
        chip::{INTER_FRAME_S, LOOPS, MAX_IF_BANDWIDTH_HZ, MAX_SLOPE_HZ_PER_S},
    },
};

/// Why a [`Profile`] cannot become a configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// The TOML text is malformed or has unknown or mistyped keys.
    #[error("profile TOML: {0}")]
    Toml(String),
    /// A wish is not a usable number.
    #[error("{field} = {value}: {expected}")]
    Invalid {
        /// The key.
        field: &'static str,
        /// Its value.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A wish cannot be met on the IWR1843 together with the others.
    #[error("cannot meet {wish}: {reason}")]
    Unmet {
        /// The key of the wish.
        wish: &'static str,
        /// Why, with the numbers.
        reason: String,
    },
    /// The configuration meets every wish but breaks a limit of the chosen firmware.
    #[error("the {firmware} firmware cannot run it: {}", violations.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Firmware {
        /// The firmware.
        firmware: Firmware,
        /// The limits broken.
        violations: Vec<Violation>,
    },
    /// The configuration has no `.cfg` spelling.
    #[error(transparent)]
    Convert(#[from] ConvertError),
}

fn default_tx() -> Vec<u8> {
    vec![0, 2, 1]
}

fn default_rx() -> Vec<u8> {
    vec![0, 1, 2, 3]
}

/// What a person asks of the radar, in a TOML file.
///
/// The generator picks the fewest ADC samples, the lowest whole-100-ksps ADC rate and the fewest loops
/// that meet every wish. Velocity wishes hold under both wavelength conventions: the resolution at
/// TI's start-frequency wavelength (the larger, so the stricter) and the maximum speed at the
/// sampled band's centre wavelength (the smaller, so the stricter).
///
/// # Examples
///
/// ```
/// use iwr1843_config::{Firmware, Profile};
/// let profile = Profile::from_toml(r#"
///     firmware = "studio-cli"
///     range_resolution_m = 0.0429
///     max_range_m = 10.9
///     max_radial_speed_mps = 4.3
///     velocity_resolution_mps = 0.0496
///     frame_rate_hz = 10
///     sample_rate_ksps = 4400
/// "#)?;
/// let config = profile.to_radar_config()?;
/// assert_eq!((config.samples_per_chirp, config.loops_per_frame), (256, 182));
/// let cfg = profile.to_cfg()?;
/// assert!(iwr1843_config::validate(&cfg, Firmware::StudioCli).is_empty());
/// # Ok::<(), iwr1843_config::ProfileError>(())
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// The firmware the configuration is for (`demo`, `studio-cli` or `raw`).
    #[serde(default)]
    pub firmware: Firmware,
    /// Wanted range resolution, m (at most).
    pub range_resolution_m: f64,
    /// Wanted maximum range, m (at least).
    pub max_range_m: f64,
    /// Wanted maximum unambiguous radial speed, m/s (at least).
    pub max_radial_speed_mps: f64,
    /// Wanted radial-velocity resolution, m/s (at most).
    pub velocity_resolution_mps: f64,
    /// Frames per second.
    pub frame_rate_hz: f64,
    /// TX antennas (0 = TX1 … 2 = TX3) in transmit order; default TX1, TX3, TX2.
    #[serde(default = "default_tx")]
    pub tx: Vec<u8>,
    /// RX channels (0..=3); default all four.
    #[serde(default = "default_rx")]
    pub rx: Vec<u8>,
    /// Ramp start frequency, GHz; default 77.
    #[serde(default)]
    pub start_freq_ghz: Option<f64>,
    /// ADC rate, ksps; chosen when absent.
    #[serde(default)]
    pub sample_rate_ksps: Option<u32>,
    /// Idle time between chirps, µs; default 7.
    #[serde(default)]
    pub idle_time_us: Option<f64>,
    /// ADC start time after the ramp start, µs; default 6.
    #[serde(default)]
    pub adc_start_time_us: Option<f64>,
}

/// Ramp time kept after the last ADC sample before the ramp end is rounded up to whole µs.
const RAMP_MARGIN_S: f64 = 0.5e-6;
/// Slowest ADC rate, sps.
const MIN_RATE_SPS: u32 = 2_000_000;
/// Step of the ADC rate search, sps.
const RATE_STEP_SPS: u32 = 100_000;

impl Profile {
    /// Parses a profile from TOML text.
    ///
    /// # Errors
    ///
    /// [`ProfileError::Toml`] naming the key or line that is wrong.
    pub fn from_toml(text: &str) -> Result<Self, ProfileError> {
        toml::from_str(text)
            .map_err(|e| ProfileError::Toml(e.to_string().trim_end().replace('\n', " ")))
    }

    /// Reads a profile from a TOML file (at most 1 MiB).
    ///
    /// # Errors
    ///
    /// [`Error::Read`](crate::Error::Read) naming the file, or [`Error::Profile`](crate::Error::Profile).
    pub fn read(path: impl AsRef<std::path::Path>) -> Result<Self, crate::Error> {
        let bytes = crate::error::read_small_file("profile", path.as_ref())?;
        let text =
            String::from_utf8(bytes).map_err(|_| ProfileError::Toml("not UTF-8 text".into()))?;
        Ok(Self::from_toml(&text)?)
    }

    /// The profile as TOML text.
    ///
    /// # Errors
    ///
    /// [`ProfileError::Toml`] if a value cannot be written (a non-finite number).
    pub fn to_toml(&self) -> Result<String, ProfileError> {
        toml::to_string(self).map_err(|e| ProfileError::Toml(e.to_string()))
    }

    fn check_inputs(&self) -> Result<(), ProfileError> {
        let positive = [
            ("range_resolution_m", self.range_resolution_m),
            ("max_range_m", self.max_range_m),
            ("max_radial_speed_mps", self.max_radial_speed_mps),
            ("velocity_resolution_mps", self.velocity_resolution_mps),
            ("frame_rate_hz", self.frame_rate_hz),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ProfileError::Invalid {
                    field,
                    value: value.to_string(),
                    expected: "a positive number",
                });
            }
        }
        let optional = [
            ("start_freq_ghz", self.start_freq_ghz, false),
            ("idle_time_us", self.idle_time_us, true),
            ("adc_start_time_us", self.adc_start_time_us, true),
        ];
        for (field, value, zero_allowed) in optional {
            if let Some(value) = value
                && !(value.is_finite() && (value > 0.0 || zero_allowed && value == 0.0))
            {
                return Err(ProfileError::Invalid {
                    field,
                    value: value.to_string(),
                    expected: if zero_allowed {
                        "zero or a positive number"
                    } else {
                        "a positive number"
                    },
                });
            }
        }
        if self.tx.is_empty() || self.tx.iter().any(|&t| t > 2) {
            return Err(ProfileError::Invalid {
                field: "tx",
                value: format!("{:?}", self.tx),
                expected: "one to three TX indices among 0, 1, 2",
            });
        }
        if self.rx.is_empty() || self.rx.iter().any(|&r| r > 3) {
            return Err(ProfileError::Invalid {
                field: "rx",
                value: format!("{:?}", self.rx),
                expected: "one to four RX indices among 0..=3",
            });
        }
        Ok(())
    }

    /// The [`RadarConfig`] that meets every wish.
    ///
    /// # Errors
    ///
    /// [`ProfileError::Invalid`] for a non-positive wish; [`ProfileError::Unmet`] naming the wish that
    /// cannot be met and why.
    pub fn to_radar_config(&self) -> Result<RadarConfig, ProfileError> {
        self.check_inputs()?;
        let unmet = |wish, reason: String| Err(ProfileError::Unmet { wish, reason });
        let start_freq_hz = self.start_freq_ghz.unwrap_or(77.0) * 1e9;
        let idle_time_s = self.idle_time_us.unwrap_or(7.0) * 1e-6;
        let adc_start_time_s = self.adc_start_time_us.unwrap_or(6.0) * 1e-6;
        let bandwidth_hz = SPEED_OF_LIGHT_MPS / (2.0 * self.range_resolution_m);
        let samples = even_ceil(self.max_range_m / self.range_resolution_m - 1e-9);
        if samples > 1024 {
            return unmet(
                "max_range_m",
                format!(
                    "{} m at {} m resolution needs {samples} ADC samples, more than the 1024 the ADC buffer holds",
                    self.max_range_m, self.range_resolution_m
                ),
            );
        }
        let rates: Vec<u32> = match self.sample_rate_ksps {
            Some(ksps) => vec![ksps.saturating_mul(1000)],
            None => (MIN_RATE_SPS..=(MAX_IF_BANDWIDTH_HZ / 0.9) as u32)
                .step_by(RATE_STEP_SPS as usize)
                .collect(),
        };
        let mut last_reason = None;
        for rate in rates {
            match self.with_rate(
                rate,
                samples,
                bandwidth_hz,
                start_freq_hz,
                idle_time_s,
                adc_start_time_s,
            ) {
                Ok(config) => return Ok(config),
                Err(reason) => last_reason = Some(reason),
            }
        }
        match last_reason {
            Some((wish, reason)) => unmet(wish, reason),
            None => unmet("sample_rate_ksps", "no ADC rate to try".into()),
        }
    }

    /// Builds the configuration at ADC rate `rate_sps`, or says which wish fails there.
    fn with_rate(
        &self,
        rate_sps: u32,
        samples: usize,
        bandwidth_hz: f64,
        start_freq_hz: f64,
        idle_time_s: f64,
        adc_start_time_s: f64,
    ) -> Result<RadarConfig, (&'static str, String)> {
        let sample_rate_hz = f64::from(rate_sps);
        let sampling_s = samples as f64 / sample_rate_hz;
        let slope_mhz_per_us = (bandwidth_hz / sampling_s / 1e12 * 1e3).round() / 1e3;
        let slope_hz_per_s = slope_mhz_per_us * 1e12;
        if slope_hz_per_s > MAX_SLOPE_HZ_PER_S {
            return Err((
                "range_resolution_m",
                format!(
                    "{:.3} GHz in {:.2} µs needs {slope_mhz_per_us} MHz/µs, over the 100 MHz/µs the chip sweeps",
                    bandwidth_hz / 1e9,
                    sampling_s * 1e6
                ),
            ));
        }
        if slope_hz_per_s <= 0.0 {
            return Err((
                "range_resolution_m",
                format!(
                    "{:.3e} Hz in {:.2} µs rounds to a zero slope (profileCfg takes whole kHz/µs)",
                    bandwidth_hz,
                    sampling_s * 1e6
                ),
            ));
        }
        let ramp_end_time_s = ((adc_start_time_s + sampling_s + RAMP_MARGIN_S) * 1e6).ceil() * 1e-6;
        let ramp_end_freq_hz = start_freq_hz + slope_hz_per_s * ramp_end_time_s;
        if ramp_end_freq_hz > 81e9 {
            return Err((
                "range_resolution_m",
                format!(
                    "the ramp would end at {:.3} GHz, above the 81 GHz band edge",
                    ramp_end_freq_hz / 1e9
                ),
            ));
        }
        let mut config = RadarConfig {
            start_freq_hz,
            slope_hz_per_s,
            idle_time_s,
            adc_start_time_s,
            ramp_end_time_s,
            samples_per_chirp: samples,
            sample_rate_hz,
            tx_of_slot: self.tx.clone(),
            rx_channels: self.rx.clone(),
            loops_per_frame: 1,
            frame_period_s: 1.0 / self.frame_rate_hz,
            sample_format: SampleFormat::ComplexI16,
            iq_order: IqOrder::QFirst,
        };
        if config.max_radial_velocity_mps() < self.max_radial_speed_mps {
            return Err((
                "max_radial_speed_mps",
                format!(
                    "{} TX chirps of {:.2} µs give a {:.1} µs loop and at most {:.3} m/s",
                    self.tx.len(),
                    config.chirp_period_s() * 1e6,
                    config.loop_period_s() * 1e6,
                    config.max_radial_velocity_mps()
                ),
            ));
        }
        let loops = (config.nominal_wavelength_m()
            / (2.0 * self.velocity_resolution_mps * config.loop_period_s()))
        .ceil();
        if loops > f64::from(*LOOPS.end()) {
            return Err((
                "velocity_resolution_mps",
                format!(
                    "{} m/s needs {loops} loops of {:.1} µs, more than the 255 a frame allows",
                    self.velocity_resolution_mps,
                    config.loop_period_s() * 1e6
                ),
            ));
        }
        config.loops_per_frame = (loops as usize).max(1);
        if config.active_frame_time_s() + INTER_FRAME_S > config.frame_period_s {
            return Err((
                "frame_rate_hz",
                format!(
                    "{} loops take {:.2} ms + 0.3 ms between frames, more than the {:.2} ms frame period",
                    config.loops_per_frame,
                    config.active_frame_time_s() * 1e3,
                    config.frame_period_s * 1e3
                ),
            ));
        }
        Ok(config)
    }

    /// The `.cfg` for the profile's firmware, checked with [`validate()`](crate::validate()).
    ///
    /// # Errors
    ///
    /// As [`to_radar_config`](Self::to_radar_config), or [`ProfileError::Firmware`] listing the
    /// firmware limits the result breaks (such as the demo's L3 budget).
    pub fn to_cfg(&self) -> Result<CfgFile, ProfileError> {
        let config = self.to_radar_config()?;
        let cfg = from_radar_config(&config, self.firmware)?;
        let violations = validate::validate(&cfg, self.firmware);
        if violations.is_empty() {
            Ok(cfg)
        } else {
            Err(ProfileError::Firmware { firmware: self.firmware, violations })
        }
    }
}

/// The smallest even integer at least `x` (and at least 2).
fn even_ceil(x: f64) -> usize {
    let n = x.ceil().max(2.0) as usize;
    n + n % 2
}

#[cfg(test)]
mod tests;
