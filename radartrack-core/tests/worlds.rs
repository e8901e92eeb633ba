//! Test worlds for the integrity tests and the integrity example (`examples/integrity.rs` includes
//! this file): the simulator's named scenes (`radar_hal::sim::BUILTIN_SCENES`, the impaired ones among
//! them), plus what the catalogue does not hold, built with the public API: a scene with nothing to see.
//!
//! The truth of a frame is the simulator's: the radar's mean velocity over the frame's chirps.

use radar_hal::sim::{BUILTIN_SCENES, Impairments, Scene, SimRadar, Trajectory};

/// The named scenes, then `empty` and `overspeed`.
pub(crate) fn names() -> Vec<&'static str> {
    let mut v: Vec<&'static str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
    v.extend(["empty", "overspeed"]);
    v
}

/// The scene `name`: a built-in one, `empty` (no reflector, only the TX→RX leakage, moving at
/// 0.43 m/s: CFAR finds nothing beyond the leakage), or `overspeed` (the walk's room and people, the
/// platform speeding up from 4 to 6 m/s, past the RadarTrack profile's ±4.4 m/s).
pub(crate) fn scene(name: &str) -> Scene {
    match name {
        "empty" => Scene {
            trajectory: Trajectory::constant(0.43, 0.0),
            ..Scene::new("empty").with_impairments(Impairments::leakage_only())
        },
        "overspeed" => Scene {
            trajectory: Trajectory::piecewise(&[(0.0, 4.0, 0.0), (6.0, 6.0, 0.0)]),
            ..Scene::builtin("walk").expect("a built-in scene")
        },
        _ => Scene::builtin(name).expect("a built-in scene"),
    }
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
    let max_range = 0.9 * sim.config().max_range_m();
    sim.scene()
        .static_targets()
        .filter(|t| {
            let [x, y, _] = state.to_radar(t.position_m);
            let r = x.hypot(y);
            y > 0.0 && r > 0.5 && r < max_range && x.atan2(y).abs() < 60f64.to_radians()
        })
        .count()
}
