//! Scenes: point reflectors in a world frame and the platform's motion through it.
//!
//! The world frame is the radar frame at t = 0: x right, y forward (boresight), z up, metres. The radar
//! translates through it without rotating; its heading α is the angle of its velocity from +y, positive
//! towards +x.

use super::rng::Rng;

/// One point reflector.
#[derive(Debug, Clone, PartialEq)]
pub struct SimTarget {
    /// Position at t = 0 in the world frame, m.
    pub position_m: [f64; 3],
    /// The reflector's own velocity in the world frame, m/s (zero for a static reflector).
    pub velocity_mps: [f64; 3],
    /// Radar cross-section, dBsm.
    pub rcs_dbsm: f64,
}

impl SimTarget {
    /// A static reflector at `range_m` and `azimuth_rad` (from boresight, positive to the right) in the
    /// horizontal plane.
    pub fn at(range_m: f64, azimuth_rad: f64, rcs_dbsm: f64) -> Self {
        Self::moving(range_m, azimuth_rad, [0.0; 3], rcs_dbsm)
    }

    /// A reflector at `range_m` and `azimuth_rad` moving with its own `velocity_mps`.
    pub fn moving(range_m: f64, azimuth_rad: f64, velocity_mps: [f64; 3], rcs_dbsm: f64) -> Self {
        let (s, c) = azimuth_rad.sin_cos();
        Self { position_m: [range_m * s, range_m * c, 0.0], velocity_mps, rcs_dbsm }
    }

    /// A reflector at `range_m` and `azimuth_rad` moving straight along the line of sight at
    /// `radial_velocity_mps` (receding positive), as seen from a stationary radar.
    pub fn radial(range_m: f64, azimuth_rad: f64, radial_velocity_mps: f64, rcs_dbsm: f64) -> Self {
        let (s, c) = azimuth_rad.sin_cos();
        Self::moving(
            range_m,
            azimuth_rad,
            [radial_velocity_mps * s, radial_velocity_mps * c, 0.0],
            rcs_dbsm,
        )
    }

    /// Whether the reflector is static in the world.
    pub fn is_static(&self) -> bool {
        self.velocity_mps.iter().all(|&v| v == 0.0)
    }

    /// Position at time `t_s` in the world frame, m.
    pub fn position_at(&self, t_s: f64) -> [f64; 3] {
        let p = self.position_m;
        let v = self.velocity_mps;
        [p[0] + v[0] * t_s, p[1] + v[1] * t_s, p[2] + v[2] * t_s]
    }
}

/// One knot of a trajectory: at `time_s` the platform moves at `speed_mps` along `heading_rad`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knot {
    /// Time, s.
    pub time_s: f64,
    /// Speed, m/s (≥ 0).
    pub speed_mps: f64,
    /// Heading from boresight, rad (positive to the right).
    pub heading_rad: f64,
}

/// The platform's motion: speed and heading interpolated linearly between knots, held before the first
/// and after the last.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    knots: Vec<Knot>,
    /// Position at each knot's time (the first knot's at `max(time, 0)`), so that a position costs one
    /// interval's integration however long the run.
    knot_positions_m: Vec<[f64; 3]>,
}

/// Simpson steps used to integrate position inside one knot interval (exact for a piecewise-linear
/// speed at a fixed heading; error far below a micrometre for the slow heading changes of the scenes).
const SIMPSON_STEPS: usize = 32;

impl Trajectory {
    /// Constant speed along a constant heading.
    pub fn constant(speed_mps: f64, heading_rad: f64) -> Self {
        Self::from_knots(vec![Knot { time_s: 0.0, speed_mps, heading_rad }])
    }

    /// A stationary platform.
    pub fn stationary() -> Self {
        Self::constant(0.0, 0.0)
    }

    /// Speed and heading through `knots` `(time_s, speed_mps, heading_rad)`, sorted by time.
    ///
    /// # Panics
    ///
    /// If `knots` is empty, not sorted by time, or has a negative speed.
    pub fn piecewise(knots: &[(f64, f64, f64)]) -> Self {
        assert!(!knots.is_empty(), "a trajectory needs at least one knot");
        assert!(
            knots.windows(2).all(|w| w[0].0 < w[1].0),
            "trajectory knots must be sorted by time"
        );
        assert!(knots.iter().all(|k| k.1 >= 0.0), "trajectory speeds must be non-negative");
        Self::from_knots(
            knots
                .iter()
                .map(|&(time_s, speed_mps, heading_rad)| Knot { time_s, speed_mps, heading_rad })
                .collect(),
        )
    }

    fn from_knots(knots: Vec<Knot>) -> Self {
        let mut t = Self { knots, knot_positions_m: Vec::new() };
        let mut p = [0.0; 3];
        let mut prev = 0.0;
        for i in 0..t.knots.len() {
            let time = t.knots[i].time_s.max(0.0);
            p = add(p, t.integrate(prev, time));
            t.knot_positions_m.push(p);
            prev = time;
        }
        t
    }

    /// Displacement from `a` to `b`, both inside one knot interval (or beyond the ends).
    fn integrate(&self, a: f64, b: f64) -> [f64; 3] {
        if b <= a {
            return [0.0; 3];
        }
        let h = (b - a) / SIMPSON_STEPS as f64;
        let mut d = [0.0; 3];
        for i in 0..SIMPSON_STEPS {
            let t0 = a + i as f64 * h;
            let (v0, vm, v1) =
                (self.velocity_at(t0), self.velocity_at(t0 + 0.5 * h), self.velocity_at(t0 + h));
            for k in 0..3 {
                d[k] += h / 6.0 * (v0[k] + 4.0 * vm[k] + v1[k]);
            }
        }
        d
    }

    /// The knots.
    pub fn knots(&self) -> &[Knot] {
        &self.knots
    }

    /// Speed and heading at `t_s`.
    pub fn state_at(&self, t_s: f64) -> (f64, f64) {
        let k = &self.knots;
        let first = k[0];
        if t_s <= first.time_s {
            return (first.speed_mps, first.heading_rad);
        }
        for w in k.windows(2) {
            if t_s <= w[1].time_s {
                let f = (t_s - w[0].time_s) / (w[1].time_s - w[0].time_s);
                return (
                    w[0].speed_mps + f * (w[1].speed_mps - w[0].speed_mps),
                    w[0].heading_rad + f * (w[1].heading_rad - w[0].heading_rad),
                );
            }
        }
        let last = k[k.len() - 1];
        (last.speed_mps, last.heading_rad)
    }

    /// Velocity at `t_s` in the world frame, m/s.
    pub fn velocity_at(&self, t_s: f64) -> [f64; 3] {
        let (speed, heading) = self.state_at(t_s);
        [speed * heading.sin(), speed * heading.cos(), 0.0]
    }

    /// Position at `t_s` (≥ 0) in the world frame, m; the platform starts at the origin.
    pub fn position_at(&self, t_s: f64) -> [f64; 3] {
        let t_s = t_s.max(0.0);
        // The last knot at or before t_s; before the first knot, integrate from 0.
        match self.knots.iter().rposition(|k| k.time_s.max(0.0) <= t_s) {
            Some(i) => {
                add(self.knot_positions_m[i], self.integrate(self.knots[i].time_s.max(0.0), t_s))
            }
            None => self.integrate(0.0, t_s),
        }
    }
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// A scene: reflectors, the platform's trajectory, and the receiver's properties.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Name (built-in scenes) or a free description.
    pub name: String,
    /// The reflectors.
    pub targets: Vec<SimTarget>,
    /// The platform's motion.
    pub trajectory: Trajectory,
    /// Receiver noise, standard deviation of each of I and Q, ADC counts.
    pub noise_std_counts: f64,
    /// Whether TX→RX leakage (a strong zero-Doppler return at a few centimetres) is present.
    pub leakage: bool,
}

/// The built-in scenes: name and one-line description.
pub const BUILTIN_SCENES: &[(&str, &str)] = &[
    ("corridor", "walls on both sides and clutter, moving straight ahead at 0.3 m/s (the default)"),
    ("crawl", "sub-Doppler creep: speed ramps from 0.005 to 0.04 m/s, far below one Doppler bin"),
    ("walk", "hand-held walking: 0.2 to 1.5 m/s with acceleration and braking, two people nearby"),
    ("stopgo", "0.5 m/s, a full stop of 1.5 s in the middle, then on again"),
    ("crowd", "0.6 m/s through a room with six people walking in different directions"),
    ("oblique", "0.5 m/s with the heading turning from 20 to 30 degrees off boresight"),
];

/// Default receiver noise, ADC counts per component.
pub const DEFAULT_NOISE_STD_COUNTS: f64 = 6.0;

impl Scene {
    /// One static reflector seen from a stationary platform, with default noise and no leakage.
    pub fn single(target: SimTarget) -> Self {
        Self {
            name: "single".into(),
            targets: vec![target],
            trajectory: Trajectory::stationary(),
            noise_std_counts: DEFAULT_NOISE_STD_COUNTS,
            leakage: false,
        }
    }

    /// A built-in scene by name (see [`BUILTIN_SCENES`]), or `None`.
    pub fn builtin(name: &str) -> Option<Self> {
        let deg = f64::to_radians;
        let mut g = Rng::new(
            0x5ce7e
                ^ name.bytes().fold(0u64, |h, b| h.wrapping_mul(131).wrapping_add(u64::from(b))),
        );
        let (targets, trajectory) = match name {
            "corridor" => {
                let mut t = walls(&mut g, 1.2, 0.3, 14.0, 0.25);
                t.extend(clutter(&mut g, 14, 1.0, 2.0, 12.0));
                (t, Trajectory::constant(0.3, 0.0))
            }
            "crawl" => {
                let mut t = room(&mut g, 3.0, 8.0);
                t.extend(clutter(&mut g, 10, 2.5, 1.5, 7.0));
                (t, Trajectory::piecewise(&[(0.0, 0.005, 0.0), (8.0, 0.04, 0.0)]))
            }
            "walk" => {
                let mut t = room(&mut g, 3.5, 20.0);
                t.extend(clutter(&mut g, 16, 3.0, 1.5, 18.0));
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
                let mut t = room(&mut g, 3.0, 12.0);
                t.extend(clutter(&mut g, 12, 2.5, 1.5, 10.0));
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
                let mut t = room(&mut g, 4.0, 14.0);
                t.extend(clutter(&mut g, 12, 3.5, 1.5, 12.0));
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
                let mut t = room(&mut g, 4.0, 12.0);
                t.extend(clutter(&mut g, 14, 3.5, 1.5, 10.0));
                (t, Trajectory::piecewise(&[(0.0, 0.5, deg(20.0)), (8.0, 0.5, deg(30.0))]))
            }
            _ => return None,
        };
        Some(Self {
            name: name.into(),
            targets,
            trajectory,
            noise_std_counts: DEFAULT_NOISE_STD_COUNTS,
            leakage: true,
        })
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_scene_exists_and_unknown_does_not() {
        for (name, _) in BUILTIN_SCENES {
            let s = Scene::builtin(name).unwrap();
            assert!(s.targets.iter().filter(|t| t.is_static()).count() >= 20, "{name}");
        }
        assert!(Scene::builtin("nowhere").is_none());
    }

    #[test]
    fn position_integrates_piecewise_speed() {
        let t = Trajectory::piecewise(&[(0.0, 0.0, 0.0), (2.0, 1.0, 0.0)]);
        // Distance under a ramp from 0 to 1 m/s over 2 s, then 1 m/s for 1 s: 1 + 1 = 2 m.
        let p = t.position_at(3.0);
        assert!((p[1] - 2.0).abs() < 1e-9, "{p:?}");
        assert!(p[0].abs() < 1e-12);
    }

    #[test]
    fn heading_tilts_velocity_to_the_right() {
        let t = Trajectory::constant(1.0, 30f64.to_radians());
        let v = t.velocity_at(0.0);
        assert!((v[0] - 0.5).abs() < 1e-12 && (v[1] - 0.75f64.sqrt()).abs() < 1e-12);
    }
}
