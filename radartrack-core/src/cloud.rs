//! The per-frame point cloud: one [`Point`] per CFAR detection.

/// One detection of the range–Doppler–angle chain, in the radar frame (x right, y forward along the
/// boresight, azimuth θ = atan2(x, y) positive to the right).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    /// Range from the radar, m, refined to a fraction of a range bin.
    pub range_m: f64,
    /// Azimuth θ from the boresight (+y), positive towards +x (right), rad.
    pub azimuth_rad: f64,
    /// Elevation φ above the horizontal plane, rad, from the elevated TX's elements (0 when the
    /// configuration has none). A reflector above or below the radar has a smaller radial velocity,
    /// `cos φ` of a horizontal one's at the same azimuth.
    pub elevation_rad: f64,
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
    /// Lateral position x = r·cos φ·sin θ, m.
    pub fn x_m(&self) -> f64 {
        self.range_m * self.elevation_rad.cos() * self.azimuth_rad.sin()
    }

    /// Forward position y = r·cos φ·cos θ, m.
    pub fn y_m(&self) -> f64 {
        self.range_m * self.elevation_rad.cos() * self.azimuth_rad.cos()
    }

    /// Height z = r·sin φ, m.
    pub fn z_m(&self) -> f64 {
        self.range_m * self.elevation_rad.sin()
    }

    /// The horizontal components (x, y) of the unit line of sight: `cos φ·(sin θ, cos θ)`. A static
    /// reflector's radial velocity is `−(v_x·x + v_y·y)` of them for a platform moving horizontally.
    pub fn horizontal_direction(&self) -> (f64, f64) {
        let (s, c) = self.azimuth_rad.sin_cos();
        let ce = self.elevation_rad.cos();
        (ce * s, ce * c)
    }
}
