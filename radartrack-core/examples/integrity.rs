//! The integrity benchmark of issue 13: every named simulated scene (the ideal ones and the impaired
//! ones) and an empty one (`tests/worlds.rs`), several noise seeds, the whole `Pipeline`, per method:
//! availability, median / p95 / max speed error, share of estimates within 3σ + 1 mm/s, the worst
//! (error − 1 mm/s)/σ (0 when every error is below 1 mm/s), misleading frames
//! (error > 0.05 m/s and > 5σ) and reversed frames (velocity more than 90° from the truth), and the
//! reasons given for the frames without an estimate.
//!
//! `cargo run --release -p radartrack-core --example integrity -- [FRAMES] [SEEDS] [SCENE…]`
//! (defaults 40 and 3, every named scene; `random:N` adds the random worlds `random-1` …
//! `random-N`, `random:A-B` those from `random-A` to `random-B`). The truth of a frame is the
//! radar's mean velocity over its chirps.
//!
//! The availability in brackets counts the frames with at least 8 static reflectors in view (in front,
//! within ±60°, 0.5 m to 90 % of the maximum range) and slower than the configuration's unambiguous
//! radial speed. The column "with ≥ 8 detected" is the availability over the frames in which at least
//! 8 of those reflectors were detected as static (matched to a point of SNR ≥ 15 dB at their range,
//! azimuth and static radial velocity), and how many such frames there were: a reflector in view
//! may be below the noise or share its range–Doppler cell with another, and then no estimator sees it.
//!
//! The same table on the real configurations of `shared/fixtures/cfg/` is the `radartrack-tests`
//! example `fixture_integrity` (it needs the `.cfg` parser, which this crate does not depend on).

#![allow(
    clippy::expect_used,
    clippy::panic,
    clippy::unwrap_used,
    clippy::print_stdout,
    missing_docs,
    dead_code,
    reason = "a benchmark over built-in scenes: a failure is a failed run"
)]

#[path = "../tests/worlds.rs"]
pub(crate) mod worlds;

use std::collections::BTreeMap;

use radar_hal::{AdcFrame, FrameSource as _};
use radartrack_core::{
    DopplerEgo, DopplerParams, IF_EDGE_FRACTION, Pipeline, Point, SpeedEstimate,
};

/// One estimate: speed, σ, velocity vector (m/s).
type Value = (f64, f64, Option<[f64; 2]>);

#[derive(Default)]
struct Method {
    frames: usize,
    /// Frames with ≥ 8 static reflectors in view, and those of them with an estimate.
    frames_in_view: usize,
    estimated_in_view: usize,
    /// Frames with ≥ 8 static reflectors detected as static ([`static_detected`]), and those of them
    /// with an estimate.
    frames_detected: usize,
    estimated_detected: usize,
    errors: Vec<f64>,
    within: usize,
    /// The largest (error − 1 mm/s)/σ: how far outside its σ the worst estimate was.
    worst_z: f64,
    misleading: usize,
    reversed: usize,
    reasons: BTreeMap<&'static str, usize>,
}

impl Method {
    fn add(
        &mut self,
        value: Option<(f64, f64, Option<[f64; 2]>)>,
        reason: Option<&'static str>,
        truth: [f64; 2],
        in_view: bool,
        detected: bool,
    ) {
        self.frames += 1;
        self.frames_in_view += usize::from(in_view);
        self.frames_detected += usize::from(detected);
        let truth_speed = truth[0].hypot(truth[1]);
        let Some((speed, sigma, velocity)) = value else {
            *self.reasons.entry(reason.unwrap_or("?")).or_default() += 1;
            return;
        };
        self.estimated_in_view += usize::from(in_view);
        self.estimated_detected += usize::from(detected);
        let err = (speed - truth_speed).abs();
        self.errors.push(err);
        self.within += usize::from(err <= 3.0 * sigma + 0.001);
        self.worst_z = self.worst_z.max((err - 0.001) / sigma);
        self.misleading += usize::from(err > 0.05 && err > 5.0 * sigma);
        if let Some(v) = velocity
            && truth_speed > 0.05
            && v[0].hypot(v[1]) > 0.05
            && v[0] * truth[0] + v[1] * truth[1] < 0.0
        {
            self.reversed += 1;
        }
    }

    fn row(&mut self) -> String {
        let n = self.errors.len();
        self.errors.sort_by(f64::total_cmp);
        let pct = |p: f64| {
            if n == 0 { f64::NAN } else { 1e3 * self.errors[((n - 1) as f64 * p).round() as usize] }
        };
        let avail = if self.frames_in_view > 0 {
            format!(
                "{:.0} % ({:.0} %)",
                100.0 * n as f64 / self.frames as f64,
                100.0 * self.estimated_in_view as f64 / self.frames_in_view as f64
            )
        } else {
            format!("{:.0} % (–)", 100.0 * n as f64 / self.frames as f64)
        };
        let detected = if self.frames_detected > 0 {
            format!(
                "{:.0} % of {}",
                100.0 * self.estimated_detected as f64 / self.frames_detected as f64,
                self.frames_detected
            )
        } else {
            "– of 0".into()
        };
        let reasons: Vec<String> = self.reasons.iter().map(|(r, c)| format!("{r} {c}")).collect();
        format!(
            "{avail} | {detected} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} | {}",
            pct(0.5),
            pct(0.95),
            pct(1.0),
            if n == 0 {
                "–".into()
            } else {
                format!("{:.0} %", 100.0 * self.within as f64 / n as f64)
            },
            if n == 0 { "–".into() } else { format!("{:.1}", self.worst_z) },
            self.misleading,
            self.reversed,
            reasons.join(", ")
        )
    }
}

fn phase_of(e: &SpeedEstimate) -> Option<(f64, f64, Option<[f64; 2]>)> {
    Some((e.phase_speed_mps?, e.phase_sigma_mps?, e.phase_velocity_mps))
}

fn doppler_of(e: &SpeedEstimate) -> Option<(f64, f64, Option<[f64; 2]>)> {
    Some((e.doppler_speed_mps?, e.doppler_sigma_mps?, e.velocity_mps))
}

/// Scenes that also get the peer-style comparison row (`Doppler (peak bin)`).
fn with_peak_bin_row(name: &str) -> bool {
    name.starts_with("crawl")
}

/// The Doppler fit a peer without sub-bin refinement would make: every point's radial velocity
/// rounded to the Doppler resolution λ/(2·loops·T_loop) (the peak bin of an unpadded Doppler FFT),
/// then the same gated RANSAC fit as the pipeline's.
fn peak_bin_doppler(
    ego: &mut DopplerEgo,
    points: &[Point],
    resolution_mps: f64,
    scratch: &mut Vec<Point>,
) -> (Option<Value>, Option<&'static str>) {
    scratch.clear();
    scratch.extend(points.iter().map(|p| Point {
        radial_velocity_mps: (p.radial_velocity_mps / resolution_mps).round() * resolution_mps,
        ..*p
    }));
    match ego.estimate(scratch) {
        // Rounded radial velocities can fit exactly (every residual 0); such a peer still knows its
        // rounding: at least the quantisation's σ (a bin over √12) over the static points' count.
        Ok(v) => {
            let quantisation_mps = resolution_mps / (12.0 * v.inliers.len().max(1) as f64).sqrt();
            (Some((v.speed_mps, v.sigma_mps().max(quantisation_mps), Some(v.velocity_mps))), None)
        }
        Err(_) => (None, Some("no_fit")),
    }
}

/// Static reflectors in view (as [`worlds::static_in_view`] counts them; the radar at `state`) that the
/// radar detected as static: each matched one-to-one to a detected point within 2 range resolutions,
/// 0.1 in the sine of azimuth and 0.1 m/s of the radial velocity a static reflector there has (the
/// Doppler estimator's static gate), with an SNR of 15 dB or more. A reflector in view may sit below
/// the noise (weak, far, near the IF filter's edge) or share its range–Doppler cell with another;
/// this count says how many the data holds.
fn static_detected(
    sim: &radar_hal::sim::SimRadar,
    state: &radar_hal::sim::RadarState,
    points: &[Point],
) -> usize {
    let range_tolerance_m = 2.0 * sim.config().range_resolution_m();
    let mut used = vec![false; points.len()];
    let mut count = 0;
    for t in sim.scene().static_targets() {
        let p = state.to_radar(t.position_m);
        if !worlds::in_view(sim, p) {
            continue;
        }
        let [x, y, z] = p;
        let r = (x * x + y * y + z * z).sqrt();
        let rate = state.velocity_to_radar(t.position_m, [0.0; 3]);
        let radial_mps = (p[0] * rate[0] + p[1] * rate[1] + p[2] * rate[2]) / r;
        let sin_az = x / r;
        let found = points.iter().enumerate().position(|(i, q)| {
            !used[i]
                && q.snr_db >= 15.0
                && (q.range_m - r).abs() <= range_tolerance_m
                && (q.azimuth_rad.sin() * q.elevation_rad.cos() - sin_az).abs() <= 0.1
                && (q.radial_velocity_mps - radial_mps).abs() <= 0.1
        });
        if let Some(i) = found {
            used[i] = true;
            count += 1;
        }
    }
    count
}

/// Makes the simulated radar of a scene name, a noise seed and a frame count.
pub(crate) type MakeRadar = dyn Fn(&str, u64, u64) -> radar_hal::sim::SimRadar + Sync;

fn run(name: &str, frames: u64, seeds: u64, radar: &MakeRadar) -> (Method, Method, Method) {
    let (mut phase, mut doppler, mut peak) =
        (Method::default(), Method::default(), Method::default());
    for seed in 1..=seeds {
        let mut sim = radar(name, seed, frames);
        let config = sim.config().clone();
        let mut pipeline = Pipeline::new(&config).expect("valid");
        let mut peak_ego = DopplerEgo::new(DopplerParams {
            max_radial_velocity_mps: config.max_radial_velocity_mps(),
            range_bins: config.layout().samples,
            max_range_m: IF_EDGE_FRACTION * config.max_range_m(),
            ..DopplerParams::default()
        });
        let resolution_mps = 2.0 * config.max_radial_velocity_mps() / config.layout().loops as f64;
        let mut scratch = Vec::new();
        let mut frame = AdcFrame::new(config.layout());
        while let Ok(meta) = sim.read_frame(&mut frame) {
            let frame_truth = sim.truth(meta.index);
            let truth = frame_truth.velocity_mps;
            let state = sim.scene().trajectory.radar_state_at(frame_truth.timestamp_s);
            // A frame faster than the configuration can measure has no right estimate to give.
            let measurable = truth[0].hypot(truth[1]) <= config.max_radial_velocity_mps();
            let in_view = measurable && worlds::static_in_view(&sim, meta.index) >= 8;
            let e = pipeline.process(&frame, &meta);
            let detected = measurable && static_detected(&sim, &state, pipeline.points()) >= 8;
            if std::env::var_os("INTEGRITY_TRACE").is_some() {
                let iq: Vec<String> =
                    pipeline.iq_image_ratios().map(|w| format!("{w:.4}")).collect();
                println!(
                    "{} seed {seed} frame {}: iq {iq:?} truth {:.4} {:?} phase {:?}±{:?} {:?} v {:?} refl {} doppler {:?}±{:?} {:?} v {:?} yaw {:?} static {} moving {}",
                    name,
                    meta.index,
                    truth[0].hypot(truth[1]),
                    truth,
                    e.phase_speed_mps,
                    e.phase_sigma_mps,
                    e.phase_reason,
                    e.phase_velocity_mps,
                    e.reflectors_used,
                    e.doppler_speed_mps,
                    e.doppler_sigma_mps,
                    e.doppler_reason,
                    e.velocity_mps,
                    e.yaw_rate_rad_per_s,
                    e.static_points,
                    e.dynamic_points
                );
            }
            if std::env::var("INTEGRITY_POINTS").ok().and_then(|v| v.parse::<u64>().ok())
                == Some(meta.index)
            {
                for t in sim.scene().static_targets() {
                    let [x, y, z] = state.to_radar(t.position_m);
                    let r = (x * x + y * y + z * z).sqrt();
                    if y > 0.0 && r < config.max_range_m() {
                        println!(
                            "  truth static r {r:.3} az {:.1} el {:.1} rcs {:.1}",
                            x.atan2(y).to_degrees(),
                            z.atan2(x.hypot(y)).to_degrees(),
                            t.rcs_dbsm
                        );
                    }
                }
                for (p, l) in pipeline.points().iter().zip(pipeline.labels()) {
                    println!(
                        "  r {:.3} bin {} az {:.1} vr {:.4} snr {:.1} {:?}",
                        p.range_m,
                        p.range_bin,
                        p.azimuth_rad.to_degrees(),
                        p.radial_velocity_mps,
                        p.snr_db,
                        l
                    );
                }
            }
            phase.add(phase_of(&e), e.phase_reason.map(|r| r.as_str()), truth, in_view, detected);
            doppler.add(
                doppler_of(&e),
                e.doppler_reason.map(|r| r.as_str()),
                truth,
                in_view,
                detected,
            );
            if with_peak_bin_row(name) {
                let (value, reason) = peak_bin_doppler(
                    &mut peak_ego,
                    pipeline.points(),
                    resolution_mps,
                    &mut scratch,
                );
                peak.add(value, reason, truth, in_view, detected);
            }
        }
    }
    (phase, doppler, peak)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let frames: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(40);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(3);
    let only: Vec<String> = args.flat_map(|a| expand_random(&a)).collect();
    let mut all: Vec<String> = worlds::names().into_iter().map(str::to_owned).collect();
    all.retain(|w| only.is_empty() || only.contains(w));
    all.extend(only.iter().filter(|w| w.starts_with("random-")).cloned());
    table(&all, frames, seeds, &worlds::radar);
}

/// A scene argument: `random:N` stands for `random-1` … `random-N` and `random:A-B` for
/// `random-A` … `random-B` (the random worlds of [`worlds::random`]), anything else for itself.
pub(crate) fn expand_random(arg: &str) -> Vec<String> {
    let Some(range) = arg.strip_prefix("random:") else { return vec![arg.to_owned()] };
    let (first, last) = match range.split_once('-') {
        Some((a, b)) => (a.parse().ok(), b.parse().ok()),
        None => (Some(1), range.parse().ok()),
    };
    match (first, last) {
        (Some(first), Some(last)) => worlds::random_names(first.max(1)..=last),
        _ => vec![arg.to_owned()],
    }
}

/// Prints the table of `names` (`frames` frames × `seeds` seeds each, two scenes at a time), the
/// radars made by `radar`.
pub(crate) fn table(names: &[String], frames: u64, seeds: u64, radar: &MakeRadar) {
    println!(
        "{frames} frames × {seeds} seeds per scene; errors in mm/s; availability: all frames (frames with ≥ 8 static reflectors in view); with ≥ 8 detected: availability over the frames with at least 8 of them detected as static, and their count"
    );
    println!();
    println!(
        "| scene | method | availability | with ≥ 8 detected | median | p95 | max | within 3σ+1 mm/s | worst (error − 1 mm/s)/σ | misleading | reversed | reasons (frames without) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<(usize, (Method, Method, Method))> = std::thread::scope(|s| {
        let work = || {
            let mut done = Vec::new();
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(w) = names.get(i) else { return done };
                done.push((i, run(w, frames, seeds, radar)));
            }
        };
        let a = s.spawn(work);
        let b = s.spawn(work);
        let mut r = a.join().expect("scene thread");
        r.extend(b.join().expect("scene thread"));
        r
    });
    results.sort_by_key(|(i, _)| *i);
    for (i, (mut p, mut d, mut k)) in results {
        println!("| {} | phase | {} |", names[i], p.row());
        println!("| {} | Doppler | {} |", names[i], d.row());
        if with_peak_bin_row(&names[i]) {
            println!("| {} | Doppler (peak bin) | {} |", names[i], k.row());
        }
    }
}
