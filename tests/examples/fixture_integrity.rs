//! The integrity table of `radartrack-core`'s `integrity` example on the real configurations of
//! `shared/fixtures/cfg/` (found beside the checkout): each of a set of simulated scenes (their world
//! and trajectory) on each configuration (its chirps, TX order, range and unambiguous speed).
//!
//! `cargo run --release -p radartrack-tests --example fixture_integrity -- [FRAMES] [SEEDS] [SCENE…]`
//! (defaults 40 and 2, and corridor, walk, crowd, real-corridor, turn-lever, decel-iq). Rows are named
//! `SCENE@CFG`.

#![allow(
    clippy::expect_used,
    clippy::panic,
    clippy::unwrap_used,
    clippy::print_stdout,
    missing_docs,
    dead_code,
    reason = "a benchmark over built-in scenes: a failure is a failed run"
)]

#[path = "../../radartrack-core/examples/integrity.rs"]
mod integrity;

/// The fixture configurations, by file stem.
const CFGS: [&str; 3] =
    ["xwr18xx_visualizer_2tx_256", "xwr_raw_ros_1843_doppler_v0", "xwr_raw_ros_1843_range_v0"];
const SCENES: [&str; 6] = ["corridor", "walk", "crowd", "real-corridor", "turn-lever", "decel-iq"];

/// The radar configuration of `shared/fixtures/cfg/<stem>.cfg`, looked for beside the checkout.
fn fixture_config(stem: &str) -> radar_hal::RadarConfig {
    let rel = format!("shared/fixtures/cfg/{stem}.cfg");
    let mut dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let path = loop {
        let candidate = dir.join(&rel);
        if candidate.exists() {
            break candidate;
        }
        assert!(dir.pop(), "{rel} not found beside the checkout");
    };
    let text = std::fs::read_to_string(&path).unwrap();
    let cfg = iwr1843_config::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    iwr1843_config::to_radar_config(&cfg).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `SCENE@CFG`: the scene on the fixture configuration.
fn radar(name: &str, seed: u64, frames: u64) -> radar_hal::sim::SimRadar {
    let (scene, cfg) = name.split_once('@').expect("SCENE@CFG");
    radar_hal::sim::SimRadar::new(fixture_config(cfg), integrity::worlds::scene(scene), seed)
        .expect("a valid scene")
        .with_frame_limit(frames)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let frames: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(40);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let mut scenes: Vec<String> = args.flat_map(|a| integrity::expand_random(&a)).collect();
    if scenes.is_empty() {
        scenes = SCENES.iter().map(|s| (*s).to_owned()).collect();
    }
    let names: Vec<String> =
        CFGS.iter().flat_map(|c| scenes.iter().map(move |s| format!("{s}@{c}"))).collect();
    integrity::table(&names, frames, seeds, &radar);
}
