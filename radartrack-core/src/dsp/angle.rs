//! Azimuth angle of arrival on the horizontal virtual array (Bartlett beam scan).

use std::f64::consts::{PI, TAU};

use num_complex::Complex;
use radar_hal::{
    RadarConfig,
    antenna::{ELEMENT_SPACING_M, virtual_position_d},
};

use super::DspError;

/// One element of the azimuth virtual array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AzimuthElement {
    /// Chirp slot of the element's TX.
    pub slot: usize,
    /// Position of the RX in the frame's RX order.
    pub rx_idx: usize,
    /// Virtual position x_tx + x_rx, m.
    pub x_m: f64,
}

/// An element of the elevated TX paired with the azimuth element at the same x: their phase
/// difference is the elevation's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ElevationPair {
    /// Chirp slot of the elevated TX.
    pub slot: usize,
    /// Position of the RX in the frame's RX order.
    pub rx_idx: usize,
    /// Index of the azimuth element at the same x.
    pub azimuth_idx: usize,
    /// Virtual height z_tx + z_rx above that azimuth element, m.
    pub z_m: f64,
}

/// The elevated elements of a configuration that have an azimuth element at the same x (on the
/// IWR1843BOOST, TX1's four, over the azimuth row's x = 2..5 d); empty without the elevated TX.
pub(super) fn elevation_pairs(
    config: &RadarConfig,
    elements: &[AzimuthElement],
) -> Vec<ElevationPair> {
    let mut pairs = Vec::new();
    for (slot, &tx) in config.tx_of_slot.iter().enumerate() {
        for (rx_idx, &rx) in config.rx_channels.iter().enumerate() {
            if tx > 2 || rx > 3 {
                continue;
            }
            let (x_d, z_d) = virtual_position_d(tx, rx);
            if z_d.abs() < 0.5 {
                continue;
            }
            let x_m = x_d * ELEMENT_SPACING_M;
            if let Some(azimuth_idx) = elements.iter().position(|e| (e.x_m - x_m).abs() < 1e-9) {
                pairs.push(ElevationPair {
                    slot,
                    rx_idx,
                    azimuth_idx,
                    z_m: z_d * ELEMENT_SPACING_M,
                });
            }
        }
    }
    pairs
}

/// The elements of the azimuth row (the TX with z = 0) of a configuration, in slot then RX order.
///
/// # Errors
///
/// [`DspError::UnknownAntenna`] for a TX or RX index the IWR1843 does not have,
/// [`DspError::NoAzimuthArray`] when fewer than two azimuth elements remain.
pub(super) fn azimuth_elements(config: &RadarConfig) -> Result<Vec<AzimuthElement>, DspError> {
    let mut elements = Vec::new();
    for (slot, &tx) in config.tx_of_slot.iter().enumerate() {
        if tx > 2 {
            return Err(DspError::UnknownAntenna { what: "TX", index: tx, max: 2 });
        }
        for (rx_idx, &rx) in config.rx_channels.iter().enumerate() {
            if rx > 3 {
                return Err(DspError::UnknownAntenna { what: "RX", index: rx, max: 3 });
            }
            // The elevated TX only adds elevation information; azimuth uses the z = 0 row.
            let (x_d, z_d) = virtual_position_d(tx, rx);
            if z_d.abs() < 0.5 {
                elements.push(AzimuthElement { slot, rx_idx, x_m: x_d * ELEMENT_SPACING_M });
            }
        }
    }
    if elements.len() < 2 {
        return Err(DspError::NoAzimuthArray { elements: elements.len() });
    }
    Ok(elements)
}

/// A precomputed Bartlett beam scan over a uniform azimuth grid.
///
/// A far-field reflector at azimuth θ (positive towards +x) is closer to an element at larger x, so
/// element m sees the phase −2π·x_m·sin θ/λ (with the radar's +2πfτ phase convention). The scan
/// correlates the element values with those steering vectors and returns the power-maximising angle,
/// refined by a parabola through the three best grid points.
#[derive(Debug, Clone)]
pub(super) struct BeamScan {
    angles_rad: Vec<f64>,
    /// conj(steering), `elements × angles`, row-major by element, real and imaginary parts apart, so
    /// the scan runs over the angles in SIMD lanes.
    weights_re: Vec<f32>,
    weights_im: Vec<f32>,
    elements: usize,
    /// The correlation per angle (the scan's scratch), real and imaginary parts.
    sum_re: Vec<f32>,
    sum_im: Vec<f32>,
    power: Vec<f32>,
}

impl BeamScan {
    /// A scan over `grid_len` angles spread uniformly over ±`max_azimuth_rad`.
    ///
    /// # Panics
    ///
    /// If `grid_len < 3`.
    pub(super) fn new(
        elements: &[AzimuthElement],
        wavelength_m: f64,
        max_azimuth_rad: f64,
        grid_len: usize,
    ) -> Self {
        assert!(grid_len >= 3, "the azimuth grid needs at least 3 angles");
        let step = 2.0 * max_azimuth_rad / (grid_len - 1) as f64;
        let angles_rad: Vec<f64> =
            (0..grid_len).map(|i| -max_azimuth_rad + step * i as f64).collect();
        let mut weights_re = Vec::with_capacity(grid_len * elements.len());
        let mut weights_im = Vec::with_capacity(grid_len * elements.len());
        for e in elements {
            for &theta in &angles_rad {
                let phase = TAU * e.x_m * theta.sin() / wavelength_m;
                let w = Complex::from_polar(1.0, phase as f32);
                weights_re.push(w.re);
                weights_im.push(w.im);
            }
        }
        Self {
            angles_rad,
            weights_re,
            weights_im,
            elements: elements.len(),
            sum_re: vec![0.0; grid_len],
            sum_im: vec![0.0; grid_len],
            power: vec![0.0; grid_len],
        }
    }

    /// The azimuth of the strongest arrival in `values` (one per element, in element order), rad.
    ///
    /// # Panics
    ///
    /// If `values.len()` differs from the number of elements.
    pub(super) fn estimate(&mut self, values: &[Complex<f32>]) -> f64 {
        self.estimate_with_power(values).0
    }

    /// The highest beam power in `values` over every `stride`-th angle of the grid: a cheap test of how
    /// coherent the elements are (a wrong TDM slot phase splits the beam and lowers it).
    ///
    /// # Panics
    ///
    /// If `values.len()` differs from the number of elements, or `stride` is 0.
    pub(super) fn coarse_peak_power(&self, values: &[Complex<f32>], stride: usize) -> f32 {
        assert_eq!(values.len(), self.elements, "one value per azimuth element");
        let grid = self.power.len();
        (0..grid)
            .step_by(stride)
            .map(|i| {
                let sum: Complex<f32> = values
                    .iter()
                    .enumerate()
                    .map(|(e, v)| {
                        Complex::new(self.weights_re[e * grid + i], self.weights_im[e * grid + i])
                            * v
                    })
                    .sum();
                sum.norm_sqr()
            })
            .fold(0.0, f32::max)
    }

    /// The last scan's beam output `Σ w·v` at grid angle `angle_idx`.
    pub(super) fn beam_sum(&self, angle_idx: usize) -> Complex<f32> {
        Complex::new(self.sum_re[angle_idx], self.sum_im[angle_idx])
    }

    /// The number of grid angles.
    pub(super) fn grid_len(&self) -> usize {
        self.power.len()
    }

    /// The grid angle `angle_idx`, rad.
    pub(super) fn angle_rad(&self, angle_idx: usize) -> f64 {
        self.angles_rad[angle_idx]
    }

    /// The conjugate steering weight of `element` at grid angle `angle_idx`.
    pub(super) fn weight(&self, element: usize, angle_idx: usize) -> Complex<f32> {
        let i = element * self.power.len() + angle_idx;
        Complex::new(self.weights_re[i], self.weights_im[i])
    }

    /// The second arrival of the last scan ([`estimate_with_power`](Self::estimate_with_power)): its
    /// strongest interior local maximum other than the highest, when its power is at least
    /// `min_ratio` of the highest's. Returns its grid index and power, the highest's grid index and
    /// power.
    pub(super) fn second_peak(&self, min_ratio: f32) -> Option<(usize, f32, usize, f32)> {
        let p = &self.power;
        let (best, top) =
            p.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))?;
        let mut second: Option<(usize, f32)> = None;
        for i in 1..p.len() - 1 {
            let local = p[i] > p[i - 1] && p[i] >= p[i + 1];
            if i != best && local && second.is_none_or(|(_, s)| p[i] > s) {
                second = Some((i, p[i]));
            }
        }
        let (i, power) = second.filter(|&(_, s)| s >= min_ratio * top && top > 0.0)?;
        Some((i, power, best, top))
    }

    /// As [`estimate`](Self::estimate), with the beam power at the best grid angle.
    pub(super) fn estimate_with_power(&mut self, values: &[Complex<f32>]) -> (f64, f32) {
        assert_eq!(values.len(), self.elements, "one value per azimuth element");
        // Per angle Σ w·v over the elements in their order from 0, the products and sums rounded as
        // `Complex<f32>`'s (`(w.re·v.re − w.im·v.im, w.re·v.im + w.im·v.re)`), all angles at once.
        let grid = self.power.len();
        let (sum_re, sum_im) = (&mut self.sum_re[..grid], &mut self.sum_im[..grid]);
        sum_re.fill(0.0);
        sum_im.fill(0.0);
        let rows = self.weights_re.chunks_exact(grid).zip(self.weights_im.chunks_exact(grid));
        for (v, (w_re, w_im)) in values.iter().zip(rows) {
            for (((s_re, s_im), &wr), &wi) in
                sum_re.iter_mut().zip(sum_im.iter_mut()).zip(w_re).zip(w_im)
            {
                *s_re += wr * v.re - wi * v.im;
                *s_im += wr * v.im + wi * v.re;
            }
        }
        for ((p, &re), &im) in self.power.iter_mut().zip(&*sum_re).zip(&*sum_im) {
            *p = re * re + im * im;
        }
        let (mut best, mut best_power) = (0, f32::NEG_INFINITY);
        for (i, &p) in self.power.iter().enumerate() {
            if p > best_power {
                (best, best_power) = (i, p);
            }
        }
        let step = self.angles_rad[1] - self.angles_rad[0];
        let offset = if best > 0 && best + 1 < self.power.len() {
            super::window::parabolic_peak_offset(
                f64::from(self.power[best - 1]),
                f64::from(self.power[best]),
                f64::from(self.power[best + 1]),
            )
        } else {
            0.0
        };
        ((self.angles_rad[best] + offset * step).clamp(-PI / 2.0, PI / 2.0), best_power)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beam_scan_powers_are_the_complex_sums_per_angle_to_the_bit() {
        let config = RadarConfig::radartrack();
        let el = azimuth_elements(&config).unwrap();
        let mut scan = BeamScan::new(&el, config.wavelength_m(), 80f64.to_radians(), 161);
        let grid = scan.power.len();
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 1e3
        };
        for _ in 0..20 {
            let values: Vec<Complex<f32>> =
                (0..el.len()).map(|_| Complex::new(next(), next())).collect();
            // The scan as one `Complex<f32>` sum per angle, over the elements in order.
            let want: Vec<f32> = (0..grid)
                .map(|i| {
                    let sum: Complex<f32> = values
                        .iter()
                        .enumerate()
                        .map(|(e, v)| {
                            Complex::new(
                                scan.weights_re[e * grid + i],
                                scan.weights_im[e * grid + i],
                            ) * v
                        })
                        .sum();
                    sum.norm_sqr()
                })
                .collect();
            scan.estimate(&values);
            assert_eq!(
                scan.power.iter().map(|p| p.to_bits()).collect::<Vec<_>>(),
                want.iter().map(|p| p.to_bits()).collect::<Vec<_>>()
            );
        }
    }

    #[test]
    fn radartrack_profile_has_eight_azimuth_elements_in_a_row() {
        let config = RadarConfig::radartrack();
        let el = azimuth_elements(&config).unwrap();
        assert_eq!(el.len(), 8);
        // tx_of_slot = [0, 2, 1]: slot 0 (TX0) gives x = 0..3 d, slot 1 (TX2) gives x = 4..7 d.
        for (i, e) in el.iter().enumerate() {
            assert!((e.x_m / ELEMENT_SPACING_M - i as f64).abs() < 1e-9);
            assert_eq!(e.slot, i / 4);
        }
    }

    #[test]
    fn rejects_configuration_with_only_the_elevated_tx() {
        let mut config = RadarConfig::radartrack();
        config.tx_of_slot = vec![1];
        config.rx_channels = vec![0];
        assert!(matches!(azimuth_elements(&config), Err(DspError::NoAzimuthArray { elements: 0 })));
        config.tx_of_slot = vec![5];
        assert!(matches!(
            azimuth_elements(&config),
            Err(DspError::UnknownAntenna { what: "TX", .. })
        ));
    }

    #[test]
    fn beam_scan_finds_plane_wave_azimuth() {
        let config = RadarConfig::radartrack();
        let el = azimuth_elements(&config).unwrap();
        let lambda = config.wavelength_m();
        let mut scan = BeamScan::new(&el, lambda, 80f64.to_radians(), 161);
        for deg in [-55.0f64, -20.3, 0.0, 7.7, 33.0, 60.0] {
            let theta = deg.to_radians();
            let values: Vec<Complex<f32>> = el
                .iter()
                .map(|e| {
                    Complex::from_polar(3.0, (0.4 - TAU * e.x_m * theta.sin() / lambda) as f32)
                })
                .collect();
            let est = scan.estimate(&values).to_degrees();
            assert!((est - deg).abs() < 0.3, "{deg}° estimated as {est}°");
        }
    }
}
