//! How far the phase-fitted heading can be trusted, and how it is combined with the heading the
//! caller gives (the Doppler fit's), each weighted by its own uncertainty.
//!
//! The velocity fit of [`super::velocity`] fixes the heading from the phases' range rates; with few
//! reflectors, or with reflectors whose range rates the straight-line model does not hold exactly (a
//! multipath ghost's mixed Doppler, a turning platform whose lines of sight rotate within the frame),
//! it can be off by a degree or two, and a heading error δα costs `tan(θ − α)·δα` of relative speed
//! along it. The Doppler fit's heading is sometimes the better one (many points spread widely), and
//! sometimes far worse (2° of noise): neither is always right, so both are weighted by their
//! variances, and the speed's σ carries what remains of the heading's uncertainty.

use super::aggregate::Sample;

/// One-sigma uncertainty of the heading of the velocity `v` fitted to `samples`, rad: the
/// cross-track part of the least-squares covariance `s²·(HᵀH)⁻¹`, inflated by the series per
/// reflector (the antennas of one reflector share its noise and model error), over the speed.
/// `None` when there are too few samples or the normal matrix is singular.
pub(crate) fn fitted_heading_sigma_rad(
    samples: &[Sample],
    v: [f64; 2],
    reflectors: usize,
) -> Option<f64> {
    let speed = v[0].hypot(v[1]);
    let n = samples.len();
    if n < 3 || reflectors < 2 || speed <= 0.0 {
        return None;
    }
    let (mut sxx, mut sxy, mut syy, mut sse) = (0.0, 0.0, 0.0, 0.0);
    for s in samples {
        let Some((ux, uy)) = super::velocity::line_of_sight(s, v) else { continue };
        sxx += ux * ux;
        sxy += ux * uy;
        syy += uy * uy;
        let e = s.radial_mps + ux * v[0] + uy * v[1];
        sse += e * e;
    }
    let det = sxx * syy - sxy * sxy;
    if det.is_nan() || det <= 0.0 {
        return None;
    }
    // Degrees of freedom: the distinct reflectors, not the series.
    let dof = reflectors.saturating_sub(2).max(1) as f64;
    let var = sse / n as f64 * reflectors as f64 / dof;
    let inflate = n as f64 / reflectors as f64;
    // Cross-track unit (cos α, −sin α) with α = atan2(vx, vy).
    let (cx, cy) = (v[1] / speed, -v[0] / speed);
    // (HᵀH)⁻¹ = [[syy, −sxy], [−sxy, sxx]] / det.
    let quad = (cx * cx * syy - 2.0 * cx * cy * sxy + cy * cy * sxx) / det;
    let sigma = (var * quad * inflate).sqrt() / speed;
    sigma.is_finite().then_some(sigma)
}

/// The inverse-variance combination of the given heading (`given_rad`, σ `given_sigma_rad`) and the
/// fitted one (`fitted_rad`, σ `fitted_sigma_rad`), with its σ. The fitted heading alone when the
/// given one has no σ; the given one alone when the fitted one has none.
pub(crate) fn combine(
    given_rad: f64,
    given_sigma_rad: Option<f64>,
    fitted_rad: f64,
    fitted_sigma_rad: Option<f64>,
) -> (f64, Option<f64>) {
    let usable = |s: Option<f64>| s.filter(|s| s.is_finite() && *s > 0.0);
    match (usable(given_sigma_rad), usable(fitted_sigma_rad)) {
        (Some(g), Some(f)) => {
            let (wg, wf) = (1.0 / (g * g), 1.0 / (f * f));
            let d = wrap(fitted_rad - given_rad);
            (wrap(given_rad + d * wf / (wg + wf)), Some((wg + wf).sqrt().recip()))
        }
        (None, f) => (fitted_rad, f),
        (Some(g), None) => (given_rad, Some(g)),
    }
}

/// The σ of [`combine`]'s heading when the given heading's real σ is `given_true_rad`, larger than the
/// `given_weight_rad` it was weighed by: `√(w_g²·σ_true² + w_f²·σ_f²)/(w_g + w_f)`. `None` when there
/// is nothing to combine (then [`combine`]'s own σ stands).
pub(crate) fn combined_sigma_rad(
    given_weight_rad: Option<f64>,
    given_true_rad: Option<f64>,
    fitted_sigma_rad: Option<f64>,
) -> Option<f64> {
    let usable = |s: Option<f64>| s.filter(|s| s.is_finite() && *s > 0.0);
    let (g, t, f) = (usable(given_weight_rad)?, usable(given_true_rad)?, usable(fitted_sigma_rad)?);
    let (wg, wf) = (1.0 / (g * g), 1.0 / (f * f));
    Some(((wg * t).powi(2) + (wf * f).powi(2)).sqrt() / (wg + wf))
}

/// The speed's σ from a heading σ `sigma_rad`: `|speed|·((1 − cos σ) + |mean tan(θ − α)|·sin σ)`
/// over the samples' lines of sight.
///
/// A series at azimuth θ read along the heading α while the platform moves along α + δ gives
/// `cos(θ − α − δ)/cos(θ − α)` of the speed, `cos δ + tan(θ − α)·sin δ`: the first-order part
/// `tan(θ − α)·δ` vanishes for lines of sight along the heading, the second-order part `1 − cos δ`
/// does not (12 % at δ = 28°, the Doppler fit's heading σ at 10 mm/s on a 20-loop configuration).
/// The larger of the errors at δ = ±σ.
pub(crate) fn speed_sigma_mps(
    samples: &[Sample],
    heading_rad: f64,
    speed_mps: f64,
    sigma_rad: f64,
) -> f64 {
    if samples.is_empty() || !sigma_rad.is_finite() {
        return 0.0;
    }
    let (sh, ch) = heading_rad.sin_cos();
    let mut sum = 0.0;
    for s in samples {
        let p = s.position_m;
        let along = p[0] * sh + p[1] * ch;
        let across = p[0] * ch - p[1] * sh;
        if along.abs() > 0.0 {
            sum += across / along;
        }
    }
    let mean_tan = sum / samples.len() as f64;
    let sigma = sigma_rad.abs().min(std::f64::consts::FRAC_PI_2);
    (speed_mps * ((1.0 - sigma.cos()) + mean_tan.abs() * sigma.sin())).abs()
}

/// `a` wrapped to (−π, π].
fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI { w + 2.0 * PI } else { w }
}

#[cfg(test)]
mod tests {

    use super::*;

    #[test]
    fn combination_follows_the_more_precise_heading() {
        let (h, s) = combine(0.10, Some(0.001), 0.14, Some(0.01));
        assert!((h - 0.1004).abs() < 1e-4, "{h}");
        assert!(s.unwrap() < 0.001);
        let (h, _) = combine(0.10, Some(0.03), 0.14, Some(0.003));
        assert!((h - 0.1396).abs() < 1e-3, "{h}");
        assert_eq!(combine(0.1, None, 0.2, Some(0.01)), (0.2, Some(0.01)));
    }

    #[test]
    fn a_large_heading_sigma_costs_its_second_order_part_along_the_heading() {
        let sample = |x: f64, y: f64| Sample {
            speed_mps: 0.01,
            reflector_idx: 0,
            antenna_idx: 0,
            radial_mps: 0.0,
            mean_speed_mps: f64::NAN,
            mean_radial_mps: 0.0,
            position_m: [x, y, 0.0],
            time_s: 0.0,
        };
        // Lines of sight along the heading (−48°): the first-order term is 0, a reflector read along
        // a heading 28.5° off still gives cos 28.5° = 0.879 of the speed.
        let heading = (-48f64).to_radians();
        let along = [sample(3.0 * heading.sin(), 3.0 * heading.cos())];
        let sigma = speed_sigma_mps(&along, heading, 0.01, 28.5f64.to_radians());
        let expected = 0.01 * (1.0 - 28.5f64.to_radians().cos());
        assert!((sigma - expected).abs() < 1e-9, "{sigma} vs {expected}");
        // A small σ across the heading keeps the first-order |tan(θ − α)|·σ.
        let across = [sample(3.0 * (heading + 0.5).sin(), 3.0 * (heading + 0.5).cos())];
        let small = speed_sigma_mps(&across, heading, 1.0, 1e-3);
        assert!((small - 0.5f64.tan() * 1e-3).abs() < 1e-6, "{small}");
    }

    #[test]
    fn combination_wraps_across_pi() {
        let (h, _) = combine(3.1, Some(0.01), -3.1, Some(0.01));
        assert!((h.abs() - std::f64::consts::PI).abs() < 1e-9, "{h}");
    }

    #[test]
    fn a_combined_heading_weighed_by_a_narrower_sigma_has_its_real_sigma() {
        let (g, f) = (0.01, 0.02);
        // Weighed by the true σ, the combination's own σ.
        let own = combine(0.0, Some(g), 0.1, Some(f)).1.unwrap();
        let same = combined_sigma_rad(Some(g), Some(g), Some(f)).unwrap();
        assert!((same - own).abs() < 1e-15, "{same} vs {own}");
        // The given heading's real σ is five times its weight's: w_g = 4 w_f, so the mean's σ is
        // √((4·0.05)² + 0.02²)/5.
        let real = combined_sigma_rad(Some(g), Some(5.0 * g), Some(f)).unwrap();
        assert!((real - (0.2f64.powi(2) + 0.02f64.powi(2)).sqrt() / 5.0).abs() < 1e-15, "{real}");
        assert_eq!(combined_sigma_rad(None, Some(g), Some(f)), None);
    }
}
