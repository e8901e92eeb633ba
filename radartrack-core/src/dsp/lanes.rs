//! A mixed-radix FFT that transforms [`LANES`] columns at once, one column per lane.
//!
//! The Doppler stage transforms, for every virtual antenna, the loops of [`LANES`] neighbouring range
//! bins. Stored as structure of arrays — `re[j][lane]`, `im[j][lane]` — every butterfly is the same
//! arithmetic on all lanes, with twiddles shared by the lanes, so plain Rust arrays of `f32` compile to
//! vector instructions on every target (SSE2 on x86-64, NEON on aarch64) without `unsafe` or
//! `std::arch`. That matters for loop counts like 182 = 2·7·13, where a one-column FFT library runs
//! its scalar radix-13 and radix-7 codelets.
//!
//! The algorithm is Stockham's autosort decimation in time (natural order in and out, no bit
//! reversal), radix 4, 2 and every odd prime up to [`MAX_RADIX`]; the odd radices use the symmetric
//! form of the direct DFT (the sums and differences of inputs q and p − q), fully unrolled per radix.
//! Lengths with a larger prime factor are not planned ([`LaneFft::new`] returns `None`); the caller
//! uses a general FFT for them.

use std::f64::consts::TAU;

/// Columns transformed together: 8 × f32 is one AVX register, two SSE/NEON registers.
pub(super) const LANES: usize = 8;

/// One value of each of the [`LANES`] columns.
pub(super) type Lanes = [f32; LANES];

/// The largest prime radix planned.
pub(super) const MAX_RADIX: usize = 31;

/// One radix-p pass of the Stockham transform.
#[derive(Debug, Clone)]
struct Stage {
    radix: usize,
    /// Length of the sub-transforms before this pass.
    before: usize,
    /// Sub-transforms after this pass: len / (before · radix).
    rest: usize,
    /// `W_{before·p}^{q·k}` for k in 0..before, q in 1..p, row-major by k: (cos, −sin) pairs.
    twiddles: Vec<(f32, f32)>,
    /// cos(2π·k·q/p) for k, q in 1..=(p − 1)/2, row-major by k (odd radices).
    cos: Vec<f32>,
    /// sin(2π·k·q/p), the same shape.
    sin: Vec<f32>,
}

/// A forward FFT plan of one length for blocks of [`LANES`] columns.
#[derive(Debug, Clone)]
pub(super) struct LaneFft {
    len: usize,
    stages: Vec<Stage>,
}

/// Real and imaginary parts of one block of columns, `len` values per lane.
#[derive(Debug, Clone)]
pub(super) struct LaneBuf {
    pub(super) re: Vec<Lanes>,
    pub(super) im: Vec<Lanes>,
}

impl LaneBuf {
    /// A zeroed buffer of `len` values per lane.
    pub(super) fn new(len: usize) -> Self {
        Self { re: vec![[0.0; LANES]; len], im: vec![[0.0; LANES]; len] }
    }
}

/// The radices of `len`, largest first (so the first pass, which needs no twiddles, does the most
/// work), 4 before 2; `None` if a prime factor exceeds [`MAX_RADIX`].
fn factor(len: usize) -> Option<Vec<usize>> {
    let mut rest = len;
    let mut radices = Vec::new();
    let mut p = 3;
    while p <= MAX_RADIX {
        while rest.is_multiple_of(p) {
            radices.push(p);
            rest /= p;
        }
        p += 2;
    }
    while rest.is_multiple_of(4) {
        radices.push(4);
        rest /= 4;
    }
    if rest.is_multiple_of(2) {
        radices.push(2);
        rest /= 2;
    }
    if rest != 1 {
        return None;
    }
    radices.sort_unstable_by(|a, b| b.cmp(a));
    Some(radices)
}

impl LaneFft {
    /// A plan for `len` points, or `None` when `len` is 0 or has a prime factor above
    /// [`MAX_RADIX`].
    pub(super) fn new(len: usize) -> Option<Self> {
        if len == 0 {
            return None;
        }
        let radices = factor(len)?;
        let mut before = 1;
        let mut stages = Vec::with_capacity(radices.len());
        for &p in &radices {
            let span = before * p;
            let mut twiddles = Vec::with_capacity(before * (p - 1));
            for k in 0..before {
                for q in 1..p {
                    let angle = TAU * (q * k) as f64 / span as f64;
                    twiddles.push((angle.cos() as f32, -angle.sin() as f32));
                }
            }
            let half = (p - 1) / 2;
            let (mut cos, mut sin) = (Vec::new(), Vec::new());
            if p % 2 == 1 {
                for k in 1..=half {
                    for q in 1..=half {
                        let angle = TAU * ((k * q) % p) as f64 / p as f64;
                        cos.push(angle.cos() as f32);
                        sin.push(angle.sin() as f32);
                    }
                }
            }
            stages.push(Stage { radix: p, before, rest: len / span, twiddles, cos, sin });
            before = span;
        }
        Some(Self { len, stages })
    }

    /// Transforms `data` in place (forward, unnormalised: X[k] = Σ x[n]·e^(−2πi·kn/N)), using `tmp`
    /// (the same length) as the other half of the ping-pong.
    ///
    /// # Panics
    ///
    /// If a buffer is shorter than the plan's length.
    pub(super) fn process(&self, data: &mut LaneBuf, tmp: &mut LaneBuf) {
        let n = self.len;
        let (mut src, mut dst) = (data, tmp);
        let mut swapped = false;
        for stage in &self.stages {
            let (sr, si) = (&src.re[..n], &src.im[..n]);
            let (dr, di) = (&mut dst.re[..n], &mut dst.im[..n]);
            match stage.radix {
                2 => pass::<2>(stage, sr, si, dr, di),
                3 => pass::<3>(stage, sr, si, dr, di),
                4 => pass::<4>(stage, sr, si, dr, di),
                5 => pass::<5>(stage, sr, si, dr, di),
                7 => pass::<7>(stage, sr, si, dr, di),
                11 => pass::<11>(stage, sr, si, dr, di),
                13 => pass::<13>(stage, sr, si, dr, di),
                17 => pass::<17>(stage, sr, si, dr, di),
                19 => pass::<19>(stage, sr, si, dr, di),
                23 => pass::<23>(stage, sr, si, dr, di),
                29 => pass::<29>(stage, sr, si, dr, di),
                31 => pass::<31>(stage, sr, si, dr, di),
                // `factor` plans only the radices above.
                _ => unreachable!("radix {} is not planned", stage.radix),
            }
            std::mem::swap(&mut src, &mut dst);
            swapped = !swapped;
        }
        if swapped {
            // The result is in `tmp` (now `src`); `dst` is `data`.
            dst.re[..n].copy_from_slice(&src.re[..n]);
            dst.im[..n].copy_from_slice(&src.im[..n]);
        }
    }
}

#[inline(always)]
fn add(a: Lanes, b: Lanes) -> Lanes {
    std::array::from_fn(|i| a[i] + b[i])
}

#[inline(always)]
fn sub(a: Lanes, b: Lanes) -> Lanes {
    std::array::from_fn(|i| a[i] - b[i])
}

/// a + b·c for a scalar c.
#[inline(always)]
fn mul_add(a: Lanes, b: Lanes, c: f32) -> Lanes {
    std::array::from_fn(|i| a[i] + b[i] * c)
}

/// One radix-`P` pass: sub-transforms of length `before` become ones of length `before · P`.
///
/// Input index (k, q, c) = k·rest·P + q·rest + c, output index (k + before·j)·rest + c, for twiddle
/// row k < before, input q < P, output j < P and sub-transform c < rest.
#[inline(always)]
fn pass<const P: usize>(
    stage: &Stage,
    src_re: &[Lanes],
    src_im: &[Lanes],
    dst_re: &mut [Lanes],
    dst_im: &mut [Lanes],
) {
    let (before, rest) = (stage.before, stage.rest);
    for k in 0..before {
        let twiddles = &stage.twiddles[k * (P - 1)..(k + 1) * (P - 1)];
        for c in 0..rest {
            let mut re = [[0.0f32; LANES]; P];
            let mut im = [[0.0f32; LANES]; P];
            let base = k * rest * P + c;
            for q in 0..P {
                re[q] = src_re[base + q * rest];
                im[q] = src_im[base + q * rest];
            }
            if k > 0 {
                for q in 1..P {
                    let (wr, wi) = twiddles[q - 1];
                    let (xr, xi) = (re[q], im[q]);
                    re[q] = std::array::from_fn(|i| xr[i] * wr - xi[i] * wi);
                    im[q] = std::array::from_fn(|i| xr[i] * wi + xi[i] * wr);
                }
            }
            match P {
                2 => butterfly2(&mut re, &mut im),
                4 => butterfly4(&mut re, &mut im),
                _ => butterfly_odd::<P>(&mut re, &mut im, &stage.cos, &stage.sin),
            }
            for j in 0..P {
                let out = (k + before * j) * rest + c;
                dst_re[out] = re[j];
                dst_im[out] = im[j];
            }
        }
    }
}

#[inline(always)]
fn butterfly2<const P: usize>(re: &mut [Lanes; P], im: &mut [Lanes; P]) {
    let (r0, r1, i0, i1) = (re[0], re[1], im[0], im[1]);
    re[0] = add(r0, r1);
    im[0] = add(i0, i1);
    re[1] = sub(r0, r1);
    im[1] = sub(i0, i1);
}

/// X[j] = Σ x[q]·(−i)^(qj).
#[inline(always)]
fn butterfly4<const P: usize>(re: &mut [Lanes; P], im: &mut [Lanes; P]) {
    let (r0, r1, r2, r3) = (re[0], re[1], re[2], re[3]);
    let (i0, i1, i2, i3) = (im[0], im[1], im[2], im[3]);
    let (sr02, si02, dr02, di02) = (add(r0, r2), add(i0, i2), sub(r0, r2), sub(i0, i2));
    let (sr13, si13, dr13, di13) = (add(r1, r3), add(i1, i3), sub(r1, r3), sub(i1, i3));
    re[0] = add(sr02, sr13);
    im[0] = add(si02, si13);
    re[2] = sub(sr02, sr13);
    im[2] = sub(si02, si13);
    // X1 = (x0 − x2) − i·(x1 − x3), X3 = (x0 − x2) + i·(x1 − x3).
    re[1] = add(dr02, di13);
    im[1] = sub(di02, dr13);
    re[3] = sub(dr02, di13);
    im[3] = add(di02, dr13);
}

/// The direct DFT of odd length `P` in its symmetric form: with s_q = x_q + x_(P−q) and
/// d_q = x_q − x_(P−q), X_j = x_0 + Σ s_q·cos θ − i·Σ d_q·sin θ and X_(P−j) the same with +i, where
/// θ = 2π·qj/P and q, j run over 1..=(P − 1)/2.
#[inline(always)]
fn butterfly_odd<const P: usize>(
    re: &mut [Lanes; P],
    im: &mut [Lanes; P],
    cos: &[f32],
    sin: &[f32],
) {
    let half = (P - 1) / 2;
    let mut sr = [[0.0f32; LANES]; P];
    let mut si = [[0.0f32; LANES]; P];
    let mut dr = [[0.0f32; LANES]; P];
    let mut di = [[0.0f32; LANES]; P];
    let (r0, i0) = (re[0], im[0]);
    let (mut tr, mut ti) = (r0, i0);
    for q in 1..=half {
        sr[q] = add(re[q], re[P - q]);
        si[q] = add(im[q], im[P - q]);
        dr[q] = sub(re[q], re[P - q]);
        di[q] = sub(im[q], im[P - q]);
        tr = add(tr, sr[q]);
        ti = add(ti, si[q]);
    }
    re[0] = tr;
    im[0] = ti;
    for j in 1..=half {
        let (cos, sin) = (&cos[(j - 1) * half..j * half], &sin[(j - 1) * half..j * half]);
        let (mut ar, mut ai) = (r0, i0);
        let (mut br, mut bi) = ([0.0f32; LANES], [0.0f32; LANES]);
        for q in 1..=half {
            ar = mul_add(ar, sr[q], cos[q - 1]);
            ai = mul_add(ai, si[q], cos[q - 1]);
            br = mul_add(br, di[q], sin[q - 1]);
            bi = mul_add(bi, dr[q], sin[q - 1]);
        }
        re[j] = add(ar, br);
        im[j] = sub(ai, bi);
        re[P - j] = sub(ar, br);
        im[P - j] = add(ai, bi);
    }
}

#[cfg(test)]
mod tests {
    use num_complex::Complex;

    use super::*;

    /// Direct DFT in f64.
    fn naive(x: &[Complex<f64>]) -> Vec<Complex<f64>> {
        let n = x.len();
        (0..n)
            .map(|k| {
                x.iter()
                    .enumerate()
                    .map(|(i, v)| {
                        v * Complex::from_polar(1.0, -TAU * ((k * i) % n) as f64 / n as f64)
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn factors_largest_first_and_refuses_large_primes() {
        assert_eq!(factor(182), Some(vec![13, 7, 2]));
        assert_eq!(factor(256), Some(vec![4, 4, 4, 4]));
        assert_eq!(factor(128), Some(vec![4, 4, 4, 2]));
        assert_eq!(factor(255), Some(vec![17, 5, 3]));
        assert_eq!(factor(1), Some(vec![]));
        assert_eq!(factor(2 * 37), None);
        assert_eq!(factor(251), None);
        assert!(LaneFft::new(0).is_none());
    }

    #[test]
    fn every_lane_matches_the_direct_dft_for_many_lengths() {
        let mut seed = 0x5eed_u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((seed >> 33) as f64 / f64::from(1u32 << 31)) - 0.5
        };
        for len in
            [1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 16, 20, 26, 31, 60, 64, 91, 128, 182, 210, 255, 256]
        {
            let fft = LaneFft::new(len).unwrap();
            assert_eq!(fft.len, len);
            let columns: Vec<Vec<Complex<f64>>> = (0..LANES)
                .map(|_| (0..len).map(|_| Complex::new(next(), next())).collect())
                .collect();
            let mut data = LaneBuf::new(len);
            for (lane, column) in columns.iter().enumerate() {
                for (j, x) in column.iter().enumerate() {
                    data.re[j][lane] = x.re as f32;
                    data.im[j][lane] = x.im as f32;
                }
            }
            let mut tmp = LaneBuf::new(len);
            fft.process(&mut data, &mut tmp);
            for (lane, column) in columns.iter().enumerate() {
                let expect = naive(column);
                let scale = expect.iter().map(|x| x.norm()).fold(0.0, f64::max);
                for (j, e) in expect.iter().enumerate() {
                    let got =
                        Complex::new(f64::from(data.re[j][lane]), f64::from(data.im[j][lane]));
                    assert!(
                        (got - e).norm() <= 2e-6 * scale * (len as f64).log2().max(1.0),
                        "len {len}, lane {lane}, bin {j}: {got} vs {e}"
                    );
                }
            }
        }
    }
}
