//! The platform's velocity vector from the phase-derived range rates of many static reflectors: a
//! heading refinement that does not trust the Doppler stage's heading.
//!
//! A static reflector at `p(t) = p₀ − V·t` relative to the radar has the range rate
//! `ṙ(t) = −p̂(t)·V` exactly (`p̂` the unit line of sight), which is the kinematic relation behind the
//! quartic. Given the series' mean range rates (each the rate at the middle of its chirp train) the
//! horizontal velocity `V = (vx, vy, 0)` is a linear least-squares fit once the lines of sight at that
//! time are known; a few fixed-point passes (each gains a factor `v·t/r`, about 10⁻²) that move each `p̂(t)` with the latest `V` settle it.
//!
//! The per-reflector route `v = −ṙ/cos(θ − α)` inherits any heading error δα as a relative speed error
//! `tan(θ − α)·δα` that does not cancel unless the reflectors are balanced about the heading (2° of
//! heading noise cost 1–2 % at walking speed in simulation); the fit estimates α from the phases
//! themselves and is immune to it.

use super::aggregate::Sample;

/// The fitted horizontal velocity `[vx, vy]`, m/s, or `None` when the lines of sight do not span the
/// plane well enough to fix the heading (smallest eigenvalue of the normal matrix below
/// `min_spread` of its trace: all reflectors in nearly one direction).
pub(crate) fn fit_velocity(
    samples: &[Sample],
    initial_mps: [f64; 2],
    min_spread: f64,
) -> Option<[f64; 2]> {
    let mut v = initial_mps;
    for _ in 0..5 {
        // Normal equations of Σ (ṙ + ux·vx + uy·vy)² over (vx, vy).
        let (mut sxx, mut sxy, mut syy, mut bx, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for s in samples {
            let Some((ux, uy)) = line_of_sight(s, v) else { continue };
            sxx += ux * ux;
            sxy += ux * uy;
            syy += uy * uy;
            bx -= ux * s.radial_mps;
            by -= uy * s.radial_mps;
        }
        let trace = sxx + syy;
        let det = sxx * syy - sxy * sxy;
        let min_eigen = 0.5 * (trace - ((sxx - syy).powi(2) + 4.0 * sxy * sxy).sqrt());
        if !(trace > 0.0 && min_eigen > min_spread * trace && det > 0.0) {
            return None;
        }
        v = [(syy * bx - sxy * by) / det, (sxx * by - sxy * bx) / det];
    }
    Some(v)
}

/// The horizontal components of the unit line of sight from the antenna to the sample's reflector at
/// the sample's time, the platform moving at `v` (a static reflector's position relative to the radar
/// moves by −v·t); `None` at zero range.
pub(super) fn line_of_sight(s: &Sample, v: [f64; 2]) -> Option<(f64, f64)> {
    let p = [s.position_m[0] - v[0] * s.time_s, s.position_m[1] - v[1] * s.time_s, s.position_m[2]];
    let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    (r > 0.0).then(|| (p[0] / r, p[1] / r))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(position_m: [f64; 3], velocity: [f64; 2], time_s: f64) -> Sample {
        let p = [
            position_m[0] - velocity[0] * time_s,
            position_m[1] - velocity[1] * time_s,
            position_m[2],
        ];
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let radial_mps = -(p[0] * velocity[0] + p[1] * velocity[1]) / r;
        Sample {
            speed_mps: 0.0,
            reflector_idx: 0,
            antenna_idx: 0,
            radial_mps,
            mean_speed_mps: f64::NAN,
            mean_radial_mps: radial_mps,
            position_m,
            time_s,
        }
    }

    #[test]
    fn recovers_velocity_from_exact_range_rates() {
        let v = [0.4, 1.1];
        let samples: Vec<Sample> =
            [[-1.0, 2.0, 0.2], [0.5, 3.0, 0.0], [2.0, 2.5, -0.3], [0.0, 5.0, 0.1]]
                .iter()
                .map(|&p| sample(p, v, 0.02))
                .collect();
        let got = fit_velocity(&samples, [0.0, 1.0], 0.01).unwrap();
        assert!((got[0] - v[0]).abs() < 1e-9 && (got[1] - v[1]).abs() < 1e-9, "{got:?}");
    }

    #[test]
    fn refuses_reflectors_in_one_direction() {
        let samples: Vec<Sample> =
            (1..5).map(|i| sample([0.0, f64::from(i), 0.0], [0.0, 1.0], 0.02)).collect();
        assert_eq!(fit_velocity(&samples, [0.0, 1.0], 0.01), None);
    }
}
