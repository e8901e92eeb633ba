//! Static/dynamic splits of a point cloud given the heading: the paper's KDE gate and a median/MAD
//! gate, to compare with the RANSAC inliers of [`DopplerEgo`](super::DopplerEgo).

use crate::cloud::Point;

/// What a point was classified as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PointClass {
    /// Removed by the gates (range, SNR, field of view, leakage, or cos(θ − α) too small to normalise).
    Gated,
    /// Consistent with a static world seen from the moving platform.
    Static,
    /// Moving (or a ghost).
    Moving,
}

/// Points with |cos(θ − α)| below this are not normalised (v̂ would blow up).
const MIN_COS: f64 = 0.2;

/// Number of grid points of the KDE, as in the authors' code.
const KDE_GRID: usize = 1000;

/// The paper's distribution-based split (`reference/radartrack-method.md` §4): v̂ = v_r / cos(α − θ)
/// per point; a Gaussian KDE of v̂ (Scott bandwidth σ̂·n^(−1/5)) on 1000 points over [min, max]; the
/// grid region whose CDF is ≥ 5 % (the lowest 5 % dropped); its pdf-weighted mean μ and standard
/// deviation σ; static when μ − σ < v̂ < μ + σ.
///
/// Writes one class per point into `labels` (cleared first). Allocates its KDE grid: an analysis
/// tool, not the per-frame path.
pub fn split_kde(points: &[Point], heading_rad: f64, labels: &mut Vec<PointClass>) {
    let (v_hat, idx) = normalised(points, heading_rad, labels);
    let n = v_hat.len();
    if n < 2 {
        return;
    }
    let mean = v_hat.iter().sum::<f64>() / n as f64;
    let sd = (v_hat.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let bandwidth = (sd * (n as f64).powf(-0.2)).max(1e-6);
    let lo = v_hat.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v_hat.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let step = (hi - lo) / (KDE_GRID - 1) as f64;
    let grid: Vec<(f64, f64)> = (0..KDE_GRID)
        .map(|g| {
            let x = lo + step * g as f64;
            let pdf: f64 = v_hat.iter().map(|v| (-0.5 * ((x - v) / bandwidth).powi(2)).exp()).sum();
            (x, pdf)
        })
        .collect();
    let total: f64 = grid.iter().map(|g| g.1).sum();
    let (mut cdf, mut w, mut wx, mut wxx) = (0.0, 0.0, 0.0, 0.0);
    for &(x, pdf) in &grid {
        cdf += pdf / total;
        if cdf >= 0.05 {
            w += pdf;
            wx += pdf * x;
            wxx += pdf * x * x;
        }
    }
    let mu = wx / w;
    let sigma = (wxx / w - mu * mu).max(0.0).sqrt();
    for (&v, &i) in v_hat.iter().zip(&idx) {
        labels[i] = if (v - mu).abs() < sigma { PointClass::Static } else { PointClass::Moving };
    }
}

/// A robust split: v̂ as in [`split_kde`]; static when |v̂ − median| ≤ 3·max(1.4826·MAD, `floor_mps`).
/// `floor_mps` keeps the gate from collapsing when the static points agree to a few mm/s (use about
/// a fifth of a Doppler bin).
pub fn split_mad(points: &[Point], heading_rad: f64, floor_mps: f64, labels: &mut Vec<PointClass>) {
    let (v_hat, idx) = normalised(points, heading_rad, labels);
    if v_hat.is_empty() {
        return;
    }
    let med = median(&mut v_hat.clone());
    let mut dev: Vec<f64> = v_hat.iter().map(|v| (v - med).abs()).collect();
    let scale = (1.4826 * median(&mut dev)).max(floor_mps);
    for (&v, &i) in v_hat.iter().zip(&idx) {
        labels[i] =
            if (v - med).abs() <= 3.0 * scale { PointClass::Static } else { PointClass::Moving };
    }
}

fn normalised(
    points: &[Point],
    heading_rad: f64,
    labels: &mut Vec<PointClass>,
) -> (Vec<f64>, Vec<usize>) {
    labels.clear();
    labels.resize(points.len(), PointClass::Gated);
    let mut v_hat = Vec::with_capacity(points.len());
    let mut idx = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let c = (heading_rad - p.azimuth_rad).cos() * p.elevation_rad.cos();
        if c.abs() >= MIN_COS && p.radial_velocity_mps.is_finite() {
            v_hat.push(p.radial_velocity_mps / c);
            idx.push(i);
        }
    }
    (v_hat, idx)
}

fn median(values: &mut [f64]) -> f64 {
    let mid = values.len() / 2;
    let (_, &mut m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    m
}

/// How well a split separated static points from movers, against the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SplitCounts {
    /// Truly static points classified static.
    pub static_kept: usize,
    /// Truly static points (not gated).
    pub static_total: usize,
    /// Truly moving points classified static (leaked into the static set).
    pub movers_leaked: usize,
    /// Truly moving points (not gated).
    pub movers_total: usize,
}

impl SplitCounts {
    /// Tallies `labels` against `truly_static` (same length); gated points are not counted.
    pub fn tally(labels: &[PointClass], truly_static: &[bool]) -> Self {
        let mut c = Self::default();
        for (&l, &s) in labels.iter().zip(truly_static) {
            if l == PointClass::Gated {
                continue;
            }
            let kept = l == PointClass::Static;
            if s {
                c.static_total += 1;
                c.static_kept += usize::from(kept);
            } else {
                c.movers_total += 1;
                c.movers_leaked += usize::from(kept);
            }
        }
        c
    }

    /// Adds another tally.
    pub fn add(&mut self, other: Self) {
        self.static_kept += other.static_kept;
        self.static_total += other.static_total;
        self.movers_leaked += other.movers_leaked;
        self.movers_total += other.movers_total;
    }
}
