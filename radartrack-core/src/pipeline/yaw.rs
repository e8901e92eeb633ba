//! The platform's yaw rate from its static reflectors' azimuths, frame to frame, and the lever-arm
//! correction it allows.
//!
//! Both estimators measure the velocity of the point whose range rates they see: the virtual array's
//! phase centre `c`, the mean of the virtual antennas' phase centres (on the IWR1843BOOST with its three
//! TX, 1.75 element spacings = 3.4 mm right of the radar origin). The radar frame's origin moves at
//! `v_c − ω × c` when the platform yaws at `ω`: at 0.6 rad/s the two differ by 2 mm/s, more than the
//! phase speed's σ in a turn.
//!
//! Between two frames a static reflector's position relative to the radar changes by the platform's
//! displacement `d` and turns by `−ω·Δt` with the radar: its azimuth, once `d` is undone, has grown by
//! `ω·Δt` (azimuth positive to the right, `ω` counter-clockwise seen from above). The median over the
//! reflectors matched from frame to frame gives `ω`; its σ is the spread's standard error, at least
//! [`MIN_TURN_SIGMA_RAD`] per interval, with half the change since the last interval added (the rate is
//! the interval's mean, the truth of a frame its chirps' mean: a step in the yaw rate is half seen).
//! The reflectors' own azimuth errors repeat from frame to frame and cancel in the difference.

use std::f64::consts::PI;

use crate::{
    StaticReflector,
    phase::{median, wrap_pi},
};

/// Fewest matched reflectors for a yaw rate.
const MIN_MATCHES: usize = 6;

/// Floor of the turn's σ per interval, rad (0.015°): what is left when the matched azimuth changes agree
/// closely, from the points' angle errors that do not repeat between frames. Measured: on the `turn-lever`
/// scene (0.6 rad/s) the yaw rate's median error is 0.0026 rad/s at 10 frames/s, this floor.
const MIN_TURN_SIGMA_RAD: f64 = 2.6e-4;

/// The yaw rate, rad/s (counter-clockwise from above), and its σ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct YawRate {
    pub(crate) rad_per_s: f64,
    pub(crate) sigma_rad_per_s: f64,
}

/// The static reflectors of the last frame, to difference the next frame's azimuths against.
#[derive(Debug)]
pub(crate) struct YawTracker {
    /// Frame index, the velocity of that frame (radar frame, m/s); its reflectors at the frame start
    /// are `reflectors`.
    last: Option<(u64, [f64; 2])>,
    /// The last yaw rate and the frame it was measured at.
    last_rate: Option<(u64, f64)>,
    reflectors: Vec<[f64; 3]>,
    /// The last frame's reflectors moved by the displacement: range and azimuth.
    predicted: Vec<(f64, f64)>,
    turns: Vec<f64>,
    deviations: Vec<f64>,
    frame_period_s: f64,
    /// Largest range difference of a match, m (the predicted range is good to about a bin).
    gate_range_m: f64,
    /// Largest azimuth change of a match, rad: the fastest turn followed, times the frame period.
    gate_turn_rad: f64,
}

impl YawTracker {
    /// `gate_range_m`: a range bin and a half; the yaw rates followed reach `max_yaw_rate_rad_per_s`.
    pub(crate) fn new(frame_period_s: f64, gate_range_m: f64, max_yaw_rate_rad_per_s: f64) -> Self {
        Self {
            last: None,
            last_rate: None,
            reflectors: Vec::new(),
            predicted: Vec::new(),
            turns: Vec::new(),
            deviations: Vec::new(),
            frame_period_s,
            gate_range_m,
            gate_turn_rad: (max_yaw_rate_rad_per_s * frame_period_s).min(0.5 * PI),
        }
    }

    /// Forgets the last frame (a restart, or a frame without a static set).
    pub(crate) fn reset(&mut self) {
        self.last = None;
        self.last_rate = None;
        self.reflectors.clear();
    }

    /// The yaw rate between the last frame given and frame `frame` with static `reflectors` (at its
    /// start) and Doppler velocity `velocity_mps`; then remembers this frame. `None` without a previous
    /// frame within five frame periods or with fewer than six matched reflectors.
    pub(crate) fn update(
        &mut self,
        frame: u64,
        velocity_mps: [f64; 2],
        reflectors: &[StaticReflector],
    ) -> Option<YawRate> {
        let rate = match self.last {
            Some((last, v)) if frame > last && frame - last <= 5 => {
                let dt = (frame - last) as f64 * self.frame_period_s;
                // The displacement over the interval, in the radar frame of the last frame.
                let d = [0.5 * (v[0] + velocity_mps[0]) * dt, 0.5 * (v[1] + velocity_mps[1]) * dt];
                self.turn(d, reflectors).map(|(turn, sigma)| {
                    let rad_per_s = turn / dt;
                    let change = match self.last_rate {
                        Some((at, rate)) if at == last => 0.5 * (rad_per_s - rate).abs(),
                        _ => 0.0,
                    };
                    YawRate { rad_per_s, sigma_rad_per_s: (sigma / dt).hypot(change) }
                })
            }
            _ => None,
        };
        self.last_rate = rate.map(|r| (frame, r.rad_per_s));
        self.last = Some((frame, velocity_mps));
        self.reflectors.clear();
        self.reflectors.extend(reflectors.iter().map(StaticReflector::position_m));
        rate
    }

    /// The median azimuth change of the matched reflectors and its standard error, rad.
    fn turn(&mut self, d: [f64; 2], reflectors: &[StaticReflector]) -> Option<(f64, f64)> {
        self.predicted.clear();
        self.predicted.extend(self.reflectors.iter().map(|p| {
            let q = [p[0] - d[0], p[1] - d[1], p[2]];
            ((q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt(), q[0].atan2(q[1]))
        }));
        self.turns.clear();
        for r in reflectors {
            let best = self
                .predicted
                .iter()
                .filter_map(|&(range, azimuth)| {
                    let dr = (range - r.range_m).abs();
                    if dr > self.gate_range_m {
                        return None;
                    }
                    let turn = wrap_pi(r.azimuth_rad - azimuth);
                    (turn.abs() <= self.gate_turn_rad).then_some((dr, turn))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((_, turn)) = best {
                self.turns.push(turn);
            }
        }
        // Median, then again over the turns within three spreads of it (a wrong match is an outlier).
        let (median, spread) = median_spread(&mut self.turns, &mut self.deviations)?;
        let gate = (3.0 * spread).max(0.2f64.to_radians());
        self.turns.retain(|t| (t - median).abs() <= gate);
        let (median, spread) = median_spread(&mut self.turns, &mut self.deviations)?;
        let n = self.turns.len() as f64;
        Some((median, (spread / n.sqrt()).max(MIN_TURN_SIGMA_RAD)))
    }
}

/// Median and `1.4826·MAD` of at least [`MIN_MATCHES`] values (reordered; `deviations` is scratch).
fn median_spread(values: &mut [f64], deviations: &mut Vec<f64>) -> Option<(f64, f64)> {
    if values.len() < MIN_MATCHES {
        return None;
    }
    let centre = median(values)?;
    deviations.clear();
    deviations.extend(values.iter().map(|v| (v - centre).abs()));
    Some((centre, 1.4826 * median(deviations)?))
}

/// The velocity of the radar origin from the velocity `v_mps` measured at the array centre `c_m`
/// (x right, y forward) while the platform yaws at `omega`: `v − ω ẑ × c`.
pub(crate) fn at_origin(v_mps: [f64; 2], centre_m: [f64; 2], omega_rad_per_s: f64) -> [f64; 2] {
    [v_mps[0] + omega_rad_per_s * centre_m[1], v_mps[1] - omega_rad_per_s * centre_m[0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reflectors seen again after the platform moved by `d` (radar frame) and turned by `turn_rad`
    /// (counter-clockwise from above).
    fn moved(reflectors: &[[f64; 3]], d: [f64; 2], turn_rad: f64) -> Vec<StaticReflector> {
        let (s, c) = (-turn_rad).sin_cos();
        reflectors
            .iter()
            .map(|p| {
                let q = [p[0] - d[0], p[1] - d[1]];
                StaticReflector::from_position([c * q[0] - s * q[1], s * q[0] + c * q[1], p[2]])
            })
            .collect()
    }

    fn scene() -> Vec<[f64; 3]> {
        (0..12)
            .map(|i| {
                let az = (-50.0 + 9.0 * f64::from(i)).to_radians();
                let r = 2.0 + 0.37 * f64::from(i);
                [r * az.sin(), r * az.cos(), 0.1 * f64::from(i % 3) - 0.1]
            })
            .collect()
    }

    #[test]
    fn recovers_the_yaw_rate_of_a_turning_platform() {
        let mut yaw = YawTracker::new(0.1, 0.065, 3.0);
        let first = moved(&scene(), [0.0, 0.0], 0.0);
        assert_eq!(yaw.update(0, [0.13, 0.4], &first), None, "no previous frame");
        // 0.6 rad/s for 0.1 s, moving 4 cm forward and 1.3 cm right.
        let second = moved(&scene(), [0.013, 0.04], 0.06);
        let rate = yaw.update(1, [0.13, 0.4], &second).unwrap();
        assert!((rate.rad_per_s - 0.6).abs() < 1e-6, "{rate:?}");
        // Turning right.
        let seen: Vec<[f64; 3]> = second.iter().map(StaticReflector::position_m).collect();
        let third = moved(&seen, [0.013, 0.04], -0.03);
        let rate = yaw.update(2, [0.13, 0.4], &third).unwrap();
        assert!((rate.rad_per_s + 0.3).abs() < 1e-6, "{rate:?}");
    }

    #[test]
    fn a_wrong_match_does_not_move_the_rate_and_few_matches_give_none() {
        let mut yaw = YawTracker::new(0.1, 0.065, 3.0);
        yaw.update(0, [0.0, 0.3], &moved(&scene(), [0.0, 0.0], 0.0));
        let mut second = moved(&scene(), [0.0, 0.03], 0.02);
        second[3].azimuth_rad += 0.1;
        let rate = yaw.update(1, [0.0, 0.3], &second).unwrap();
        assert!((rate.rad_per_s - 0.2).abs() < 1e-6, "{rate:?}");
        let few = moved(&scene()[..5], [0.0, 0.06], 0.02);
        assert_eq!(yaw.update(2, [0.0, 0.3], &few), None);
        // A gap of more than five frames forgets the last frame.
        yaw.update(3, [0.0, 0.3], &moved(&scene(), [0.0, 0.0], 0.0));
        assert_eq!(yaw.update(10, [0.0, 0.3], &moved(&scene(), [0.0, 0.0], 0.0)), None);
    }

    #[test]
    fn the_origin_moves_slower_than_an_array_centre_right_of_it_in_a_left_turn() {
        // Turning left (counter-clockwise) about a point behind: a point right of the origin moves
        // forward faster.
        let v = at_origin([0.0, 0.4], [0.0034, 0.0], 0.6);
        assert!((v[1] - (0.4 - 0.6 * 0.0034)).abs() < 1e-15 && v[0] == 0.0);
        let v = at_origin([0.0, 0.4], [0.0, 0.01], 1.0);
        assert!((v[0] - 0.01).abs() < 1e-15);
    }
}
