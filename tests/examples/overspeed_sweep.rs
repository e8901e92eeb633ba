//! Speed ramps past a configuration's unambiguous radial speed: how many frames get an estimate and
//! how many of those are misleading (wrong by more than 5 cm/s and more than 5σ).
//!
//! `cargo run --release -p radartrack-tests --example overspeed_sweep -- CFG FROM_MPS TO_MPS SCENE…`
//! ramps each scene's platform from `FROM_MPS` to `TO_MPS` over 6 s (60 frames, seeds 1 and 2) on the
//! configuration file `CFG`, whose unambiguous speed `radartrack info` prints.

#![allow(
    clippy::expect_used,
    clippy::panic,
    clippy::unwrap_used,
    clippy::print_stdout,
    missing_docs,
    reason = "a benchmark: a failure is a failed run"
)]

use radar_hal::{
    AdcFrame, FrameSource as _,
    sim::{Scene, SimRadar, Trajectory},
};
use radartrack_core::Pipeline;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [cfg, from, to, scenes @ ..] = args.as_slice() else {
        panic!("usage: CFG FROM_MPS TO_MPS SCENE…");
    };
    let text = std::fs::read_to_string(cfg).expect("the configuration file");
    let config = iwr1843_config::to_radar_config(&iwr1843_config::parse(&text).unwrap()).unwrap();
    let (from, to): (f64, f64) = (from.parse().unwrap(), to.parse().unwrap());
    let limit = config.max_radial_velocity_mps();
    println!("{cfg}: {from} to {to} m/s, unambiguous ±{limit:.3} m/s, 60 frames × seeds 1 and 2");
    println!();
    println!("| scene | frames | beyond the limit | with an estimate | misleading |");
    println!("|---|---|---|---|---|");
    for name in scenes {
        let mut scene = Scene::builtin(name).expect("a built-in scene");
        scene.trajectory = Trajectory::piecewise(&[(0.0, from, 0.0), (6.0, to, 0.0)]);
        let (mut frames, mut beyond, mut estimated, mut misleading) = (0, 0, 0, 0);
        for seed in 1..=2 {
            let mut sim =
                SimRadar::new(config.clone(), scene.clone(), seed).unwrap().with_frame_limit(60);
            let mut pipeline = Pipeline::new(&config).unwrap();
            let mut frame = AdcFrame::new(config.layout());
            while let Ok(meta) = sim.read_frame(&mut frame) {
                let truth = sim.truth(meta.index).speed_mps;
                let e = pipeline.process(&frame, &meta);
                frames += 1;
                beyond += usize::from(truth > limit);
                let wrong = |v: Option<f64>, s: Option<f64>| {
                    v.zip(s).is_some_and(|(v, s)| (v - truth).abs() > 0.05_f64.max(5.0 * s))
                };
                estimated +=
                    usize::from(e.phase_speed_mps.is_some() || e.doppler_speed_mps.is_some());
                misleading += usize::from(
                    wrong(e.phase_speed_mps, e.phase_sigma_mps)
                        || wrong(e.doppler_speed_mps, e.doppler_sigma_mps),
                );
            }
        }
        println!("| {name} | {frames} | {beyond} | {estimated} | {misleading} |");
    }
}
