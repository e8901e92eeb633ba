//! Reflectors that share a range bin, told apart by their directions.
//!
//! A range bin's value on one virtual antenna is the sum of every reflector within the range window's
//! main lobe. With few loops the Doppler cannot split two static reflectors at one range (on a 20-loop
//! frame a bin spans 0.47 m/s of radial speed), so the phase series of a bin that holds a second
//! reflector at another angle advances at a mixture of their two range rates, and the speed it gives
//! is neither's. Their directions differ, though, and the array sees that: on every loop the antenna
//! vector is `x = Σⱼ αⱼ·gⱼ` with `gⱼ` reflector `j`'s steering vector (its two-way path to each virtual
//! antenna's phase centre, and its motion between the TX slots of a loop) and `αⱼ` its complex
//! amplitude on that loop. Least squares over the antennas gives the `αⱼ`; the other reflectors'
//! terms are then subtracted from every antenna's series, which keeps each antenna's own noise and
//! geometry for the per-series speeds.

use num_complex::Complex;

use super::tracking::norm;

/// At most this many reflectors (the candidate and its neighbours) are separated in one bin.
pub(crate) const MAX_SOURCES: usize = 4;

/// A neighbour is removed when its fitted power is at least this share of the bin's power per antenna.
const MIN_NEIGHBOUR_SHARE: f32 = 0.05;

/// Steering vector of a reflector at `position_m` (relative to the radar) whose phase advances by
/// `advance_rad` per loop: `exp(i·(|p − cₖ|/m + advance·τₖ/T))` for each virtual antenna `k` with phase
/// centre `cₖ` and slot offset `τₖ`, where `m` is the range per radian of phase (signed) and `T` the
/// loop period. Written into `out` (one value per antenna), relative to the radar origin's range.
pub(crate) fn steering(
    position_m: [f64; 3],
    advance_rad: f64,
    centres_m: &[[f64; 3]],
    slot_offsets_s: &[f64],
    loop_period_s: f64,
    m_per_rad: f64,
    out: &mut [Complex<f64>],
) {
    let r0 = norm(position_m);
    for ((g, c), tau) in out.iter_mut().zip(centres_m).zip(slot_offsets_s) {
        let rel = [position_m[0] - c[0], position_m[1] - c[1], position_m[2] - c[2]];
        let angle = (norm(rel) - r0) / m_per_rad + advance_rad * tau / loop_period_s;
        *g = Complex::from_polar(1.0, angle);
    }
}

/// Multiplies the steering vector `own` (slot-major: `antennas / rx` slots of `rx` values, slots evenly
/// spaced in time) by the slot-to-slot phase ramp the series show: the phase of
/// `Σₗ Σₛ yₛ₊₁(l)·yₛ(l)*`, with `yₛ(l)` the slot's RX beamformed toward `own`. That ramp is the
/// reflector's motion between the TX slots of a loop, which `own` cannot hold when the platform's
/// velocity is not known yet.
pub(crate) fn fit_slot_ramp(
    series: &[Complex<f32>],
    rx: usize,
    (stride, loops): (usize, usize),
    own: &mut [Complex<f64>],
) {
    let slots = own.len() / rx.max(1);
    if slots < 2 {
        return;
    }
    let beam = |slot: usize, l: usize| -> Complex<f64> {
        (0..rx)
            .map(|r| {
                let k = slot * rx + r;
                let x = series[k * stride + l];
                own[k].conj() * Complex::new(f64::from(x.re), f64::from(x.im))
            })
            .sum()
    };
    let mut c = Complex::new(0.0, 0.0);
    for l in 0..loops {
        for slot in 0..slots - 1 {
            c += beam(slot + 1, l) * beam(slot, l).conj();
        }
    }
    if c.norm() == 0.0 {
        return;
    }
    let step = c / c.norm();
    let mut turn = Complex::new(1.0, 0.0);
    for slot in 0..slots {
        for g in &mut own[slot * rx..(slot + 1) * rx] {
            *g *= turn;
        }
        turn *= step;
    }
}

/// |gᵢᴴ·gⱼ| / N: how alike two steering vectors are (1 for one direction, 0 for orthogonal ones).
pub(crate) fn coherence(a: &[Complex<f64>], b: &[Complex<f64>]) -> f64 {
    let dot: Complex<f64> = a.iter().zip(b).map(|(x, y)| x.conj() * y).sum();
    dot.norm() / a.len().max(1) as f64
}

/// Removes from `series` (antenna-major: `antennas` runs of `stride` values, the first `loops` of each
/// in use) the terms of the reflectors whose steering vectors are `steer[1..sources]`, keeping
/// reflector 0's (`steer[0]`). `steer` holds `sources` runs of `antennas` values; `alpha` is scratch for
/// `(MAX_SOURCES − 1)·loops` amplitudes. Returns `false` (and leaves `series` alone) when the
/// directions are too alike to solve for (a Gram matrix that is numerically singular).
pub(crate) fn remove_others(
    series: &mut [Complex<f32>],
    antennas: usize,
    (stride, loops): (usize, usize),
    steer: &[Complex<f64>],
    sources: usize,
    alpha: &mut [Complex<f32>],
) -> bool {
    let s = sources.min(MAX_SOURCES);
    if s < 2
        || steer.len() < s * antennas
        || loops > stride
        || series.len() < antennas * stride
        || alpha.len() < (s - 1) * loops
    {
        return false;
    }
    // Gram matrix Gᴴ·G and its inverse by Gauss–Jordan with partial pivoting (s ≤ 4).
    let zero = Complex::new(0.0, 0.0);
    let mut gram = [[zero; 2 * MAX_SOURCES]; MAX_SOURCES];
    for i in 0..s {
        for j in 0..s {
            let gi = &steer[i * antennas..(i + 1) * antennas];
            let gj = &steer[j * antennas..(j + 1) * antennas];
            gram[i][j] = gi.iter().zip(gj).map(|(a, b)| a.conj() * b).sum();
        }
        gram[i][s + i] = Complex::new(1.0, 0.0);
    }
    for col in 0..s {
        let pivot = (col..s)
            .max_by(|&a, &b| gram[a][col].norm().total_cmp(&gram[b][col].norm()))
            .unwrap_or(col);
        // A condition worse than this leaves the amplitudes to the noise.
        if gram[pivot][col].norm() < 0.05 * antennas as f64 {
            return false;
        }
        gram.swap(col, pivot);
        let inv = Complex::new(1.0, 0.0) / gram[col][col];
        for v in &mut gram[col][..2 * s] {
            *v *= inv;
        }
        let pivot_row = gram[col];
        for (row, values) in gram.iter_mut().enumerate().take(s) {
            let f = values[col];
            if row != col && f != zero {
                for (v, p) in values[..2 * s].iter_mut().zip(&pivot_row[..2 * s]) {
                    *v -= f * p;
                }
            }
        }
    }
    // The amplitude of reflector j on loop l is wⱼᴴ·x(l) with wⱼᴴ = row j of (GᴴG)⁻¹·Gᴴ; each
    // antenna's run is read and written contiguously over the loops.
    let alpha = &mut alpha[..(s - 1) * loops];
    alpha.fill(Complex::new(0.0, 0.0));
    for k in 0..antennas {
        let x = &series[k * stride..k * stride + loops];
        for j in 1..s {
            let w: Complex<f64> =
                (0..s).map(|m| gram[j][s + m] * steer[m * antennas + k].conj()).sum();
            let w = Complex::new(w.re as f32, w.im as f32);
            for (a, x) in alpha[(j - 1) * loops..j * loops].iter_mut().zip(x) {
                *a += w * x;
            }
        }
    }
    // A neighbour too weak to matter (a track whose reflector is gone) is left in: its fit is noise.
    let per_antenna: f32 = (0..antennas)
        .map(|k| series[k * stride..k * stride + loops].iter().map(|x| x.norm_sqr()).sum::<f32>())
        .sum::<f32>()
        / antennas as f32;
    let min_power = MIN_NEIGHBOUR_SHARE * per_antenna;
    let mut strong = [false; MAX_SOURCES];
    for j in 1..s {
        let power: f32 = alpha[(j - 1) * loops..j * loops].iter().map(|a| a.norm_sqr()).sum();
        strong[j] = power >= min_power;
    }
    for k in 0..antennas {
        let x = &mut series[k * stride..k * stride + loops];
        for j in (1..s).filter(|&j| strong[j]) {
            let g = steer[j * antennas + k];
            let g = Complex::new(g.re as f32, g.im as f32);
            for (x, a) in x.iter_mut().zip(&alpha[(j - 1) * loops..j * loops]) {
                *x -= a * g;
            }
        }
    }
    true
}

/// The share of the series' energy (laid out as for [`remove_others`]) that the direction `own` (one
/// steering vector) explains: `Σₗ |gᴴ·x(l)|² / (N·Σₗ ‖x(l)‖²)`, 1 for a bin that holds that reflector
/// alone and no noise. Of a long series every `loops / 32`-th loop is read, which estimates the share
/// as well for a test against a threshold at a sixth of the cost on 182 loops. `scratch` holds at least
/// `2·loops` values (the beam and the energy per loop, so that the sums over the antennas run along the
/// loops).
pub(crate) fn explained_fraction(
    series: &[Complex<f32>],
    antennas: usize,
    (stride, loops): (usize, usize),
    own: &[Complex<f64>],
    scratch: &mut [Complex<f32>],
) -> f64 {
    let step = (loops / 32).max(1);
    let used = loops.div_ceil(step);
    let (beam, energy) = scratch[..2 * used].split_at_mut(used);
    beam.fill(Complex::new(0.0, 0.0));
    energy.fill(Complex::new(0.0, 0.0));
    for (k, g) in own.iter().enumerate().take(antennas) {
        let g = Complex::new(g.re as f32, -g.im as f32);
        let x = series[k * stride..k * stride + loops].iter().step_by(step);
        for ((b, e), x) in beam.iter_mut().zip(energy.iter_mut()).zip(x) {
            *b += g * x;
            e.re += x.norm_sqr();
        }
    }
    let explained: f32 = beam.iter().map(|b| b.norm_sqr()).sum();
    let total: f32 = energy.iter().map(|e| e.re).sum();
    if total > 0.0 { f64::from(explained) / (antennas as f64 * f64::from(total)) } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The steering vectors of two reflectors (position, advance per loop) on an 8-element row at a
    /// quarter wavelength (the phase centres of a half-wavelength virtual array), λ = 3.9 mm.
    fn two_steering_vectors(a: ([f64; 3], f64), b: ([f64; 3], f64)) -> Vec<Complex<f64>> {
        let antennas = 8;
        let centres: Vec<[f64; 3]> =
            (0..antennas).map(|k| [0.25 * 3.9e-3 * k as f64, 0.0, 0.0]).collect();
        let slots = vec![0.0; antennas];
        let m_per_rad = 3.9e-3 / (4.0 * std::f64::consts::PI);
        let mut steer = vec![Complex::new(0.0, 0.0); 2 * antennas];
        let (ga, gb) = steer.split_at_mut(antennas);
        steering(a.0, a.1, &centres, &slots, 2e-4, m_per_rad, ga);
        steering(b.0, b.1, &centres, &slots, 2e-4, m_per_rad, gb);
        steer
    }

    /// Two reflectors' terms on every antenna; removing the second leaves the first's to rounding.
    #[test]
    fn the_other_reflectors_term_is_removed_and_the_candidates_kept() {
        let antennas = 8;
        let loops = 5;
        let steer = two_steering_vectors(([-1.8, 3.5, 0.0], 0.3), ([2.0, 3.4, 0.0], 0.2));
        assert!(coherence(&steer[..antennas], &steer[antennas..]) < 0.5);
        let amp = |j: usize, l: usize| Complex::from_polar(1000.0, 0.3 * l as f64 + j as f64);
        let mut series = vec![Complex::new(0.0f32, 0.0); antennas * loops];
        for k in 0..antennas {
            for l in 0..loops {
                let z = amp(0, l) * steer[k] + amp(1, l) * 0.9 * steer[antennas + k];
                series[k * loops + l] = Complex::new(z.re as f32, z.im as f32);
            }
        }
        let mut alpha = vec![Complex::new(0.0f32, 0.0); 3 * loops];
        assert!(remove_others(&mut series, antennas, (loops, loops), &steer, 2, &mut alpha));
        for k in 0..antennas {
            for l in 0..loops {
                let want = amp(0, l) * steer[k];
                let got = series[k * loops + l];
                assert!((Complex::new(f64::from(got.re), f64::from(got.im)) - want).norm() < 0.05);
            }
        }
    }

    /// A reflector's motion between the TX slots turns its phase from slot to slot; a steering vector
    /// without it explains the series poorly, and the ramp fitted from the series restores it.
    #[test]
    fn the_slot_ramp_fitted_from_the_series_is_the_reflectors_motion() {
        let (rx, slots, loops) = (4, 3, 16);
        let antennas = rx * slots;
        let centres: Vec<[f64; 3]> = (0..antennas)
            .map(|k| [0.25 * 3.9e-3 * ((k % rx) + 4 * (k / rx)) as f64, 0.0, 0.0])
            .collect();
        let m_per_rad = 3.9e-3 / (4.0 * std::f64::consts::PI);
        let slot_offsets: Vec<f64> = (0..antennas).map(|k| (k / rx) as f64 * 6e-5).collect();
        let position = [1.2, 3.1, 0.0];
        // 2.5 rad per loop: 0.83 rad between slots, which the steering without a velocity lacks.
        let mut truth = vec![Complex::new(0.0, 0.0); antennas];
        steering(position, 2.5, &centres, &slot_offsets, 1.8e-4, m_per_rad, &mut truth);
        let mut series = vec![Complex::new(0.0f32, 0.0); antennas * loops];
        for k in 0..antennas {
            for l in 0..loops {
                let z = truth[k] * Complex::from_polar(500.0, 2.5 * l as f64);
                series[k * loops + l] = Complex::new(z.re as f32, z.im as f32);
            }
        }
        let mut own = vec![Complex::new(0.0, 0.0); antennas];
        steering(position, 0.0, &centres, &slot_offsets, 1.8e-4, m_per_rad, &mut own);
        let mut scratch = vec![Complex::new(0.0f32, 0.0); 2 * loops];
        let before = explained_fraction(&series, antennas, (loops, loops), &own, &mut scratch);
        fit_slot_ramp(&series, rx, (loops, loops), &mut own);
        let after = explained_fraction(&series, antennas, (loops, loops), &own, &mut scratch);
        assert!(before < 0.8, "{before}");
        assert!(after > 0.999, "{after}");
    }

    /// Two reflectors in one direction cannot be told apart: the series is left as it was.
    #[test]
    fn reflectors_in_one_direction_are_left_alone() {
        let antennas = 8;
        let steer = two_steering_vectors(([1.0, 3.0, 0.0], 0.0), ([1.0, 3.0, 0.0], 0.0));
        let mut series = vec![Complex::new(1.0f32, 2.0); antennas * 3];
        let before = series.clone();
        let mut alpha = vec![Complex::new(0.0f32, 0.0); 9];
        assert!(!remove_others(&mut series, antennas, (3, 3), &steer, 2, &mut alpha));
        assert_eq!(series, before);
    }
}
