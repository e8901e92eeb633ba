//! The device-neutral chirp and frame configuration.

use crate::{Error, ErrorKind, FrameLayout};

/// Speed of light in vacuum, m/s.
pub const SPEED_OF_LIGHT_MPS: f64 = 299_792_458.0;

/// How one ADC sample is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SampleFormat {
    /// Complex baseband, 16-bit signed I and Q (the IWR1843 `adcCfg 2 1`).
    ComplexI16,
}

impl SampleFormat {
    /// Bytes one sample occupies on the wire.
    pub fn bytes_per_sample(self) -> usize {
        match self {
            Self::ComplexI16 => 4,
        }
    }
}

/// Which component of a complex sample comes first in each group of four 16-bit words on the wire.
///
/// The two LVDS lanes carry alternate 16-bit words, so the DCA1000 writes groups
/// `[A(2k), A(2k+1), B(2k), B(2k+1)]`. Which of A and B is I depends on the ADC buffer's sample swap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IqOrder {
    /// Q words first (`adcbufCfg … SampleSwap = 1`, "Q in LSB, I in MSB"): what the mmWave SDK demo and
    /// the studio_cli firmware stream. Decoding: sample 2k = w2 + j·w0, sample 2k+1 = w3 + j·w1.
    QFirst,
    /// I words first (`adcbufCfg … SampleSwap = 0`): what mmWave Studio writes by default.
    /// Decoding: sample 2k = w0 + j·w2, sample 2k+1 = w1 + j·w3.
    IFirst,
}

/// One chirp/frame configuration in SI units, free of any device's command names.
///
/// Times are measured from the start of each chirp's ramp, as the radar's profile defines them. The
/// chirp slots of a loop are transmitted back to back, one TX each (TDM-MIMO), and the loop repeats
/// `loops_per_frame` times.
///
/// # Examples
///
/// ```
/// let config = radar_hal::RadarConfig::radartrack();
/// assert_eq!(config.frame_bytes(), 2_236_416);
/// assert!((config.loop_period_s() - 216e-6).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RadarConfig {
    /// Frequency at the start of the ramp, Hz.
    pub start_freq_hz: f64,
    /// Frequency slope of the ramp, Hz/s.
    pub slope_hz_per_s: f64,
    /// Idle time before each ramp, s.
    pub idle_time_s: f64,
    /// Time from the ramp start to the first ADC sample, s.
    pub adc_start_time_s: f64,
    /// Time from the ramp start to the ramp end, s.
    pub ramp_end_time_s: f64,
    /// Complex ADC samples per chirp and RX channel.
    pub samples_per_chirp: usize,
    /// ADC output sample rate, Hz.
    pub sample_rate_hz: f64,
    /// The TX antenna (0-based: 0 = TX1 … 2 = TX3) of each chirp slot in a loop, in transmit order.
    pub tx_of_slot: Vec<u8>,
    /// The enabled RX channels (0-based), in the order their data appears.
    pub rx_channels: Vec<u8>,
    /// Loops (chirps per TX) in one frame.
    pub loops_per_frame: usize,
    /// Frame period, s.
    pub frame_period_s: f64,
    /// How samples are stored.
    pub sample_format: SampleFormat,
    /// I/Q word order on the wire.
    pub iq_order: IqOrder,
}

impl RadarConfig {
    /// The RadarTrack profile (Table I of the paper): 3 TX (TX1, TX3, TX2) × 4 RX, 256 samples at
    /// 4.4 Msps, 60.012 MHz/µs from 77 GHz, idle 7 µs, ADC start 6 µs, ramp end 65 µs, 182 loops,
    /// 100 ms frames, SDK-demo wire layout (Q first).
    pub fn radartrack() -> Self {
        Self {
            start_freq_hz: 77e9,
            slope_hz_per_s: 60.012e12,
            idle_time_s: 7e-6,
            adc_start_time_s: 6e-6,
            ramp_end_time_s: 65e-6,
            samples_per_chirp: 256,
            sample_rate_hz: 4.4e6,
            tx_of_slot: vec![0, 2, 1],
            rx_channels: vec![0, 1, 2, 3],
            loops_per_frame: 182,
            frame_period_s: 0.1,
            sample_format: SampleFormat::ComplexI16,
            iq_order: IqOrder::QFirst,
        }
    }

    /// Checks that the configuration is physically self-consistent (positive times and rates, the ADC
    /// window inside the ramp, the chirp train shorter than the frame, an even sample count for the
    /// two-lane word grouping). Device limits are checked by the device crates.
    ///
    /// # Errors
    ///
    /// An [`ErrorKind::InvalidConfig`] error naming the first field that is wrong.
    pub fn check(&self) -> Result<(), Error> {
        let bad = |what: String| Err(Error::new(ErrorKind::InvalidConfig, what));
        let positive = [
            ("start_freq_hz", self.start_freq_hz),
            ("slope_hz_per_s", self.slope_hz_per_s),
            ("ramp_end_time_s", self.ramp_end_time_s),
            ("sample_rate_hz", self.sample_rate_hz),
            ("frame_period_s", self.frame_period_s),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return bad(format!("{name} must be a positive number, got {value}"));
            }
        }
        for (name, value) in
            [("idle_time_s", self.idle_time_s), ("adc_start_time_s", self.adc_start_time_s)]
        {
            if !(value.is_finite() && value >= 0.0) {
                return bad(format!("{name} must be zero or positive, got {value}"));
            }
        }
        if self.samples_per_chirp < 2 || !self.samples_per_chirp.is_multiple_of(2) {
            return bad(format!(
                "samples_per_chirp must be even and at least 2 (samples travel in pairs on two LVDS lanes), got {}",
                self.samples_per_chirp
            ));
        }
        if self.tx_of_slot.is_empty() {
            return bad("tx_of_slot must name at least one TX".into());
        }
        if self.rx_channels.is_empty() {
            return bad("rx_channels must name at least one RX".into());
        }
        if self.loops_per_frame == 0 {
            return bad("loops_per_frame must be at least 1".into());
        }
        if self.adc_end_time_s() > self.ramp_end_time_s + 1e-12 {
            return bad(format!(
                "the ADC window ends at {:.3} µs, after the ramp ends at {:.3} µs",
                self.adc_end_time_s() * 1e6,
                self.ramp_end_time_s * 1e6
            ));
        }
        if self.active_frame_time_s() > self.frame_period_s {
            return bad(format!(
                "the chirps of one frame take {:.3} ms, longer than the frame period {:.3} ms",
                self.active_frame_time_s() * 1e3,
                self.frame_period_s * 1e3
            ));
        }
        Ok(())
    }

    /// The frame's shape.
    pub fn layout(&self) -> FrameLayout {
        FrameLayout {
            loops: self.loops_per_frame,
            slots: self.tx_of_slot.len(),
            rx: self.rx_channels.len(),
            samples: self.samples_per_chirp,
        }
    }

    /// Number of distinct TX antennas used.
    pub fn tx_count(&self) -> usize {
        let mut seen = [false; 256];
        self.tx_of_slot
            .iter()
            .filter(|&&tx| !std::mem::replace(&mut seen[usize::from(tx)], true))
            .count()
    }

    /// Duration of the ADC sampling window, s.
    pub fn sampling_time_s(&self) -> f64 {
        self.samples_per_chirp as f64 / self.sample_rate_hz
    }

    /// Time from the ramp start to the last ADC sample, s.
    pub fn adc_end_time_s(&self) -> f64 {
        self.adc_start_time_s + self.sampling_time_s()
    }

    /// Bandwidth swept while the ADC samples, Hz.
    pub fn sampled_bandwidth_hz(&self) -> f64 {
        self.slope_hz_per_s * self.sampling_time_s()
    }

    /// Frequency at the centre of the sampled part of the ramp, Hz.
    pub fn centre_freq_hz(&self) -> f64 {
        self.start_freq_hz
            + self.slope_hz_per_s * (self.adc_start_time_s + 0.5 * self.sampling_time_s())
    }

    /// Highest frequency the ramp reaches, Hz.
    pub fn ramp_end_freq_hz(&self) -> f64 {
        self.start_freq_hz + self.slope_hz_per_s * self.ramp_end_time_s
    }

    /// The wavelength that turns phase into distance, m: the wavelength at the **centre of the sampled
    /// band**.
    ///
    /// A reflector that moves by δr shifts the range-FFT peak's phase by 4π·δr·f/c, where f is the
    /// instantaneous frequency averaged over the samples the FFT sees: the centre of the sampled band,
    /// not the start of the ramp. On the RadarTrack profile that is 79.1 GHz against a 77 GHz start;
    /// using the start frequency would bias every phase- or Doppler-derived speed by 2.7 %.
    /// [`nominal_wavelength_m`](Self::nominal_wavelength_m) gives TI's start-frequency convention.
    pub fn wavelength_m(&self) -> f64 {
        SPEED_OF_LIGHT_MPS / self.centre_freq_hz()
    }

    /// The wavelength at the ramp's start frequency, m: the convention of TI's tools and of the
    /// RadarTrack paper's table. For display and comparison only; physics uses
    /// [`wavelength_m`](Self::wavelength_m).
    pub fn nominal_wavelength_m(&self) -> f64 {
        SPEED_OF_LIGHT_MPS / self.start_freq_hz
    }

    /// Range resolution c / (2·slope·N/fs), m.
    pub fn range_resolution_m(&self) -> f64 {
        SPEED_OF_LIGHT_MPS / (2.0 * self.sampled_bandwidth_hz())
    }

    /// Maximum range of complex baseband sampling, fs·c / (2·slope), m.
    pub fn max_range_m(&self) -> f64 {
        self.sample_rate_hz * SPEED_OF_LIGHT_MPS / (2.0 * self.slope_hz_per_s)
    }

    /// Chirp period: idle time plus ramp end time, s.
    pub fn chirp_period_s(&self) -> f64 {
        self.idle_time_s + self.ramp_end_time_s
    }

    /// Loop period (one chirp of every slot), the spacing of two chirps of the same TX, s.
    pub fn loop_period_s(&self) -> f64 {
        self.tx_of_slot.len() as f64 * self.chirp_period_s()
    }

    /// Time the chirps of one frame take, s.
    pub fn active_frame_time_s(&self) -> f64 {
        self.loops_per_frame as f64 * self.loop_period_s()
    }

    /// Frames per second.
    pub fn frame_rate_hz(&self) -> f64 {
        1.0 / self.frame_period_s
    }

    /// Radial-velocity resolution λ / (2·loops·T_loop) at [`wavelength_m`](Self::wavelength_m), m/s.
    pub fn velocity_resolution_mps(&self) -> f64 {
        self.wavelength_m() / (2.0 * self.active_frame_time_s())
    }

    /// Maximum unambiguous radial speed λ / (4·T_loop) at [`wavelength_m`](Self::wavelength_m), m/s:
    /// the speed at which the phase advance between two chirps of one TX reaches π.
    pub fn max_radial_velocity_mps(&self) -> f64 {
        self.wavelength_m() / (4.0 * self.loop_period_s())
    }

    /// [`velocity_resolution_mps`](Self::velocity_resolution_mps) at the nominal (start) wavelength.
    pub fn nominal_velocity_resolution_mps(&self) -> f64 {
        self.nominal_wavelength_m() / (2.0 * self.active_frame_time_s())
    }

    /// [`max_radial_velocity_mps`](Self::max_radial_velocity_mps) at the nominal (start) wavelength.
    pub fn nominal_max_radial_velocity_mps(&self) -> f64 {
        self.nominal_wavelength_m() / (4.0 * self.loop_period_s())
    }

    /// Chirps in one frame.
    pub fn chirps_per_frame(&self) -> usize {
        self.loops_per_frame * self.tx_of_slot.len()
    }

    /// Bytes one chirp of all RX channels occupies on the wire.
    pub fn chirp_bytes(&self) -> usize {
        self.rx_channels.len() * self.samples_per_chirp * self.sample_format.bytes_per_sample()
    }

    /// Bytes one frame occupies on the wire.
    pub fn frame_bytes(&self) -> usize {
        self.chirps_per_frame() * self.chirp_bytes()
    }

    /// Average data rate, bits/s.
    pub fn data_rate_bps(&self) -> f64 {
        self.frame_bytes() as f64 * 8.0 / self.frame_period_s
    }

    /// Start time of chirp `slot` of loop `loop_idx` relative to the frame start, s.
    pub fn chirp_start_s(&self, loop_idx: usize, slot: usize) -> f64 {
        (loop_idx * self.tx_of_slot.len() + slot) as f64 * self.chirp_period_s()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs()
    }

    /// Figures from `shared/fixtures/README.md` ("The RadarTrack profile"), rounded there as printed.
    #[test]
    fn radartrack_profile_derives_the_papers_figures() {
        let c = RadarConfig::radartrack();
        c.check().unwrap();
        assert!(close(c.range_resolution_m(), 0.0429, 0.002), "{}", c.range_resolution_m());
        assert!(close(c.max_range_m(), 10.99, 0.001), "{}", c.max_range_m());
        assert!(close(c.chirp_period_s(), 72e-6, 1e-9));
        assert!(close(c.loop_period_s(), 216e-6, 1e-9));
        // The README quotes the nominal (77 GHz, c ≈ 3e8) figures.
        assert!(
            close(c.nominal_velocity_resolution_mps(), 0.0496, 0.002),
            "{}",
            c.nominal_velocity_resolution_mps()
        );
        assert!(
            close(c.nominal_max_radial_velocity_mps(), 4.5, 0.002),
            "{}",
            c.nominal_max_radial_velocity_mps()
        );
        assert_eq!(c.chirps_per_frame(), 546);
        assert_eq!(c.frame_bytes(), 2_236_416);
        assert_eq!(c.frame_bytes().div_ceil(1456), 1536);
        assert!(close(c.data_rate_bps() / 8.0, 22.4e6, 0.002));
        assert_eq!(c.tx_count(), 3);
    }

    #[test]
    fn physical_wavelength_is_the_sampled_band_centre() {
        let c = RadarConfig::radartrack();
        // 77 GHz + 60.012 MHz/µs × (6 µs + 29.09 µs) = 79.106 GHz.
        assert!(close(c.centre_freq_hz(), 79.106e9, 1e-4), "{}", c.centre_freq_hz());
        assert!(close(c.wavelength_m(), SPEED_OF_LIGHT_MPS / 79.106e9, 1e-4));
        let ratio = c.velocity_resolution_mps() / c.nominal_velocity_resolution_mps();
        assert!(close(ratio, 77e9 / c.centre_freq_hz(), 1e-12));
    }

    #[test]
    fn rejects_adc_window_longer_than_ramp() {
        let mut c = RadarConfig::radartrack();
        c.ramp_end_time_s = 30e-6;
        let err = c.check().unwrap_err();
        assert_eq!(err.kind(), ErrorKind::InvalidConfig);
        assert!(err.to_string().contains("ADC window"), "{err}");
    }

    #[test]
    fn rejects_chirp_train_longer_than_frame() {
        let mut c = RadarConfig::radartrack();
        c.frame_period_s = 0.03;
        assert!(c.check().unwrap_err().to_string().contains("longer than the frame period"));
    }

    #[test]
    fn rejects_odd_sample_count() {
        let mut c = RadarConfig::radartrack();
        c.samples_per_chirp = 255;
        assert_eq!(c.check().unwrap_err().kind(), ErrorKind::InvalidConfig);
    }
}
