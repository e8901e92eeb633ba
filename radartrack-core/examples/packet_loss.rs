//! Estimates of frames that lost UDP packets (issue 17): how many frames each method still estimates,
//! and how many of those are within 3σ + 1 mm/s of the simulator's truth.
//!
//! `cargo run --release -p radartrack-core --example packet_loss -- [FRAMES] [SEEDS] [SCENE…]` prints
//! the table of BENCHMARKS.md ("Packet loss"). Each simulated frame is encoded to its wire bytes, each
//! 1456-byte data packet (the DCA1000's payload at the RadarTrack profile's packet size) is lost with
//! the row's probability (seeded, independent) and zero-filled, as the capture engine does, and the
//! frame goes through [`radartrack_core::Pipeline::process`] with the lost ranges in its meta.

#![allow(
    clippy::expect_used,
    clippy::panic,
    reason = "set-up on built-in scenes: a failure is a failed run"
)]

use radar_hal::{
    AdcFrame, FrameSource as _, RadarConfig,
    sim::{Scene, SimRadar},
    wire,
};
use radartrack_core::Pipeline;

const PACKET_BYTES: usize = 1456;
const LOSSES: [f64; 4] = [0.0, 0.001, 0.01, 0.03];

#[derive(Default)]
struct Counts {
    frames: usize,
    incomplete: usize,
    phase: usize,
    phase_within: usize,
    doppler: usize,
    doppler_within: usize,
    phase_err: Vec<f64>,
    doppler_err: Vec<f64>,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn run(name: &str, loss: f64, frames: u64, seeds: u64) -> Counts {
    let config = RadarConfig::radartrack();
    let mut c = Counts::default();
    for seed in 1..=seeds {
        let scene = Scene::builtin(name).expect("built-in scene");
        let mut sim =
            SimRadar::new(config.clone(), scene, seed).expect("valid").with_frame_limit(frames);
        let mut pipeline = Pipeline::new(&config).expect("valid");
        let mut frame = AdcFrame::new(config.layout());
        let mut bytes = vec![0u8; config.frame_bytes()];
        let mut x = 0x9e37_79b9_7f4a_7c15_u64 ^ seed;
        while let Ok(mut meta) = sim.read_frame(&mut frame) {
            let truth = sim.truth(meta.index).speed_mps;
            wire::encode(frame.samples(), config.iq_order, &mut bytes).expect("encode");
            for start in (0..bytes.len()).step_by(PACKET_BYTES) {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                if ((x % 1_000_000) as f64) < loss * 1e6 {
                    let end = (start + PACKET_BYTES).min(bytes.len());
                    bytes[start..end].fill(0);
                    meta.zero_filled.push(start..end);
                }
            }
            wire::decode(&bytes, config.iq_order, frame.samples_mut()).expect("decode");
            let e = pipeline.process(&frame, &meta);
            c.frames += 1;
            c.incomplete += usize::from(!e.complete);
            let within = |v: f64, s: f64| (v - truth).abs() <= 3.0 * s + 0.001;
            if let (Some(v), Some(s)) = (e.phase_speed_mps, e.phase_sigma_mps) {
                c.phase += 1;
                c.phase_within += usize::from(within(v, s));
                c.phase_err.push((v - truth).abs());
            }
            if let (Some(v), Some(s)) = (e.doppler_speed_mps, e.doppler_sigma_mps) {
                c.doppler += 1;
                c.doppler_within += usize::from(within(v, s));
                c.doppler_err.push((v - truth).abs());
            }
        }
    }
    c
}

#[expect(clippy::print_stdout, reason = "an example that prints a table")]
fn main() {
    let mut args = std::env::args().skip(1);
    let frames: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(30);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(2);
    let mut scenes: Vec<String> = args.collect();
    if scenes.is_empty() {
        scenes = ["corridor", "walk", "oblique"].map(String::from).to_vec();
    }
    println!("{frames} frames × {seeds} seeds per row, RadarTrack profile; errors in mm/s");
    println!();
    println!(
        "| scene | packet loss | incomplete | phase estimated | phase within 3σ+1 mm/s | phase median error | Doppler estimated | Doppler within 3σ+1 mm/s | Doppler median error |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for name in &scenes {
        for loss in LOSSES {
            let mut c = run(name, loss, frames, seeds);
            println!(
                "| {name} | {:.1} % | {}/{} | {}/{} | {}/{} | {:.2} | {}/{} | {}/{} | {:.2} |",
                100.0 * loss,
                c.incomplete,
                c.frames,
                c.phase,
                c.frames,
                c.phase_within,
                c.phase,
                1e3 * median(&mut c.phase_err),
                c.doppler,
                c.frames,
                c.doppler_within,
                c.doppler,
                1e3 * median(&mut c.doppler_err),
            );
        }
    }
}
