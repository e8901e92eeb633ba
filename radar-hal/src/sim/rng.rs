//! A small seeded random-number generator for the simulator: SplitMix64 (Steele, Lea & Flood, 2014),
//! with Marsaglia and Tsang's ziggurat (2000) for Gaussian noise. Deterministic for a seed, which the
//! tests' seeds rely on.

use std::sync::OnceLock;

/// SplitMix64.
#[derive(Debug, Clone)]
pub(crate) struct Rng {
    state: u64,
}

/// Layers of the ziggurat.
const ZIG_LAYERS: usize = 128;
/// Where the normal's tail starts in Marsaglia and Tsang's 128-layer ziggurat.
const ZIG_R: f64 = 3.442_619_855_899;
/// The area of each layer.
const ZIG_V: f64 = 9.912_563_035_262_17e-3;

/// The ziggurat's tables: the layers' right edges `x[i]` (`x[0]` the base's equivalent width,
/// `x[ZIG_LAYERS] = 0`) and the density there `f[i]`.
pub(crate) struct Ziggurat {
    x: [f64; ZIG_LAYERS + 1],
    f: [f64; ZIG_LAYERS + 1],
    /// `x[i]·2⁻²⁴`: a 25-bit signed draw `s` times this is `u·x[i]` with `u = s·2⁻²⁴`, to the bit.
    x_24: [f64; ZIG_LAYERS],
    /// The fast path's test `|u·x[i]| < x[i + 1]` as `|s| < accept_24[i]`, found by evaluating that
    /// very test, so the two agree for every draw (kept for the tests).
    #[cfg(test)]
    accept_24: [u32; ZIG_LAYERS],
    /// The same test as one unsigned comparison: `|s| < k` ⇔ `(s + k − 1) as u32 < 2k − 1`
    /// (for k ≥ 1; (0, 0), which accepts nothing, for k = 0).
    accept_window: [(i32, u32); ZIG_LAYERS],
    /// Lines `c₀ + c₁·|x|` below and above the density on each layer's wedge (see [`Squeeze`]).
    squeeze: [Squeeze; ZIG_LAYERS],
}

/// Two lines that bound the density `e^{−x²/2}` on a layer's wedge, `x[i + 1] ≤ |x| ≤ x[i]`, with a
/// margin far above their rounding and the library `exp`'s error: the density is convex beyond 1
/// and concave below, so there the chord and the tangent at the wedge's middle are on either side of
/// it. A draw below the lower line is accepted and one above the upper rejected without the `exp`,
/// so every decision is the one the `exp` would make. Layers 0 (the base) and the one about
/// |x| = 1 have lines that decide nothing.
#[derive(Debug, Clone, Copy)]
struct Squeeze {
    below: (f64, f64),
    above: (f64, f64),
}

impl Squeeze {
    /// Absolute margin on the density (at most 1): the lines and the library `exp` are each within
    /// a few 1e-16 of the density.
    const MARGIN: f64 = 1e-12;
    const UNDECIDED: Self = Self { below: (-1.0, 0.0), above: (2.0, 0.0) };

    fn of_layer(x: &[f64; ZIG_LAYERS + 1], f: &[f64; ZIG_LAYERS + 1], i: usize) -> Self {
        let (lo, hi) = (x[i + 1], x[i]);
        if i == 0 || (lo < 1.0 && hi > 1.0) {
            return Self::UNDECIDED;
        }
        // The chord through (x[i + 1], f[i + 1]) and (x[i], f[i]).
        let slope = (f[i] - f[i + 1]) / (hi - lo);
        let chord = (f[i + 1] - slope * lo, slope);
        // The tangent at the middle m: e^{−m²/2}·(1 − m·(|x| − m)).
        let m = 0.5 * (lo + hi);
        let fm = (-0.5 * m * m).exp();
        let tangent = (fm * (1.0 + m * m), -fm * m);
        let (below, above) = if lo >= 1.0 { (tangent, chord) } else { (chord, tangent) };
        Self { below: (below.0 - Self::MARGIN, below.1), above: (above.0 + Self::MARGIN, above.1) }
    }

    /// Whether `y < e^{−x²/2}` as the library `exp` decides it, with `exp` called only where the
    /// lines do not decide.
    #[inline(always)]
    fn below_density(&self, x: f64, y: f64) -> bool {
        let a = x.abs();
        if y < self.below.0 + self.below.1 * a {
            true
        } else if y > self.above.0 + self.above.1 * a {
            false
        } else {
            y < (-0.5 * x * x).exp()
        }
    }
}

fn ziggurat() -> &'static Ziggurat {
    static TABLES: OnceLock<Ziggurat> = OnceLock::new();
    TABLES.get_or_init(|| {
        let density = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; ZIG_LAYERS + 1];
        let mut f = [0.0; ZIG_LAYERS + 1];
        x[0] = ZIG_V / density(ZIG_R);
        x[1] = ZIG_R;
        for i in 2..ZIG_LAYERS {
            x[i] = (-2.0 * (ZIG_V / x[i - 1] + density(x[i - 1])).ln()).sqrt();
        }
        x[ZIG_LAYERS] = 0.0;
        for i in 0..=ZIG_LAYERS {
            f[i] = density(x[i]);
        }
        let scale = 1.0 / f64::from(1u32 << 24);
        let x_24 = std::array::from_fn(|i| x[i] * scale);
        let accept_24 = std::array::from_fn(|i| {
            // The least |s| the test rejects (it is monotone in |s|), by bisection.
            let accepted = |s: u32| f64::from(s) * x_24[i] < x[i + 1];
            let (mut lo, mut hi) = (0u32, 1u32 << 24);
            if accepted(hi) {
                return hi + 1;
            }
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if accepted(mid) {
                    lo = mid + 1;
                } else {
                    hi = mid;
                }
            }
            lo
        });
        let accept_window = accept_24.map(|k: u32| match k.checked_sub(1) {
            Some(k1) => (k1.cast_signed(), 2 * k - 1),
            None => (0, 0),
        });
        let squeeze = std::array::from_fn(|i| Squeeze::of_layer(&x, &f, i));
        Ziggurat {
            x,
            f,
            x_24,
            squeeze,
            #[cfg(test)]
            accept_24,
            accept_window,
        }
    })
}

/// SplitMix64's output function.
#[inline(always)]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// One normal draw from 32 bits of the generator's last draw; the fast path tests the layer by an
/// integer comparison. The generator's state is a local, so that it stays in a register outside the
/// rare slow path.
#[inline(always)]
fn normal_of_half_in(state: &mut u64, z: &Ziggurat, half: u32) -> f64 {
    let layer = (half & (ZIG_LAYERS as u32 - 1)) as usize;
    // s ∈ [−2²⁴, 2²⁴): u = s·2⁻²⁴ ∈ [−1, 1).
    let s = (half >> 7).cast_signed() - (1 << 24);
    let (offset, width) = z.accept_window[layer];
    if (s + offset).cast_unsigned() < width {
        f64::from(s) * z.x_24[layer]
    } else {
        let (x, next) = normal_slow(*state, z, layer, f64::from(s) * (1.0 / f64::from(1u32 << 24)));
        *state = next;
        x
    }
}

/// [`Rng::normal_from`] on a generator in `state`: the draw and the state after it.
#[cold]
#[inline(never)]
fn normal_slow(state: u64, z: &Ziggurat, layer: usize, u: f64) -> (f64, u64) {
    let mut g = Rng { state };
    let x = g.normal_from(z, layer, u);
    (x, g.state)
}

impl Rng {
    /// Fills `out` with pairs of independent standard normal draws times `sigma`, each pair from one
    /// 64-bit draw in the usual case: each normal from its own 32 bits (7 for the layer, 25 for sign
    /// and position: steps of 2⁻²⁴ of the layer's width, far below any use here), the low half first.
    pub(crate) fn fill_normal_pairs(&mut self, z: &Ziggurat, sigma: f64, out: &mut [[f64; 2]]) {
        let mut state = self.state;
        for pair in out {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let bits = mix(state);
            let a = normal_of_half_in(&mut state, z, bits as u32);
            let b = normal_of_half_in(&mut state, z, (bits >> 32) as u32);
            *pair = [sigma * a, sigma * b];
        }
        self.state = state;
    }

    pub(crate) fn new(seed: u64) -> Self {
        Self { state: seed ^ 0x853c_49e6_748f_ea9b }
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix(self.state)
    }

    /// Uniform in [0, 1).
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal: the ziggurat, one 64-bit draw for the usual case (the layer from the low 7
    /// bits, the sign and position from the high 53, so they are independent).
    pub(crate) fn normal(&mut self) -> f64 {
        let bits = self.next_u64();
        let layer = (bits & (ZIG_LAYERS as u64 - 1)) as usize;
        // Uniform in [−1, 1).
        let u = 2.0 * ((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0;
        self.normal_from(ziggurat(), layer, u)
    }

    /// The ziggurat's tables, for [`fill_normal_pairs`](Self::fill_normal_pairs).
    pub(crate) fn ziggurat() -> &'static Ziggurat {
        ziggurat()
    }

    /// Fills `out` with normal draws times `sigma`, two per 64-bit draw in the usual case
    /// ([`fill_normal_pairs`](Self::fill_normal_pairs)).
    #[cfg(test)]
    pub(crate) fn fill_normal(&mut self, out: &mut [f64], sigma: f64) {
        let (pairs, rest) = out.as_chunks_mut::<2>();
        self.fill_normal_pairs(ziggurat(), sigma, pairs);
        for x in rest {
            *x = sigma * self.normal();
        }
    }

    /// The ziggurat from a first draw of `layer` and `u` ∈ [−1, 1).
    #[cold]
    #[inline(never)]
    fn normal_from(&mut self, z: &Ziggurat, mut layer: usize, mut u: f64) -> f64 {
        loop {
            let x = u * z.x[layer];
            if x.abs() < z.x[layer + 1] {
                return x; // inside the layer's rectangle below the next layer: accepted outright
            }
            if layer == 0 {
                return self.tail(u.signum());
            }
            let y = z.f[layer] + self.uniform() * (z.f[layer + 1] - z.f[layer]);
            if z.squeeze[layer].below_density(x, y) {
                return x;
            }
            let bits = self.next_u64();
            layer = (bits & (ZIG_LAYERS as u64 - 1)) as usize;
            u = 2.0 * ((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0;
        }
    }

    /// A normal draw beyond `ZIG_R`, with `sign` (Marsaglia's tail method).
    fn tail(&mut self, sign: f64) -> f64 {
        loop {
            let x = -(1.0 - self.uniform()).ln() / ZIG_R;
            let y = -(1.0 - self.uniform()).ln();
            if 2.0 * y >= x * x {
                return sign * (ZIG_R + x);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_has_unit_variance() {
        let mut rng = Rng::new(7);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn normal_has_gaussian_tails_and_kurtosis() {
        let mut rng = Rng::new(11);
        let n = 400_000;
        let mut xs: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        check_gaussian(&xs);
        rng.fill_normal(&mut xs, 1.0);
        check_gaussian(&xs);
        // Pairs from one 64-bit draw are not correlated.
        let corr = xs.chunks_exact(2).map(|p| p[0] * p[1]).sum::<f64>() / (n / 2) as f64;
        assert!(corr.abs() < 0.01, "{corr}");
        rng.fill_normal(&mut xs, 6.0);
        let var = xs.iter().map(|x| x * x).sum::<f64>() / n as f64;
        assert!((var - 36.0).abs() < 0.5, "{var}");
    }

    fn check_gaussian(xs: &[f64]) {
        let n = xs.len();
        let m4 = xs.iter().map(|x| x.powi(4)).sum::<f64>() / n as f64;
        assert!((m4 - 3.0).abs() < 0.05, "fourth moment {m4}");
        // P(|x| > 1) = 0.3173, P(|x| > 2) = 0.0455, P(|x| > 3) = 0.0027, P(|x| > 3.5) = 4.65e-4 (beyond
        // the ziggurat's base).
        for (k, p) in [(1.0, 0.3173), (2.0, 0.0455), (3.0, 0.0027), (3.5, 4.65e-4)] {
            let got = xs.iter().filter(|x| x.abs() > k).count() as f64 / n as f64;
            let sd = (p * (1.0 - p) / n as f64).sqrt();
            assert!((got - p).abs() < 4.0 * sd, "P(|x| > {k}) = {got}, expected {p}");
        }
        let positive = xs.iter().filter(|&&x| x > 0.0).count() as f64 / n as f64;
        assert!((positive - 0.5).abs() < 0.004, "{positive}");
    }

    #[test]
    fn ziggurat_layers_have_equal_areas() {
        let z = ziggurat();
        for i in 1..ZIG_LAYERS {
            let area = z.x[i] * (z.f[i + 1] - z.f[i]);
            assert!((area - ZIG_V).abs() < 1e-9, "layer {i}: {area}");
        }
        assert!(z.x[ZIG_LAYERS - 1] > 0.0 && z.x[ZIG_LAYERS - 1] < 0.3);
    }

    #[test]
    fn squeeze_decides_as_the_exp_does_and_spares_most_of_them() {
        let z = ziggurat();
        let mut g = Rng::new(23);
        let (mut tests, mut decided) = (0, 0);
        for layer in 1..ZIG_LAYERS {
            let q = &z.squeeze[layer];
            for k in 0..4000 {
                // A wedge point, as the slow path sees it, and a height in the layer; every tenth
                // height right at the density or one ulp either side.
                let x = g.range(z.x[layer + 1], z.x[layer]) * if k % 2 == 0 { 1.0 } else { -1.0 };
                let density = (-0.5 * x * x).exp();
                let y = match k % 30 {
                    0 => density,
                    10 => density.next_up(),
                    20 => density.next_down(),
                    _ => z.f[layer] + g.uniform() * (z.f[layer + 1] - z.f[layer]),
                };
                assert_eq!(q.below_density(x, y), y < density, "layer {layer}, x {x}, y {y}");
                let a = x.abs();
                tests += 1;
                if y < q.below.0 + q.below.1 * a || y > q.above.0 + q.above.1 * a {
                    decided += 1;
                }
            }
            // Both lines on their side of the density over the whole wedge, ends included.
            for a in [z.x[layer + 1], z.x[layer], 0.5 * (z.x[layer] + z.x[layer + 1])] {
                let density = (-0.5 * a * a).exp();
                assert!(q.below.0 + q.below.1 * a < density, "layer {layer} at {a}");
                assert!(q.above.0 + q.above.1 * a > density, "layer {layer} at {a}");
            }
        }
        // The lines decide most draws without the `exp` (not the tenth at the density, nor the
        // layer about 1).
        assert!(decided * 10 > tests * 8, "{decided} of {tests}");
    }

    #[test]
    fn integer_acceptance_agrees_with_the_floating_test_at_every_threshold() {
        let z = ziggurat();
        for i in 0..ZIG_LAYERS {
            let float_accepts = |s: i32| {
                let u = f64::from(s) * (1.0 / f64::from(1u32 << 24));
                (u * z.x[i]).abs() < z.x[i + 1]
            };
            let k = i64::from(z.accept_24[i]);
            // Both sides of the threshold, both signs, and the range's ends.
            for a in [k - 2, k - 1, k, k + 1, 0, 1 << 24] {
                let Ok(a) = i32::try_from(a.clamp(0, 1 << 24)) else { continue };
                for s in [a, -a] {
                    if s == 1 << 24 {
                        continue; // s ∈ [−2²⁴, 2²⁴)
                    }
                    let int_accepts = i64::from(s.unsigned_abs()) < k;
                    assert_eq!(int_accepts, float_accepts(s), "layer {i}, s {s}");
                    let (offset, width) = z.accept_window[i];
                    let window_accepts = (s + offset).cast_unsigned() < width;
                    assert_eq!(window_accepts, int_accepts, "layer {i}, s {s}");
                    let u = f64::from(s) * (1.0 / f64::from(1u32 << 24));
                    assert_eq!((f64::from(s) * z.x_24[i]).to_bits(), (u * z.x[i]).to_bits());
                }
            }
        }
    }
}
