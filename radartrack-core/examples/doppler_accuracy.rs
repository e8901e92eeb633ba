//! Doppler ego-speed accuracy on the simulated scenes, and how well three static/dynamic splits
//! separate static points from movers.
//!
//! ```text
//! cargo run --release -p radartrack-core --example doppler_accuracy [FRAMES_PER_SCENE]
//! ```
#![expect(clippy::print_stdout, reason = "an example that prints a table")]

use radar_hal::{
    AdcFrame, RadarConfig,
    sim::{Scene, SimRadar},
};
use radartrack_core::{
    DopplerEgo, DopplerParams, DspOutput, DspPlan, EgoVelocity, Point, PointClass, SplitCounts,
    split_kde, split_mad,
};

/// Seed of the simulated receiver noise.
const SEED: u64 = 2026;

/// Which simulated reflector a detection comes from: `Some(true)` static, `Some(false)` moving,
/// `None` when no reflector is within 0.15 m in range and 6° in azimuth.
fn truth_labels(
    sim: &SimRadar,
    config: &RadarConfig,
    frame: u64,
    points: &[Point],
) -> Vec<Option<bool>> {
    let t_mid =
        sim.truth(frame).timestamp_s + config.idle_time_s + 0.5 * config.active_frame_time_s();
    let radar = sim.scene().trajectory.position_at(t_mid);
    let targets: Vec<(f64, f64, bool)> = sim
        .scene()
        .targets
        .iter()
        .map(|t| {
            let p = t.position_at(t_mid);
            let rel = [p[0] - radar[0], p[1] - radar[1], p[2] - radar[2]];
            let range = (rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]).sqrt();
            (range, rel[0].atan2(rel[1]), t.is_static())
        })
        .collect();
    points
        .iter()
        .map(|p| {
            targets
                .iter()
                .filter(|t| {
                    (t.0 - p.range_m).abs() < 0.15
                        && (t.1 - p.azimuth_rad).abs() < 6f64.to_radians()
                })
                .min_by(|a, b| {
                    let da = (a.0 - p.range_m).abs() / 0.15 + (a.1 - p.azimuth_rad).abs() / 0.1;
                    let db = (b.0 - p.range_m).abs() / 0.15 + (b.1 - p.azimuth_rad).abs() / 0.1;
                    da.total_cmp(&db)
                })
                .map(|t| t.2)
        })
        .collect()
}

fn tally(labels: &[PointClass], truth: &[Option<bool>]) -> SplitCounts {
    let (l, t): (Vec<PointClass>, Vec<bool>) =
        labels.iter().zip(truth).filter_map(|(&l, t)| t.map(|s| (l, s))).unzip();
    SplitCounts::tally(&l, &t)
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

#[derive(Default)]
struct SceneStats {
    speed_err: Vec<f64>,
    heading_err_deg: Vec<f64>,
    frames: usize,
    in_band: usize,
    estimates: usize,
    ransac: SplitCounts,
    kde: SplitCounts,
    mad: SplitCounts,
    no_estimate: std::collections::BTreeMap<String, usize>,
}

fn run_scene(name: &str, frames: u64) -> Result<SceneStats, Box<dyn std::error::Error>> {
    let config = RadarConfig::radartrack();
    let scene = Scene::builtin(name).ok_or_else(|| format!("no built-in scene {name}"))?;
    let duration_s = scene.trajectory.knots().last().map_or(8.0, |k| k.time_s.max(8.0));
    let mut sim = SimRadar::new(config.clone(), scene, SEED)?;
    let mut dsp = DspPlan::new(&config)?;
    let mut out = DspOutput::new(&dsp);
    let mut ego = DopplerEgo::new(DopplerParams::default());
    let mut velocity = EgoVelocity::default();
    let mut frame = AdcFrame::new(config.layout());
    let mut labels = Vec::new();
    let mut stats = SceneStats::default();
    let total = (duration_s / config.frame_period_s) as u64;
    for k in 0..frames {
        let idx = k * total / frames;
        sim.synthesize(idx, &mut frame);
        dsp.process(&frame, &mut out);
        let truth = sim.truth(idx);
        stats.frames += 1;
        let result = ego.estimate_into(out.points(), &mut velocity);
        let in_band = name == "crawl" || (0.2..=1.5).contains(&truth.speed_mps);
        stats.in_band += usize::from(in_band);
        if let Err(why) = result {
            let variant =
                format!("{why:?}").split([' ', '{']).next().unwrap_or_default().to_owned();
            *stats.no_estimate.entry(variant).or_default() += 1;
            continue;
        }
        stats.estimates += 1;
        if in_band {
            stats.speed_err.push((velocity.speed_mps - truth.speed_mps).abs());
            if truth.speed_mps > 0.05 {
                stats
                    .heading_err_deg
                    .push((velocity.heading_rad - truth.heading_rad).abs().to_degrees());
            }
        }
        let truth_static = truth_labels(&sim, &config, idx, out.points());
        stats.ransac.add(tally(ego.labels(), &truth_static));
        // The distribution splits see the same gated points as the RANSAC fit.
        let gate = |labels: &mut Vec<PointClass>| {
            for (l, e) in labels.iter_mut().zip(ego.labels()) {
                if *e == PointClass::Gated {
                    *l = PointClass::Gated;
                }
            }
        };
        split_kde(out.points(), velocity.heading_rad, &mut labels);
        gate(&mut labels);
        stats.kde.add(tally(&labels, &truth_static));
        split_mad(out.points(), velocity.heading_rad, 0.01, &mut labels);
        gate(&mut labels);
        stats.mad.add(tally(&labels, &truth_static));
    }
    Ok(stats)
}

fn split_cell(c: SplitCounts) -> String {
    format!(
        "{}/{} kept, {}/{} leaked",
        c.static_kept, c.static_total, c.movers_leaked, c.movers_total
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: u64 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(40);
    println!("Doppler ego-speed on the simulated scenes, {frames} frames each, seed {SEED}");
    println!(
        "(speed band 0.2–1.5 m/s except crawl; heading errors for frames faster than 0.05 m/s)\n"
    );
    println!(
        "| scene | frames in band | estimates | speed MAE median m/s | speed err p90 m/s | heading err median ° | no estimate |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut splits = Vec::new();
    for name in ["walk", "crowd", "oblique", "crawl", "stopgo", "corridor"] {
        let mut s = run_scene(name, frames)?;
        let p90 = {
            let mut e = s.speed_err.clone();
            e.sort_by(f64::total_cmp);
            e.get(e.len() * 9 / 10).copied().unwrap_or(f64::NAN)
        };
        let reasons: Vec<String> = s.no_estimate.iter().map(|(k, n)| format!("{k} {n}")).collect();
        println!(
            "| {name} | {}/{} | {} | {:.4} | {:.4} | {:.2} | {} |",
            s.in_band,
            s.frames,
            s.estimates,
            median(&mut s.speed_err),
            p90,
            median(&mut s.heading_err_deg),
            reasons.join(", ")
        );
        if name == "walk" || name == "crowd" {
            splits.push((name, s.ransac, s.kde, s.mad));
        }
    }
    println!(
        "\nStatic/dynamic split (points matched to a simulated reflector; static kept / movers leaked):\n"
    );
    println!("| scene | RANSAC inliers | KDE mean ± 1σ (paper) | median ± 3·MAD |");
    println!("|---|---|---|---|");
    for (name, r, k, m) in splits {
        println!("| {name} | {} | {} | {} |", split_cell(r), split_cell(k), split_cell(m));
    }
    Ok(())
}
