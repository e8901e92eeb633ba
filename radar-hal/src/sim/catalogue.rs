//! The named scenes: the six original best cases and the hard ones that make the simulator as hard as
//! the world (see the reference note on receiver impairments), each with a one-line description.

use super::{
    Impairments, IqImbalance, Multipath, Scene, SimTarget, Trajectory, Vibration, rng::Rng,
};
use crate::{IqOrder, RadarConfig};

/// The named scenes: name and one-line description, in the order `--help` lists them.
pub const BUILTIN_SCENES: &[(&str, &str)] = &[
    ("corridor", "walls on both sides and clutter, moving straight ahead at 0.3 m/s (the default)"),
    ("crawl", "sub-Doppler creep: speed ramps from 0.005 to 0.04 m/s, far below one Doppler bin"),
    ("walk", "hand-held walking: 0.2 to 1.5 m/s with acceleration and braking, two people nearby"),
    ("stopgo", "0.5 m/s, a full stop of 1.5 s in the middle, then on again"),
    ("crowd", "0.6 m/s through a room with six people walking in different directions"),
    ("oblique", "0.5 m/s with the heading turning from 20 to 30 degrees off boresight"),
    (
        "real-corridor",
        "corridor at 0.3 m/s with every receiver impairment: IQ imbalance, DC, LO phase noise, drifting leakage, IF-edge spurs",
    ),
    (
        "group-hall",
        "open hall at 0.5 m/s: 14 weak static reflectors, 8 walkers sharing one velocity outnumber them; all impairments",
    ),
    (
        "turn-lever",
        "turning left at 0.6 rad/s at 0.3 m/s, radar 0.25 m ahead of the axle (0.15 m/s lateral); all impairments",
    ),
    (
        "turn-open",
        "0.4 m/s, turns 90 degrees right and ends facing open space: only two faint far reflectors in view; all impairments",
    ),
    (
        "legged",
        "legged robot: 0.4 m/s with a 12 Hz fore-aft shake of 0.4 mm (30 mm/s) in a corridor; all impairments",
    ),
    (
        "fast",
        "long hall, 1 to 4 m/s (range migration of up to 3.7 bins per frame); all impairments",
    ),
    (
        "sparse",
        "empty room, six weak static reflectors, 0.5 m/s heading 10 degrees; all impairments",
    ),
    (
        "still-clutter",
        "stationary radar in dense clutter, leakage and IF-edge spurs, on the failed capture's config (2 TX, 128 samples, 21 MHz/us, 255 loops, I first)",
    ),
    (
        "decel-iq",
        "corridor decelerating from 1.15 to 0.75 m/s with IQ imbalance (mirrored images at N-k, reversed Doppler); all impairments",
    ),
    (
        "fast-iq",
        "corridor at 2.0 to 2.5 m/s with IQ imbalance, where the mirrored set fooled the estimators; all impairments",
    ),
    (
        "multipath",
        "corridor at 0.5 m/s beside a reflecting wall: ghosts beyond it with mixed Doppler; all impairments",
    ),
    (
        "crawl-real",
        "crawl's 0.005 to 0.04 m/s creep among extended objects (three scatterers each) with every receiver impairment",
    ),
];

/// The configuration of the real capture that failed: 2 TX (TX1, TX3) × 4 RX, 128 complex samples at
/// 4 Msps, 21 MHz/µs from 77 GHz, idle 10 µs, ADC start 6 µs, ramp end 40 µs, 255 loops, 30 frames/s,
/// I first on the wire (mmWave Studio's default).
pub fn still_capture_config() -> RadarConfig {
    RadarConfig {
        start_freq_hz: 77e9,
        slope_hz_per_s: 21e12,
        idle_time_s: 10e-6,
        adc_start_time_s: 6e-6,
        ramp_end_time_s: 40e-6,
        samples_per_chirp: 128,
        sample_rate_hz: 4e6,
        tx_of_slot: vec![0, 2],
        rx_channels: vec![0, 1, 2, 3],
        loops_per_frame: 255,
        frame_period_s: 1.0 / 30.0,
        sample_format: crate::SampleFormat::ComplexI16,
        iq_order: IqOrder::IFirst,
    }
}

impl Scene {
    /// The named scenes: name and one-line description (the same list as [`BUILTIN_SCENES`]).
    pub fn catalogue() -> &'static [(&'static str, &'static str)] {
        BUILTIN_SCENES
    }

    /// A named scene (see [`Scene::catalogue`]), or `None`.
    pub fn builtin(name: &str) -> Option<Self> {
        let name_hash =
            name.bytes().fold(0u64, |h, b| h.wrapping_mul(131).wrapping_add(u64::from(b)));
        let mut g = Rng::new(0x5ce7e ^ name_hash);
        // The impairments' per-RX values come from the name too, but not from `g`, so the six original
        // scenes keep their reflectors.
        let impaired = Impairments::typical(name_hash);
        let (targets, trajectory, impairments, config) = match original(name, &mut g) {
            Some((targets, trajectory)) => (targets, trajectory, Impairments::leakage_only(), None),
            None => hard(name, &mut g, impaired)?,
        };
        Some(Self {
            name: name.into(),
            targets,
            trajectory,
            noise_std_counts: super::DEFAULT_NOISE_STD_COUNTS,
            impairments,
            config,
        })
    }
}

/// The six original scenes: the reflectors and the trajectory.
fn original(name: &str, g: &mut Rng) -> Option<(Vec<SimTarget>, Trajectory)> {
    let deg = f64::to_radians;
    let scene = match name {
        "corridor" => {
            let mut t = walls(g, 1.2, 0.3, 14.0, 0.25);
            t.extend(clutter(g, 14, 1.0, 2.0, 12.0));
            (t, Trajectory::constant(0.3, 0.0))
        }
        "crawl" => {
            let mut t = room(g, 3.0, 8.0);
            t.extend(clutter(g, 10, 2.5, 1.5, 7.0));
            let k = [(0.0, 0.005, 0.0), (8.0, 0.04, 0.0)];
            (t, Trajectory::piecewise(&k))
        }
        "walk" => {
            let mut t = room(g, 3.5, 20.0);
            t.extend(clutter(g, 16, 3.0, 1.5, 18.0));
            t.push(person(4.0, deg(-20.0), [0.4, -1.0, 0.0]));
            t.push(person(6.0, deg(25.0), [-0.6, 0.8, 0.0]));
            let k = [
                (0.0, 0.2, 0.0),
                (1.5, 0.8, 0.0),
                (3.0, 1.5, 0.0),
                (5.0, 1.5, 0.0),
                (7.0, 0.4, 0.0),
            ];
            (t, Trajectory::piecewise(&k))
        }
        "stopgo" => {
            let mut t = room(g, 3.0, 12.0);
            t.extend(clutter(g, 12, 2.5, 1.5, 10.0));
            let k = [
                (0.0, 0.5, 0.0),
                (2.0, 0.5, 0.0),
                (2.5, 0.0, 0.0),
                (4.0, 0.0, 0.0),
                (4.5, 0.5, 0.0),
            ];
            (t, Trajectory::piecewise(&k))
        }
        "crowd" => {
            let mut t = room(g, 4.0, 14.0);
            t.extend(clutter(g, 12, 3.5, 1.5, 12.0));
            for i in 0..6 {
                let range = g.range(2.0, 8.0);
                let az = deg(g.range(-50.0, 50.0));
                let speed = g.range(0.5, 1.5);
                let dir = deg(f64::from(i) * 60.0 + g.range(-20.0, 20.0));
                t.push(person(range, az, [speed * dir.sin(), speed * dir.cos(), 0.0]));
            }
            (t, Trajectory::constant(0.6, 0.0))
        }
        "oblique" => {
            let mut t = room(g, 4.0, 12.0);
            t.extend(clutter(g, 14, 3.5, 1.5, 10.0));
            let k = [(0.0, 0.5, deg(20.0)), (8.0, 0.5, deg(30.0))];
            (t, Trajectory::piecewise(&k))
        }
        _ => return None,
    };
    Some(scene)
}

/// What a hard scene is made of.
type Parts = (Vec<SimTarget>, Trajectory, Impairments, Option<RadarConfig>);

/// The hard scenes, `impaired` their receiver's typical impairments.
fn hard(name: &str, g: &mut Rng, impaired: Impairments) -> Option<Parts> {
    let deg = f64::to_radians;
    let mut config = None;
    let (targets, trajectory, impairments) = match name {
        "real-corridor" => {
            let mut t = walls(g, 1.2, 0.3, 14.0, 0.25);
            t.extend(clutter(g, 14, 1.0, 2.0, 12.0));
            (t, Trajectory::constant(0.3, 0.0), impaired)
        }
        "group-hall" => (group_hall(g), Trajectory::constant(0.5, 0.0), impaired),
        "turn-lever" => {
            let t = enclosure(g, 4.0, -4.0, 5.0);
            let trajectory = Trajectory::constant(0.3, 0.0)
                .with_yaw_rate(&[(0.0, 0.6)])
                .with_lever_arm([0.0, 0.25]);
            (t, trajectory, impaired)
        }
        "turn-open" => {
            let (t, trajectory) = turn_open(g);
            (t, trajectory, impaired)
        }
        "legged" => {
            let mut t = walls(g, 1.3, 0.3, 12.0, 0.3);
            t.extend(clutter(g, 12, 1.1, 2.0, 10.0));
            let vibration = Vibration { frequency_hz: 12.0, amplitude_m: 0.4e-3, phase_rad: 0.0 };
            (t, Trajectory::constant(0.4, 0.0).with_vibration(vibration), impaired)
        }
        "fast" => {
            let mut t = walls(g, 2.0, 0.3, 40.0, 0.5);
            t.extend(clutter(g, 40, 1.7, 2.0, 38.0));
            let k = [(0.0, 1.0, 0.0), (6.0, 4.0, 0.0)];
            (t, Trajectory::piecewise(&k), impaired)
        }
        "sparse" => {
            let t = (0..6)
                .map(|_| {
                    SimTarget::at(
                        g.range(2.0, 8.0),
                        deg(g.range(-50.0, 50.0)),
                        g.range(-20.0, -12.0),
                    )
                })
                .collect();
            (t, Trajectory::constant(0.5, deg(10.0)), impaired)
        }
        "still-clutter" => {
            let mut t = room(g, 6.0, 22.0);
            t.extend(clutter(g, 40, 5.5, 1.0, 20.0));
            let mut imp = impaired;
            if let Some(leak) = &mut imp.leakage {
                leak.amplitude_counts = 3000.0;
            }
            if let Some(edge) = &mut imp.if_edge {
                edge.spurs = 5;
                edge.spur_amplitude_counts = 5.0;
            }
            config = Some(still_capture_config());
            (t, Trajectory::stationary(), imp)
        }
        "decel-iq" => {
            let mut t = walls(g, 1.2, 0.3, 16.0, 0.25);
            t.extend(clutter(g, 14, 1.0, 2.0, 14.0));
            let k = [(0.0, 1.15, 0.0), (4.0, 0.75, 0.0)];
            let imp = Impairments {
                iq_imbalance: Some(IqImbalance::uniform(1.02, deg(2.0))),
                ..impaired
            };
            (t, Trajectory::piecewise(&k), imp)
        }
        "fast-iq" => {
            let mut t = walls(g, 1.2, 0.3, 30.0, 0.25);
            t.extend(clutter(g, 20, 1.0, 2.0, 28.0));
            let k = [(0.0, 2.0, 0.0), (4.0, 2.5, 0.0), (8.0, 2.0, 0.0)];
            let imp = Impairments {
                iq_imbalance: Some(IqImbalance::uniform(1.02, deg(2.0))),
                ..impaired
            };
            (t, Trajectory::piecewise(&k), imp)
        }
        "crawl-real" => {
            // The crawl scene's room and trajectory, but each object is extended: three scatterers
            // within a few centimetres (several per range cell, 4.4 cm), and the receiver impaired.
            let mut t = room(g, 3.0, 8.0);
            for object in clutter(g, 10, 2.5, 1.5, 7.0) {
                for _ in 0..3 {
                    let mut part = object.clone();
                    for (p, d) in part.position_m.iter_mut().zip([0.06, 0.06, 0.1]) {
                        *p += g.range(-d, d);
                    }
                    part.rcs_dbsm -= g.range(3.0, 8.0);
                    t.push(part);
                }
            }
            let k = [(0.0, 0.005, 0.0), (8.0, 0.04, 0.0)];
            (t, Trajectory::piecewise(&k), impaired)
        }
        "multipath" => {
            // The left wall is smooth (a mirror) and carries few scatterers of its own.
            let mut t = walls(g, 1.5, 0.3, 14.0, 0.5);
            t.retain(|target| target.position_m[0] > 0.0);
            t.extend(clutter(g, 16, 1.2, 1.5, 12.0));
            let imp = Impairments {
                multipath: Some(Multipath {
                    plane_point_m: [-1.5, 0.0, 0.0],
                    plane_normal: [1.0, 0.0, 0.0],
                    bounce_loss_db: 4.0,
                }),
                ..impaired
            };
            (t, Trajectory::constant(0.5, 0.0), imp)
        }
        _ => return None,
    };
    Some((targets, trajectory, impairments, config))
}

/// An open hall: 14 weak static reflectors spread out, and a group of 8 walkers at one velocity.
fn group_hall(g: &mut Rng) -> Vec<SimTarget> {
    let deg = f64::to_radians;
    // Pillars and furniture.
    let mut t: Vec<SimTarget> = (0..14)
        .map(|_| {
            let range = g.range(2.0, 9.0);
            SimTarget {
                rcs_dbsm: g.range(-14.0, -4.0),
                ..SimTarget::at(range, deg(g.range(-60.0, 60.0)), 0.0)
            }
        })
        .collect();
    // Eight walkers in a loose group crossing ahead, all at one velocity.
    let group_v = [-0.9, 0.5, 0.0];
    for _ in 0..8 {
        let range = g.range(3.5, 6.0);
        let az = deg(g.range(-25.0, 15.0));
        t.push(SimTarget { rcs_dbsm: g.range(-3.0, 2.0), ..person(range, az, group_v) });
    }
    t
}

/// Reflectors only ahead and to the left of a platform that turns right and ends facing open space.
fn turn_open(g: &mut Rng) -> (Vec<SimTarget>, Trajectory) {
    // The turn to the right ends facing +x, where only two faint reflectors stand, 8 m away.
    let mut t = Vec::new();
    for _ in 0..24 {
        t.push(SimTarget {
            position_m: [g.range(-5.0, -0.6), g.range(2.0, 8.0), g.range(-0.3, 0.3)],
            velocity_mps: [0.0; 3],
            rcs_dbsm: g.range(-8.0, 2.0),
        });
    }
    for y in [-0.6, 1.2] {
        t.push(SimTarget { position_m: [8.5, y, 0.0], velocity_mps: [0.0; 3], rcs_dbsm: -14.0 });
    }
    let trajectory = Trajectory::constant(0.4, 0.0)
        .with_yaw_rate(&[(1.0, 0.0), (1.2, -0.65), (3.4, -0.65), (3.6, 0.0)])
        .with_lever_arm([0.0, 0.2]);
    (t, trajectory)
}

/// Two walls at x = ±`half_width_m`, scatterers every `spacing_m` from `y_from_m` to `y_to_m`.
fn walls(
    g: &mut Rng,
    half_width_m: f64,
    y_from_m: f64,
    y_to_m: f64,
    spacing_m: f64,
) -> Vec<SimTarget> {
    let mut t = Vec::new();
    let n = ((y_to_m - y_from_m) / spacing_m) as usize;
    for side in [-1.0, 1.0] {
        for i in 0..=n {
            let y = y_from_m + i as f64 * spacing_m + g.range(-0.05, 0.05);
            let x = side * half_width_m + g.range(-0.03, 0.03);
            t.push(SimTarget {
                position_m: [x, y, g.range(-0.3, 0.3)],
                velocity_mps: [0.0; 3],
                rcs_dbsm: g.range(-12.0, -3.0),
            });
        }
    }
    t
}

/// Side walls plus a far wall at `depth_m`.
fn room(g: &mut Rng, half_width_m: f64, depth_m: f64) -> Vec<SimTarget> {
    let mut t = walls(g, half_width_m, 0.5, depth_m, 0.4);
    let n = (2.0 * half_width_m / 0.4) as usize;
    for i in 0..=n {
        let x = -half_width_m + i as f64 * 0.4;
        t.push(SimTarget {
            position_m: [x, depth_m, 0.0],
            velocity_mps: [0.0; 3],
            rcs_dbsm: g.range(-6.0, 0.0),
        });
    }
    t
}

/// `n` static objects (furniture, poles) inside |x| < `half_width_m`, `y_from_m` < y < `y_to_m`.
fn clutter(g: &mut Rng, n: usize, half_width_m: f64, y_from_m: f64, y_to_m: f64) -> Vec<SimTarget> {
    (0..n)
        .map(|_| SimTarget {
            position_m: [
                g.range(-half_width_m, half_width_m),
                g.range(y_from_m, y_to_m),
                g.range(-0.4, 0.4),
            ],
            velocity_mps: [0.0; 3],
            rcs_dbsm: g.range(-8.0, 5.0),
        })
        .collect()
}

/// A walking person: one bright torso return.
fn person(range_m: f64, azimuth_rad: f64, velocity_mps: [f64; 3]) -> SimTarget {
    SimTarget::moving(range_m, azimuth_rad, velocity_mps, 0.0)
}

/// Four walls around the platform's start: x = ±`half_width_m`, y = `y_back_m` and `y_front_m`.
fn enclosure(g: &mut Rng, half_width_m: f64, y_back_m: f64, y_front_m: f64) -> Vec<SimTarget> {
    let mut t = walls(g, half_width_m, y_back_m, y_front_m, 0.4);
    let n = (2.0 * half_width_m / 0.4) as usize;
    for y in [y_back_m, y_front_m] {
        for i in 0..=n {
            t.push(SimTarget {
                position_m: [-half_width_m + i as f64 * 0.4, y, g.range(-0.3, 0.3)],
                velocity_mps: [0.0; 3],
                rcs_dbsm: g.range(-8.0, -1.0),
            });
        }
    }
    t.extend(clutter(g, 10, half_width_m - 0.5, y_back_m + 0.5, y_front_m - 0.5));
    t.retain(|target| target.position_m[0].hypot(target.position_m[1]) > 1.0);
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_catalogued_scene_exists_and_unknown_does_not() {
        for (name, description) in Scene::catalogue() {
            let s = Scene::builtin(name).unwrap();
            assert_eq!(s.name, *name);
            assert!(!description.is_empty() && !description.contains('\n'), "{name}");
            assert!(!s.targets.is_empty(), "{name}");
        }
        assert!(Scene::builtin("nowhere").is_none());
    }

    #[test]
    fn the_six_original_scenes_have_at_least_20_static_reflectors_and_only_the_leakage() {
        for name in ["corridor", "crawl", "walk", "stopgo", "crowd", "oblique"] {
            let s = Scene::builtin(name).unwrap();
            assert!(s.static_targets().count() >= 20, "{name}");
            assert_eq!(s.impairments, Impairments::leakage_only(), "{name}");
        }
    }

    #[test]
    fn crawl_real_is_crawl_with_extended_objects_and_every_impairment() {
        let crawl = Scene::builtin("crawl").unwrap();
        let real = Scene::builtin("crawl-real").unwrap();
        assert_eq!(real.trajectory, crawl.trajectory);
        assert!(real.targets.iter().all(|t| t.is_static()));
        // The room is the same; each of the 10 clutter objects became three scatterers.
        assert_eq!(real.targets.len(), crawl.targets.len() + 2 * 10);
        assert_ne!(real.impairments, Impairments::leakage_only());
    }

    #[test]
    fn group_hall_movers_share_one_velocity_and_outnumber_the_static() {
        let s = Scene::builtin("group-hall").unwrap();
        let movers: Vec<_> = s.targets.iter().filter(|t| !t.is_static()).collect();
        assert_eq!(movers.len(), 8);
        assert!(movers.iter().all(|m| {
            m.velocity_mps.iter().zip(movers[0].velocity_mps).all(|(a, b)| (a - b).abs() < 1e-12)
        }));
        assert_eq!(s.static_targets().count(), 14);
    }

    #[test]
    fn still_clutter_carries_the_failed_captures_config() {
        let s = Scene::builtin("still-clutter").unwrap();
        let c = s.config.clone().unwrap();
        c.check().unwrap();
        assert_eq!((c.tx_of_slot.len(), c.rx_channels.len(), c.samples_per_chirp), (2, 4, 128));
        assert_eq!(c.loops_per_frame, 255);
        assert_eq!(c.iq_order, IqOrder::IFirst);
        assert!((c.slope_hz_per_s - 21e12).abs() < 1.0 && (c.frame_rate_hz() - 30.0).abs() < 1e-9);
        assert!(s.static_targets().count() >= 60);
    }
}
