//! Wall-clock time of `SimRadar::synthesize` per frame on one thread.
//!
//! `cargo run --release -p radar-hal --features sim --example sim_speed -- [scene] [frames] [threads]`
//! prints the median, minimum and maximum wall-clock milliseconds per frame, and the median CPU time of
//! the calling thread per frame (from `/proc/thread-self/schedstat`, so a loaded machine's waiting is
//! left out), on the scene's own configuration or the RadarTrack profile.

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
    let config = scene.config.clone().unwrap_or_else(RadarConfig::radartrack);
    let mut sim = SimRadar::new(config.clone(), scene, 1)?.with_threads(threads);
    let mut frame = AdcFrame::new(config.layout());
    let (mut ms, mut cpu_ms): (Vec<f64>, Vec<f64>) = (0..frames)
        .map(|i| {
            let (start, cpu) = (Instant::now(), thread_cpu_ns());
            sim.synthesize(i, &mut frame);
            let cpu_ms = thread_cpu_ns().zip(cpu).map_or(f64::NAN, |(b, a)| (b - a) as f64 * 1e-6);
            (start.elapsed().as_secs_f64() * 1e3, cpu_ms)
        })
        .unzip();
    ms.sort_by(f64::total_cmp);
    cpu_ms.sort_by(f64::total_cmp);
    let checksum: i64 = frame.samples().iter().map(|s| i64::from(s.re) + 3 * i64::from(s.im)).sum();
    println!(
        "{name}: {frames} frames on {threads} thread(s): wall median {:.2} ms, min {:.2}, max {:.2}; CPU of the calling thread median {:.2} ms (last frame checksum {checksum})",
        ms[ms.len() / 2],
        ms[0],
        ms[ms.len() - 1],
        cpu_ms[cpu_ms.len() / 2],
    );
    Ok(())
}

/// Nanoseconds the calling thread has run on a CPU (Linux), if known.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}
