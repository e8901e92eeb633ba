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

/// One sample per reflector of `samples`, in order of first appearance, its range rate the median of
/// that reflector's series: what [`outlier_reflector`] tests. `summaries`' capacity bounds their number;
/// `scratch` holds at least `samples.len()` values.
pub(crate) fn reflector_summaries(
    samples: &[Sample],
    summaries: &mut Vec<Sample>,
    scratch: &mut [f64],
) {
    summaries.clear();
    for (k, s) in samples.iter().enumerate() {
        if summaries.len() == summaries.capacity()
            || samples[..k].iter().any(|t| t.reflector_idx == s.reflector_idx)
        {
            continue;
        }
        let mut m = 0;
        for t in samples[k..].iter().filter(|t| t.reflector_idx == s.reflector_idx) {
            scratch[m] = t.radial_mps;
            m += 1;
        }
        if let Some(radial_mps) = super::series::median(&mut scratch[..m]) {
            summaries.push(Sample { radial_mps, ..*s });
        }
    }
}

/// The position in `summaries` ([`reflector_summaries`]) of the reflector whose range rate breaks the
/// static model, when one does: a multipath ghost's mixed Doppler seen at a wide angle has the leverage
/// to tilt a least-squares heading by degrees, after which the residual gates keep the wrong reflectors.
///
/// Each reflector is left out in turn and the others fitted; the one worst explained by the others is
/// returned when its residual exceeds both `floor_mps` and [`OUTLIER_SIGMAS`] robust σ
/// (1.4826·median |residual|) of the others about that fit. `None` with fewer than five reflectors, or
/// when every reflector agrees with the rest. `summaries` comes back in its order; `scratch` holds at
/// least `summaries.len()` values.
pub(crate) fn outlier_reflector(
    summaries: &mut Vec<Sample>,
    initial_mps: [f64; 2],
    min_spread: f64,
    floor_mps: f64,
    scratch: &mut [f64],
) -> Option<usize> {
    let n = summaries.len();
    if n < 5 {
        return None;
    }
    let mut worst: Option<(f64, usize)> = None;
    for i in 0..n {
        let left_out = summaries[i];
        summaries.swap_remove(i);
        let fit = fit_velocity(summaries, initial_mps, min_spread);
        summaries.push(left_out);
        let last = summaries.len() - 1;
        summaries.swap(i, last);
        let Some(v) = fit else { continue };
        let mut m = 0;
        for (k, s) in summaries.iter().enumerate() {
            if k != i {
                scratch[m] = residual_mps(s, v);
                m += 1;
            }
        }
        let Some(spread) = super::series::median(&mut scratch[..m]) else { continue };
        let own = residual_mps(&left_out, v);
        if own > floor_mps
            && own > OUTLIER_SIGMAS * 1.4826 * spread
            && worst.is_none_or(|(w, _)| own > w)
        {
            worst = Some((own, i));
        }
    }
    worst.map(|(_, i)| i)
}

/// How many robust σ of the other reflectors' residuals a reflector's own residual must exceed to be
/// left out of the heading fit.
pub(crate) const OUTLIER_SIGMAS: f64 = 5.0;

/// `|ṙ + p̂·V|`: how far the sample's range rate is from a static reflector's seen from a platform
/// moving at `v`, m/s (infinite at zero range).
pub(crate) fn residual_mps(s: &Sample, v: [f64; 2]) -> f64 {
    line_of_sight(s, v)
        .map_or(f64::INFINITY, |(ux, uy)| (s.radial_mps + ux * v[0] + uy * v[1]).abs())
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

    /// Six reflectors spread over ±30° with exact range rates, and `ghost`: one more at `position`
    /// whose range rate is `residual` off the static model.
    fn with_ghost(v: [f64; 2], ghost: [f64; 3], residual: f64) -> Vec<Sample> {
        let deg = f64::to_radians;
        let mut samples: Vec<Sample> =
            [(2.1, -2.0), (4.5, 9.0), (4.2, 14.0), (2.5, 28.0), (3.1, -25.0), (5.6, -12.0)]
                .iter()
                .map(|&(r, a): &(f64, f64)| {
                    sample([r * deg(a).sin(), r * deg(a).cos(), 0.0], v, 0.01)
                })
                .collect();
        let mut g = sample(ghost, v, 0.01);
        g.radial_mps += residual;
        samples.push(g);
        for (i, s) in samples.iter_mut().enumerate() {
            s.reflector_idx = i;
        }
        samples
    }

    #[test]
    fn a_ghost_reflector_is_found_and_a_consistent_set_has_none() {
        let v = [0.0, 0.5];
        let ghost = [-3.0, 2.5, 0.0];
        let samples = with_ghost(v, ghost, -0.115);
        // Least squares over all of them is pulled well off.
        let pulled = fit_velocity(&samples, v, 0.002).unwrap();
        assert!(pulled[0].abs() > 0.02, "{pulled:?}");
        let mut summaries = Vec::with_capacity(24);
        let mut scratch = vec![0.0; samples.len()];
        reflector_summaries(&samples, &mut summaries, &mut scratch);
        let found = outlier_reflector(&mut summaries, v, 0.002, 0.015, &mut scratch);
        assert_eq!(found.map(|i| summaries[i].reflector_idx), Some(6));
        // Without it the rest is not accused again.
        summaries.remove(found.unwrap());
        let again = outlier_reflector(&mut summaries, v, 0.002, 0.015, &mut scratch);
        assert_eq!(again, None);
        // A ghost within the floor, and a clean set, accuse nobody.
        let slight = with_ghost(v, ghost, -0.01);
        reflector_summaries(&slight, &mut summaries, &mut scratch);
        assert_eq!(outlier_reflector(&mut summaries, v, 0.002, 0.015, &mut scratch), None);
    }
}
