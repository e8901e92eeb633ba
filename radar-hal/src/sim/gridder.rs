//! Sums of complex tones by Gaussian gridding (a type-1 non-uniform FFT after Dutt and Rokhlin, 1993,
//! and Greengard and Lee, 2004), instead of rotating every tone sample by sample.
//!
//! One chirp on one RX is `x[n] = Σ_k a_k·e^{j(φ_k + ω_k·n)}`, n = 0 … N − 1, with tens to hundreds of
//! tones. Written about the window's centre, `x[m + N/2] = Σ_k c_k·e^{j·ω_k·m}` for m ∈ [−N/2, N/2) with
//! `c_k = a_k·e^{j(φ_k + ω_k·N/2)}`: the Fourier series of point masses at the frequencies ω_k. Each mass
//! is spread onto a uniform grid of `M = 2N` points with a Gaussian `e^{−d²/4t}` (d in grid steps),
//! 2·[`SPREAD`] points wide; one inverse FFT of the grid gives the series times the Gaussian's Fourier
//! transform `√(4πt)·e^{−θ²t}`, which is divided out. With two-fold oversampling and `t = SPREAD/(3π)`
//! the truncation and aliasing errors are both about e^{−16}, so the sum is exact to about 1e-6 of the
//! tones' total amplitude, well inside one ADC count. Cost per chirp: 2·SPREAD grid updates and two
//! exponentials per tone, one FFT of 2N points, N multiplications — against N rotations per tone.

use std::{f64::consts::PI, sync::Arc};

use num_complex::Complex;
use rustfft::{Fft, FftPlanner};

/// Half the width of the spreading Gaussian, grid points.
const SPREAD: usize = 7;
/// Oversampling of the grid.
const OVERSAMPLING: usize = 2;

/// What every chirp of one configuration shares: the FFT plan, the Gaussian's powers and the
/// deconvolution.
#[derive(Clone)]
pub(crate) struct GridPlan {
    samples: usize,
    grid: usize,
    /// The Gaussian's parameter t, grid steps².
    t: f64,
    /// `e^{−i²/4t}` for i = 0 … 2·SPREAD − 1.
    e3: [f64; 2 * SPREAD],
    /// `e^{−(SPREAD−1)²/4t}`, `e^{(SPREAD−1)/2t}` and `(SPREAD−1)/2t`.
    k1: f64,
    k2: f64,
    a1: f64,
    /// `1/φ̂(θ_m)` for each output sample, m = n − N/2.
    deconv: Vec<f32>,
    fft: Arc<dyn Fft<f32>>,
}

impl std::fmt::Debug for GridPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GridPlan")
            .field("samples", &self.samples)
            .field("grid", &self.grid)
            .finish()
    }
}

impl GridPlan {
    /// The plan for chirps of `samples` samples (even).
    pub(crate) fn new(samples: usize) -> Self {
        let grid = OVERSAMPLING * samples;
        let r = OVERSAMPLING as f64;
        let t = SPREAD as f64 * r / (4.0 * PI * (r - 0.5));
        let e3 = std::array::from_fn(|i| (-((i * i) as f64) / (4.0 * t)).exp());
        let s1 = (SPREAD - 1) as f64;
        let (k1, k2, a1) = ((-s1 * s1 / (4.0 * t)).exp(), (s1 / (2.0 * t)).exp(), s1 / (2.0 * t));
        let half = (samples / 2) as f64;
        let deconv = (0..samples)
            .map(|n| {
                let theta = 2.0 * PI * (n as f64 - half) / grid as f64;
                let phi_hat = (4.0 * PI * t).sqrt() * (-theta * theta * t).exp();
                (1.0 / phi_hat) as f32
            })
            .collect();
        let fft = FftPlanner::new().plan_fft_inverse(grid);
        Self { samples, grid, t, e3, k1, k2, a1, deconv, fft }
    }

    /// A gridder (its buffers) for this plan.
    pub(crate) fn gridder(&self) -> Gridder<'_> {
        Gridder {
            plan: self,
            grid: vec![Complex::new(0.0, 0.0); self.grid + 2 * SPREAD],
            scratch: vec![Complex::new(0.0, 0.0); self.fft.get_inplace_scratch_len()],
            out: vec![Complex::new(0.0, 0.0); self.samples],
        }
    }
}

/// The sum of the tones of one chirp, built up by [`add_tone`](Self::add_tone), read by
/// [`finish`](Self::finish).
pub(crate) struct Gridder<'a> {
    plan: &'a GridPlan,
    /// The grid with SPREAD points of margin on each side (folded in by `finish`).
    grid: Vec<Complex<f32>>,
    scratch: Vec<Complex<f32>>,
    out: Vec<Complex<f32>>,
}

impl Gridder<'_> {
    /// Starts a new sum.
    pub(crate) fn clear(&mut self) {
        self.grid.fill(Complex::new(0.0, 0.0));
    }

    /// Adds `amplitude · exp(j(phase + step·n))` for n = 0 … N − 1.
    pub(crate) fn add_tone(&mut self, amplitude: f64, phase_rad: f64, step_rad: f64) {
        let p = self.plan;
        let tau = 2.0 * PI;
        // The frequency in [−π, π] (the same tone at integer n), and the phase at the window's centre.
        let x = step_rad - tau * (step_rad / tau).round();
        let phase = phase_rad + x * (p.samples / 2) as f64;
        let c = Complex::from_polar(amplitude, phase - tau * (phase / tau).round());
        let mut g = x * p.grid as f64 / tau;
        if g < 0.0 {
            g += p.grid as f64;
        }
        if g >= p.grid as f64 {
            g = 0.0; // −x below half an ulp of the grid's length: the tone is at zero frequency
        }
        let floor = g.floor();
        let frac = g - floor;
        // Weights e^{−(d0 + i)²/4t} at distances d0 + i, d0 = −(SPREAD − 1) − frac, as
        // e1·e2ⁱ·e3[i] with e1 = e^{−d0²/4t} = k1·e^{−frac·((SPREAD−1)/2t + frac/4t)} and
        // e2 = e^{−d0/2t} = k2·e^{frac/2t}: two exponentials of small arguments.
        let mut e1 = p.k1 * exp_small(-frac * (p.a1 + frac / (4.0 * p.t)));
        let e2 = p.k2 * exp_small(frac / (2.0 * p.t));
        let mut w = [0.0f32; 2 * SPREAD];
        for (w, &e3) in w.iter_mut().zip(&p.e3) {
            *w = (e1 * e3) as f32;
            e1 *= e2;
        }
        let (cr, ci) = (c.re as f32, c.im as f32);
        // Stored index of the first point: true index floor − (SPREAD − 1), plus the SPREAD margin.
        let first = floor as usize + 1;
        let cells = &mut self.grid[first..first + 2 * SPREAD];
        for (cell, &w) in cells.iter_mut().zip(&w) {
            cell.re += cr * w;
            cell.im += ci * w;
        }
    }

    /// The samples of the sum, n = 0 … N − 1.
    pub(crate) fn finish(&mut self) -> &[Complex<f32>] {
        let p = self.plan;
        let m = p.grid;
        // Fold the margins onto the periodic grid.
        for j in 0..SPREAD {
            let low = self.grid[j];
            self.grid[j + m] += low;
            let high = self.grid[m + SPREAD + j];
            self.grid[SPREAD + j] += high;
        }
        let grid = &mut self.grid[SPREAD..SPREAD + m];
        p.fft.process_with_scratch(grid, &mut self.scratch);
        let half = p.samples / 2;
        for (n, (out, &k)) in self.out.iter_mut().zip(&p.deconv).enumerate() {
            let idx = if n < half { n + m - half } else { n - half };
            *out = grid[idx] * k;
        }
        &self.out
    }
}

/// `e^x` for |x| ≤ 4.5 (the spreading weights' arguments), by squaring the Taylor series of `e^{x/16}`
/// four times: within 1e-14 relative, at a third of the cost of `exp`.
fn exp_small(x: f64) -> f64 {
    let y = x / 16.0;
    // Taylor to y¹³ in Horner form (|y| ≤ 0.29: the next term is 2e-19 of the result).
    const INV: [f64; 14] = {
        let mut inv = [0.0; 14];
        let mut k = 1;
        while k < 14 {
            inv[k] = 1.0 / k as f64;
            k += 1;
        }
        inv
    };
    let mut e = 1.0 + y * INV[13];
    for k in (1..=12).rev() {
        e = 1.0 + y * INV[k] * e;
    }
    let e = e * e;
    let e = e * e;
    let e = e * e;
    e * e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rng::Rng;

    #[test]
    fn gridded_sum_matches_the_direct_sum() {
        let mut g = Rng::new(3);
        for samples in [256, 128, 112, 64] {
            let plan = GridPlan::new(samples);
            let mut gridder = plan.gridder();
            gridder.clear();
            let mut direct = vec![Complex::new(0.0f64, 0.0); samples];
            let mut total = 0.0;
            for k in 0..80 {
                let amplitude = if k == 0 { 20_000.0 } else { g.range(1.0, 3000.0) };
                let phase = g.range(-1e4, 1e4);
                // Tones anywhere, also beyond ±π and exactly on the band's edge.
                let step = if k == 1 { PI } else { g.range(-7.0, 7.0) };
                total += amplitude;
                gridder.add_tone(amplitude, phase, step);
                for (n, d) in direct.iter_mut().enumerate() {
                    *d += Complex::from_polar(amplitude, phase + step * n as f64);
                }
            }
            let got = gridder.finish();
            let worst = got
                .iter()
                .zip(&direct)
                .map(|(a, b)| (Complex::new(f64::from(a.re), f64::from(a.im)) - b).norm())
                .fold(0.0, f64::max);
            // A twentieth of an ADC count for tones totalling 130,000 counts (1e-6 relative would be
            // 0.13 counts; the errors of the tones do not add up in phase).
            assert!(worst < 0.05, "{samples} samples: {worst} counts off, total {total}");
        }
    }

    #[test]
    fn exp_small_matches_exp() {
        for i in -450..=450 {
            let x = f64::from(i) / 100.0;
            let rel = (exp_small(x) - x.exp()).abs() / x.exp();
            assert!(rel < 1e-13, "{x}: {rel}");
        }
    }

    #[test]
    fn an_empty_sum_is_zero_and_clear_resets() {
        let plan = GridPlan::new(64);
        let mut gridder = plan.gridder();
        gridder.clear();
        gridder.add_tone(100.0, 0.3, 0.2);
        let _ = gridder.finish();
        gridder.clear();
        assert!(gridder.finish().iter().all(|s| s.norm() == 0.0));
    }
}
