//! The 2-D least-squares core of the cosine-model fit and the RANSAC draws.

use crate::cloud::Point;

/// Radial-velocity residual of `point` against the platform velocity `v`: measured − predicted, with
/// the static-reflector prediction −cos φ·(v_x sin θ + v_y cos θ).
pub(super) fn residual(point: &Point, v: [f64; 2]) -> f64 {
    let (s, c) = point.horizontal_direction();
    point.radial_velocity_mps + v[0] * s + v[1] * c
}

/// Normal equations HᵀH·v = Hᵀy of the rows h = cos φ·(sin θ, cos θ), y = −v_r.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Normal {
    a00: f64,
    a01: f64,
    a11: f64,
    b0: f64,
    b1: f64,
    pub(super) count: usize,
}

impl Normal {
    pub(super) fn add(&mut self, point: &Point) {
        let (s, c) = point.horizontal_direction();
        let y = -point.radial_velocity_mps;
        self.a00 += s * s;
        self.a01 += s * c;
        self.a11 += c * c;
        self.b0 += s * y;
        self.b1 += c * y;
        self.count += 1;
    }

    /// Condition number of HᵀH (ratio of its eigenvalues); infinite when singular.
    pub(super) fn condition(&self) -> f64 {
        let tr = self.a00 + self.a11;
        let det = self.a00 * self.a11 - self.a01 * self.a01;
        let disc = (tr * tr - 4.0 * det).max(0.0).sqrt();
        let (hi, lo) = ((tr + disc) / 2.0, (tr - disc) / 2.0);
        if lo > 0.0 { hi / lo } else { f64::INFINITY }
    }

    /// (HᵀH)⁻¹, row-major, or `None` when singular.
    pub(super) fn inverse(&self) -> Option<[f64; 4]> {
        let det = self.a00 * self.a11 - self.a01 * self.a01;
        let scale = (self.a00 + self.a11).powi(2);
        if det.is_nan() || det <= 1e-12 * scale {
            return None;
        }
        Some([self.a11 / det, -self.a01 / det, -self.a01 / det, self.a00 / det])
    }

    /// The least-squares velocity, or `None` when the condition number exceeds `max_condition`.
    pub(super) fn solve(&self, max_condition: f64) -> Option<[f64; 2]> {
        let condition = self.condition();
        if condition.is_nan() || condition > max_condition {
            return None;
        }
        let inv = self.inverse()?;
        Some([inv[0] * self.b0 + inv[1] * self.b1, inv[2] * self.b0 + inv[3] * self.b1])
    }
}

/// SplitMix64: reproducible draws without a dependency.
#[derive(Debug, Clone)]
pub(super) struct Rng(u64);

impl Rng {
    pub(super) fn new(seed: u64) -> Self {
        Self(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (n ≥ 1).
    pub(super) fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}
