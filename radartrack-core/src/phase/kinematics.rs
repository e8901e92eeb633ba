//! The kinematic relation between a static reflector's range rate and the platform's speed, and the
//! quartic that squaring it gives (method note §2.2–§2.3).
//!
//! A static reflector starts at `p₀` (range `r₀`) relative to the radar; the platform moves at speed `v`
//! along the unit vector `u` of its heading. With `K = p₀·u` (`r₀·cos(θ − α)` in the plane):
//!
//! ```text
//! r(t)² = r₀² − 2·K·v·t + v²·t²          ṙ(t)·r(t) = v·(v·t − K)
//! ```
//!
//! Squaring the second relation and substituting the first gives the RadarTrack quartic
//! `t²v⁴ − 2Kt·v³ + (K² − ṙ²t²)·v² + 2K·ṙ²·t·v − ṙ²·r₀² = 0`. Squaring forgets the sign of `ṙ`, so the
//! quartic has a spurious root near `−v` besides the true one, and two non-physical roots near `K/t`.
//! The physically consistent root is the one that satisfies the *unsquared* relation; it is a simple
//! root of [`unsquared`], so Newton's method on that function from the cosine-model guess `−ṙ·r₀/K`
//! finds it in two or three steps ([`consistent_speed`]). [`quartic_roots`] (Ferrari, polished) is the
//! closed-form oracle and the fallback.

use num_complex::Complex;

/// Coefficients `[a, b, c, d, e]` of the RadarTrack quartic `a·v⁴ + b·v³ + c·v² + d·v + e` for a
/// reflector with `K = p₀·u` (m) and frame-start range `r0_m`, at time `t_s` after the frame start, with
/// measured range rate `radial_mps` (receding positive).
pub(crate) fn quartic_coefficients(k_m: f64, r0_m: f64, t_s: f64, radial_mps: f64) -> [f64; 5] {
    let vr2 = radial_mps * radial_mps;
    [
        t_s * t_s,
        -2.0 * k_m * t_s,
        k_m * k_m - vr2 * t_s * t_s,
        2.0 * k_m * vr2 * t_s,
        -vr2 * r0_m * r0_m,
    ]
}

/// The unsquared relation `v·(v·t − K) − ṙ·r(t)`, zero at the physically consistent speed.
///
/// `v` is signed: positive along the heading, negative against it.
pub(crate) fn unsquared(v_mps: f64, k_m: f64, r0_m: f64, t_s: f64, radial_mps: f64) -> f64 {
    v_mps * (v_mps * t_s - k_m) - radial_mps * range_at(v_mps, k_m, r0_m, t_s)
}

fn range_at(v_mps: f64, k_m: f64, r0_m: f64, t_s: f64) -> f64 {
    (r0_m * r0_m - 2.0 * k_m * v_mps * t_s + v_mps * v_mps * t_s * t_s).max(0.0).sqrt()
}

/// The signed platform speed (along the heading) that makes a static reflector with `K = p₀·u`
/// (`k_m`) and frame-start range `r0_m` show the range rate `radial_mps` at time `t_s`: the root of
/// the RadarTrack quartic that satisfies the unsquared relation `ṙ·r(t) = v·(v·t − K)`.
///
/// Returns `None` when `K` is too small for the geometry to carry information (the reflector lies
/// across the direction of motion) or when no consistent root exists within `|v| < K/(2t)` (beyond
/// that the two non-physical roots near `K/t` begin).
pub(crate) fn consistent_speed(k_m: f64, r0_m: f64, t_s: f64, radial_mps: f64) -> Option<f64> {
    if !(k_m.abs() > 1e-6 * r0_m && r0_m > 0.0 && t_s >= 0.0 && radial_mps.is_finite()) {
        return None;
    }
    // The t → 0 limit: the cosine model v = −ṙ·r₀/K.
    let mut v = -radial_mps * r0_m / k_m;
    for _ in 0..8 {
        let r = range_at(v, k_m, r0_m, t_s);
        if r <= 0.0 {
            break;
        }
        let g = v * (v * t_s - k_m) - radial_mps * r;
        let dg = 2.0 * v * t_s - k_m - radial_mps * (v * t_s * t_s - k_m * t_s) / r;
        if dg == 0.0 || !dg.is_finite() {
            break;
        }
        let step = g / dg;
        v -= step;
        if step.abs() <= 1e-13 * (1.0 + v.abs()) {
            return physical(v, k_m, t_s);
        }
    }
    // Newton did not settle (it practically always does: g' ≈ −K ≠ 0 near the root); fall back to the
    // closed form and the sign-consistency check.
    fallback_root(k_m, r0_m, t_s, radial_mps)
}

fn physical(v: f64, k_m: f64, t_s: f64) -> Option<f64> {
    (v.is_finite() && (t_s == 0.0 || v.abs() < 0.5 * k_m.abs() / t_s)).then_some(v)
}

/// The consistent root from the closed-form roots: among the real roots below `K/(2t)` in magnitude,
/// the one with the smallest residual of the unsquared relation.
pub(crate) fn fallback_root(k_m: f64, r0_m: f64, t_s: f64, radial_mps: f64) -> Option<f64> {
    let coefficients = quartic_coefficients(k_m, r0_m, t_s, radial_mps);
    if t_s == 0.0 {
        return physical(-radial_mps * r0_m / k_m, k_m, t_s);
    }
    let scale = (radial_mps.abs() * r0_m / k_m.abs()).max(1e-9);
    quartic_roots(coefficients)
        .into_iter()
        .filter(|z| z.im.abs() <= 1e-6 * z.re.abs().max(scale))
        .map(|z| z.re)
        .filter(|&v| physical(v, k_m, t_s).is_some())
        .map(|v| (v, unsquared(v, k_m, r0_m, t_s, radial_mps).abs()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(v, _)| v)
}

/// The four complex roots of `a·x⁴ + b·x³ + c·x² + d·x + e` (`a ≠ 0`) by Ferrari's method through the
/// resolvent cubic, each polished by Newton steps on the original polynomial (the quartic's roots span
/// six orders of magnitude, which the closed form alone resolves poorly for the small ones).
///
/// No allocation. Roots are in no particular order.
pub(crate) fn quartic_roots([a, b, c, d, e]: [f64; 5]) -> [Complex<f64>; 4] {
    let (b, c, d, e) = (b / a, c / a, d / a, e / a);
    // Depressed quartic y⁴ + p·y² + q·y + r with x = y − b/4.
    let shift = -b / 4.0;
    let p = c - 3.0 * b * b / 8.0;
    let q = d - b * c / 2.0 + b * b * b / 8.0;
    let r = e - b * d / 4.0 + b * b * c / 16.0 - 3.0 * b * b * b * b / 256.0;
    let mut roots = [Complex::new(0.0, 0.0); 4];
    // y scales as L = max(√|p|, |r|^¼); q as L³.
    let scale = p.abs().sqrt().max(r.abs().sqrt().sqrt());
    if q.abs() <= 1e-12 * scale * scale * scale {
        // Biquadratic: y² = (−p ± √(p² − 4r)) / 2.
        let disc = Complex::new(p * p - 4.0 * r, 0.0).sqrt();
        let y2 = [(-p + disc) / 2.0, (-p - disc) / 2.0];
        for (i, y2) in y2.iter().enumerate() {
            let y = y2.sqrt();
            roots[2 * i] = y + shift;
            roots[2 * i + 1] = -y + shift;
        }
    } else {
        // Resolvent cubic m³ + p·m² + (p²/4 − r)·m − q²/8 = 0; any root m ≠ 0 splits the quartic into
        // (y² + m + p/2)² = 2m·(y − q/(4m))² … written with s = √(2m).
        let m = cubic_root_nonzero(p, p * p / 4.0 - r, -q * q / 8.0);
        let s = (2.0 * m).sqrt();
        let half = p / 2.0 + m;
        let t = q / (2.0 * s);
        // y² ∓ s·y + (half ± t) = 0.
        let quad = |sign: f64| {
            let bq = -sign * s;
            let cq = half + sign * t;
            let disc = (bq * bq - 4.0 * cq).sqrt();
            [(-bq + disc) / 2.0, (-bq - disc) / 2.0]
        };
        let [y0, y1] = quad(1.0);
        let [y2, y3] = quad(-1.0);
        roots = [y0 + shift, y1 + shift, y2 + shift, y3 + shift];
    }
    for z in &mut roots {
        *z = polish([1.0, b, c, d, e], *z);
    }
    roots
}

/// A root of `m³ + b·m² + c·m + d` with the largest magnitude (never zero when `d ≠ 0`), as a complex
/// number, by Cardano's formula.
fn cubic_root_nonzero(b: f64, c: f64, d: f64) -> Complex<f64> {
    let shift = -b / 3.0;
    let p = c - b * b / 3.0;
    let q = 2.0 * b * b * b / 27.0 - b * c / 3.0 + d;
    let disc = Complex::new(q * q / 4.0 + p * p * p / 27.0, 0.0).sqrt();
    let mut u3 = -q / 2.0 + disc;
    if u3.norm() < (-q / 2.0 - disc).norm() {
        u3 = -q / 2.0 - disc;
    }
    let u = u3.powf(1.0 / 3.0);
    let omega = Complex::new(-0.5, 3f64.sqrt() / 2.0);
    let mut best = Complex::new(0.0, 0.0);
    let mut uk = u;
    for _ in 0..3 {
        let m = if uk.norm() == 0.0 { Complex::new(0.0, 0.0) } else { uk - p / (3.0 * uk) } + shift;
        if m.norm() > best.norm() {
            best = m;
        }
        uk *= omega;
    }
    polish_cubic(b, c, d, best)
}

fn polish_cubic(b: f64, c: f64, d: f64, mut m: Complex<f64>) -> Complex<f64> {
    for _ in 0..3 {
        let f = ((m + b) * m + c) * m + d;
        let df = (3.0 * m + 2.0 * b) * m + c;
        if df.norm() == 0.0 {
            break;
        }
        m -= f / df;
    }
    m
}

fn polish(coefficients: [f64; 5], mut z: Complex<f64>) -> Complex<f64> {
    for _ in 0..4 {
        let mut f = Complex::new(0.0, 0.0);
        let mut df = Complex::new(0.0, 0.0);
        for &a in &coefficients {
            df = df * z + f;
            f = f * z + a;
        }
        if df.norm() == 0.0 || !df.re.is_finite() || !df.im.is_finite() {
            break;
        }
        let step = f / df;
        if !step.re.is_finite() || !step.im.is_finite() {
            break;
        }
        z -= step;
    }
    z
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn eval(c: [f64; 5], x: f64) -> f64 {
        c.iter().fold(0.0, |acc, &a| acc * x + a)
    }

    /// The range rate of a static reflector at (r0, θ) seen from a platform moving at v along α.
    fn radial(v: f64, r0: f64, theta: f64, alpha: f64, t: f64) -> (f64, f64) {
        let k = r0 * (theta - alpha).cos();
        let r = (r0 * r0 - 2.0 * k * v * t + v * v * t * t).sqrt();
        (k, v * (v * t - k) / r)
    }

    #[test]
    fn coefficients_match_the_method_note() {
        // The note's case: v = 0.8 m/s, r0 = 3 m, θ = 30°, α = 10°, t = 47 ms.
        let (k, vr) = radial(0.8, 3.0, 30f64.to_radians(), 10f64.to_radians(), 0.047);
        let c = quartic_coefficients(k, 3.0, 0.047, vr);
        assert!(eval(c, 0.8).abs() < 1e-12 * c[4].abs().max(1e-12), "{}", eval(c, 0.8));
    }

    #[test]
    fn ferrari_finds_true_spurious_and_far_roots() {
        let (v, r0, t) = (0.8, 3.0, 0.047);
        let (k, vr) = radial(v, r0, 30f64.to_radians(), 10f64.to_radians(), t);
        let roots = quartic_roots(quartic_coefficients(k, r0, t, vr));
        let mut real: Vec<f64> = roots.iter().filter(|z| z.im.abs() < 1e-6).map(|z| z.re).collect();
        real.sort_by(f64::total_cmp);
        assert_eq!(real.len(), 4, "{roots:?}");
        // Spurious root near −v with a smaller magnitude (the bias of the authors' min|root| rule).
        assert!(real[0] < 0.0 && real[0].abs() < v && (real[0] + v).abs() < 0.01, "{real:?}");
        assert!((real[1] - v).abs() < 1e-9, "{real:?}");
        assert!(real[2] > 10.0 && real[3] > 10.0, "{real:?}");
    }

    #[test]
    fn consistent_root_is_the_true_one_not_the_smallest_magnitude() {
        let (v, r0, t) = (0.8, 3.0, 0.047);
        let (k, vr) = radial(v, r0, 30f64.to_radians(), 10f64.to_radians(), t);
        let got = consistent_speed(k, r0, t, vr).unwrap();
        assert!((got - v).abs() < 1e-12, "{got}");
        let fallback = fallback_root(k, r0, t, vr).unwrap();
        assert!((fallback - v).abs() < 1e-9, "{fallback}");
    }

    #[test]
    fn zero_range_rate_gives_zero_speed() {
        assert_eq!(consistent_speed(2.0, 2.5, 0.01, 0.0), Some(0.0));
    }

    #[test]
    fn reflector_across_the_motion_gives_no_speed() {
        assert_eq!(consistent_speed(0.0, 2.5, 0.01, 0.1), None);
    }

    proptest! {
        /// Newton on the unsquared relation and Ferrari + the sign check agree, and both recover the
        /// speed that generated the range rate, for either direction of motion.
        #[test]
        fn newton_and_ferrari_agree_with_truth(
            v in -4.0f64..4.0,
            r0 in 0.5f64..10.0,
            theta_deg in -70.0f64..70.0,
            alpha_deg in -30.0f64..30.0,
            t in 1e-4f64..0.05,
        ) {
            let (k, vr) = radial(v, r0, theta_deg.to_radians(), alpha_deg.to_radians(), t);
            prop_assume!(k.abs() > 0.2 && v.abs() * t < 0.2 * k.abs());
            let newton = consistent_speed(k, r0, t, vr).unwrap();
            prop_assert!((newton - v).abs() < 1e-9, "newton {} vs {}", newton, v);
            prop_assume!(v.abs() > 1e-3);
            let ferrari = fallback_root(k, r0, t, vr).unwrap();
            prop_assert!((ferrari - v).abs() < 1e-6 * (1.0 + v.abs()), "ferrari {} vs {}", ferrari, v);
        }
    }
}
