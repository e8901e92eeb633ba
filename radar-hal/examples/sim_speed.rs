//! Wall-clock time of `SimRadar::synthesize` per frame on one thread.
//!
//! `cargo run --release -p radar-hal --features sim --example sim_speed -- [scene] [frames] [threads]`
//! prints the median, minimum and maximum milliseconds per frame (RadarTrack profile unless the scene
//! carries its own configuration).

use std::time::Instant;

use radar_hal::{
    AdcFrame, RadarConfig,
    sim::{Scene, SimRadar},
};

#[expect(clippy::print_stdout, reason = "an example that prints its measurement")]
fn main() -> Result<(), radar_hal::Error> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "crowd".into());
    let frames: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(10);
    let threads: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1);
    let Some(scene) = Scene::builtin(&name) else {
        return Err(radar_hal::Error::new(
            radar_hal::ErrorKind::InvalidConfig,
            format!("unknown scene '{name}'"),
        ));
    };
    let config = RadarConfig::radartrack();
    let mut sim = SimRadar::new(config.clone(), scene, 1)?.with_threads(threads);
    let mut frame = AdcFrame::new(config.layout());
    let mut ms: Vec<f64> = (0..frames)
        .map(|i| {
            let start = Instant::now();
            sim.synthesize(i, &mut frame);
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    let checksum: i64 = frame.samples().iter().map(|s| i64::from(s.re) + 3 * i64::from(s.im)).sum();
    println!(
        "{name}: {frames} frames on {threads} thread(s): median {:.2} ms, min {:.2}, max {:.2} (last frame checksum {checksum})",
        ms[ms.len() / 2],
        ms[0],
        ms[ms.len() - 1]
    );
    Ok(())
}
