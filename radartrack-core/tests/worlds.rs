//! Test worlds for the integrity tests and the integrity example (`examples/integrity.rs` includes
//! this file): the simulator's named scenes (`radar_hal::sim::BUILTIN_SCENES`, the impaired ones among
//! them), plus what the catalogue does not hold, built with the public API: a scene with nothing to see,
//! a platform too fast for the configuration, and `random-N`: random worlds that mix every hazard of the
//! catalogue at once (see [`random`]).
//!
//! The truth of a frame is the simulator's: the radar's mean velocity over the frame's chirps.

use radar_hal::sim::{
    BUILTIN_SCENES, Impairments, IqImbalance, Multipath, Scene, SimRadar, SimTarget, Trajectory,
    Vibration,
};

/// The named scenes, then `empty`, `overspeed` and `brake`.
pub(crate) fn names() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
    v.extend(["empty", "overspeed", "brake"]);
    v
}

/// The scene `name`: a built-in one, `empty` (no reflector, only the TX→RX leakage, moving at
/// 0.43 m/s: CFAR finds nothing beyond the leakage), `overspeed` (the walk's room and people, the
/// platform speeding up from 4 to 6 m/s, past the RadarTrack profile's ±4.4 m/s), `brake` (the
/// impaired corridor at 2.5 m/s, then an emergency stop at 5 m/s² from 0.3 to 0.8 s: the range rate
/// changes by 0.15 m/s within a frame's chirps) or `random-N` ([`random`]).
pub(crate) fn scene(name: &str) -> Scene {
    match name {
        "empty" => Scene {
            trajectory: Trajectory::constant(0.43, 0.0),
            ..Scene::new("empty").with_impairments(Impairments::leakage_only())
        },
        "brake" => Scene {
            trajectory: Trajectory::piecewise(&[(0.0, 2.5, 0.0), (0.3, 2.5, 0.0), (0.8, 0.0, 0.0)]),
            ..Scene::builtin("real-corridor").expect("a built-in scene")
        },
        "overspeed" => Scene {
            trajectory: Trajectory::piecewise(&[(0.0, 4.0, 0.0), (6.0, 6.0, 0.0)]),
            ..Scene::builtin("walk").expect("a built-in scene")
        },
        _ => match name.strip_prefix("random-").and_then(|k| k.parse::<u64>().ok()) {
            Some(k) => random(k),
            None => Scene::builtin(name).expect("a built-in scene"),
        },
    }
}

/// `random-k` for each `k` of `ks`.
pub(crate) fn random_names(ks: std::ops::RangeInclusive<u64>) -> Vec<String> {
    ks.map(|k| format!("random-{k}")).collect()
}

/// SplitMix64: the random worlds' own generator (the simulator's is private to it).
struct Draw(u64);

impl Draw {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        (z ^ (z >> 31)) as f64 / (u64::MAX as f64 + 1.0)
    }

    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    fn chance(&mut self, p: f64) -> bool {
        self.next() < p
    }

    fn count(&mut self, lo: usize, hi: usize) -> usize {
        lo + ((hi - lo + 1) as f64 * self.next()) as usize
    }
}

/// Random world `k`, a function of `k` alone: a room or corridor of random size with walls of random
/// scatter density and 0–30 pieces of clutter (heights ±0.5 m); 0–6 people walking their own ways and,
/// a third of the time, a group of 4–10 sharing one velocity; a platform that changes speed twice
/// within 0–3 m/s (a fifth of the time starting from or stopping at 0), heading ±30°, turning at up to
/// ±0.8 rad/s with its radar up to 0.3 m ahead of the axle 40 % of the time, shaking at 5–20 Hz by up to
/// 0.5 mm 20 % of the time; the receiver's typical impairments, with the IQ imbalance up to twice as
/// bad, and a mirror wall 30 % of the time.
pub(crate) fn random(k: u64) -> Scene {
    let deg = f64::to_radians;
    let mut g = Draw(k.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0x7a11_d0e5);
    let mut targets = Vec::new();
    let half_width = g.range(1.0, 5.0);
    let depth = g.range(6.0, 25.0);
    let spacing = g.range(0.25, 1.2);
    let far_wall = g.chance(0.6);
    for side in [-1.0, 1.0] {
        let mut y = g.range(0.3, 1.0);
        while y < depth {
            targets.push(SimTarget {
                position_m: [side * half_width + g.range(-0.05, 0.05), y, g.range(-0.5, 0.5)],
                velocity_mps: [0.0; 3],
                rcs_dbsm: g.range(-14.0, -2.0),
            });
            y += spacing * g.range(0.7, 1.3);
        }
    }
    if far_wall {
        let mut x = -half_width;
        while x < half_width {
            targets.push(SimTarget {
                position_m: [x, depth, g.range(-0.3, 0.3)],
                velocity_mps: [0.0; 3],
                rcs_dbsm: g.range(-8.0, 0.0),
            });
            x += spacing * g.range(0.7, 1.3);
        }
    }
    for _ in 0..g.count(0, 30) {
        targets.push(SimTarget {
            position_m: [
                g.range(-0.9, 0.9) * half_width,
                g.range(1.0, depth - 0.5),
                g.range(-0.5, 0.5),
            ],
            velocity_mps: [0.0; 3],
            rcs_dbsm: g.range(-10.0, 5.0),
        });
    }
    for _ in 0..g.count(0, 6) {
        let speed = g.range(0.3, 1.8);
        let dir = deg(g.range(0.0, 360.0));
        targets.push(SimTarget::moving(
            g.range(1.5, 0.8 * depth),
            deg(g.range(-55.0, 55.0)),
            [speed * dir.sin(), speed * dir.cos(), 0.0],
            g.range(-3.0, 3.0),
        ));
    }
    if g.chance(1.0 / 3.0) {
        let speed = g.range(0.4, 1.5);
        let dir = deg(g.range(0.0, 360.0));
        let v = [speed * dir.sin(), speed * dir.cos(), 0.0];
        let (range, az) = (g.range(2.5, 8.0), g.range(-30.0, 30.0));
        for _ in 0..g.count(4, 10) {
            targets.push(SimTarget::moving(
                range + g.range(-1.0, 1.0),
                deg(az + g.range(-12.0, 12.0)),
                v,
                g.range(-3.0, 2.0),
            ));
        }
    }
    let mut speed = || if g.chance(0.2) { 0.0 } else { g.range(0.0, 3.0) };
    let (v0, v1, v2) = (speed(), speed(), speed());
    let heading = deg(g.range(-30.0, 30.0));
    let turn = deg(g.range(-10.0, 10.0));
    let mut trajectory = Trajectory::piecewise(&[
        (0.0, v0, heading),
        (g.range(0.5, 2.0), v1, heading + turn),
        (g.range(2.5, 4.0), v2, heading),
    ]);
    if g.chance(0.4) {
        let w = g.range(-0.8, 0.8);
        trajectory = trajectory
            .with_yaw_rate(&[(0.0, w), (g.range(1.0, 3.0), g.range(-0.8, 0.8))])
            .with_lever_arm([0.0, g.range(0.0, 0.3)]);
    }
    if g.chance(0.2) {
        trajectory = trajectory.with_vibration(Vibration {
            frequency_hz: g.range(5.0, 20.0),
            amplitude_m: g.range(0.1e-3, 0.5e-3),
            phase_rad: g.range(0.0, std::f64::consts::TAU),
        });
    }
    let mut impairments = Impairments::typical(k);
    if let Some(iq) = &mut impairments.iq_imbalance {
        let worse = g.range(1.0, 2.0);
        *iq = IqImbalance {
            gain: iq.gain.map(|a| 1.0 + (a - 1.0) * worse),
            phase_rad: iq.phase_rad.map(|p| p * worse),
        };
    }
    if g.chance(0.3) {
        let side = if g.chance(0.5) { -1.0 } else { 1.0 };
        impairments.multipath = Some(Multipath {
            plane_point_m: [side * (half_width + 0.05), 0.0, 0.0],
            plane_normal: [-side, 0.0, 0.0],
            bounce_loss_db: g.range(3.0, 8.0),
        });
    }
    Scene { targets, trajectory, ..Scene::new(format!("random-{k}")).with_impairments(impairments) }
}

/// The simulated radar of `name` with noise seed `seed`, `frames` long, on the scene's configuration.
pub(crate) fn radar(name: &str, seed: u64, frames: u64) -> SimRadar {
    SimRadar::for_scene(scene(name), seed).expect("a valid scene").with_frame_limit(frames)
}

/// Static reflectors in view at frame `index`'s start: in front, within ±60°, 0.5 m to 90 % of the
/// maximum range.
pub(crate) fn static_in_view(sim: &SimRadar, index: u64) -> usize {
    let truth = sim.truth(index);
    let state = sim.scene().trajectory.radar_state_at(truth.timestamp_s);
    sim.scene().static_targets().filter(|t| in_view(sim, state.to_radar(t.position_m))).count()
}

/// Whether a reflector at `radar_m` (the radar frame) is in view as [`static_in_view`] counts: in
/// front, within ±60°, 0.5 m to 90 % of the maximum range (over the ground).
pub(crate) fn in_view(sim: &SimRadar, radar_m: [f64; 3]) -> bool {
    let [x, y, _] = radar_m;
    let r = x.hypot(y);
    y > 0.0
        && r > 0.5
        && r < 0.9 * sim.config().max_range_m()
        && x.atan2(y).abs() < 60f64.to_radians()
}
