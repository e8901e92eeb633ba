//! The per-frame point cloud: one [`Point`] per CFAR detection.

/// One detection of the range–Doppler–angle chain, in the radar frame (x right, y forward along the
/// boresight, azimuth θ = atan2(x, y) positive to the right).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    /// Range from the radar, m, refined to a fraction of a range bin.
    pub range_m: f64,
    /// Azimuth θ from the boresight (+y), positive towards +x (right), rad.
    pub azimuth_rad: f64,
    /// Radial velocity, m/s, **receding positive**, refined to a fraction of a Doppler bin.
    pub radial_velocity_mps: f64,
    /// Peak power over the CFAR noise estimate it passed (see [`CfarParams`](crate::CfarParams)), dB.
    pub snr_db: f64,
    /// Integrated peak power (sum of |X|² over the virtual antennas), ADC counts², linear.
    pub power: f64,
    /// Range-FFT bin of the peak (0 = zero range).
    pub range_bin: usize,
    /// Doppler bin of the peak in the fft-shifted map (zero velocity at `doppler_bins / 2`).
    pub doppler_bin: usize,
}

impl Point {
    /// Lateral position x = r·sin θ, m.
    pub fn x_m(&self) -> f64 {
        self.range_m * self.azimuth_rad.sin()
    }

    /// Forward position y = r·cos θ, m.
    pub fn y_m(&self) -> f64 {
        self.range_m * self.azimuth_rad.cos()
    }
}
