//! `radartrack plot`: the SVG of an estimates file, read back and checked series by series.

use std::{fs, path::Path};

use crate::util::{assert_one_line_error, run, stderr};

/// The series colours `radartrack plot` documents (the dashboard's).
const PHASE: &str = "#1F6FD1";
const DOPPLER: &str = "#E07B00";
const TRUTH: &str = "#3A3A3A";
const STATIC: &str = "#4D7EA8";
const DYNAMIC: &str = "#D62F2F";

/// Every `<polyline>` of `svg` drawn in `stroke`, as its points.
fn polylines(svg: &str, stroke: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|rest| {
            let tag = &rest[..rest.find('>').unwrap()];
            if !tag.contains(&format!("stroke=\"{stroke}\"")) {
                return None;
            }
            let points = tag.split("points=\"").nth(1)?.split('"').next()?;
            Some(
                points
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect(),
            )
        })
        .collect()
}

/// The longest polyline in `stroke` (the series; the legend's sample has two points).
fn series(svg: &str, stroke: &str) -> Vec<(f64, f64)> {
    polylines(svg, stroke).into_iter().max_by_key(Vec::len).unwrap_or_default()
}

fn estimates(dir: &Path, frames: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let sim = dir.join("sim");
    let res =
        run(&["simulate", "--scene", "crawl", "--out", sim.to_str().unwrap(), "--frames", frames]);
    assert!(res.status.success(), "{}", stderr(&res));
    let est = dir.join("est.csv");
    let res = run(&["estimate", sim.to_str().unwrap(), "--out", est.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    (sim, est)
}

#[test]
fn plot_draws_both_speeds_the_truth_and_the_point_counts_as_svg() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, est) = estimates(dir.path(), "12");
    let svg_path = dir.path().join("speeds.svg");
    let res = run(&[
        "plot",
        est.to_str().unwrap(),
        "--out",
        svg_path.to_str().unwrap(),
        "--truth",
        sim.to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let svg = fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "a whole SVG");
    let csv = fs::read_to_string(&est).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12);
    let phase_n = rows.iter().filter(|r| !r[2].is_empty()).count();
    let doppler_n = rows.iter().filter(|r| !r[3].is_empty()).count();
    assert!(phase_n >= 10 && doppler_n >= 10, "{csv}");

    let phase = series(&svg, PHASE);
    let doppler = series(&svg, DOPPLER);
    assert_eq!(phase.len(), phase_n, "one phase point per phase estimate");
    assert_eq!(doppler.len(), doppler_n, "one Doppler point per Doppler estimate");
    // The crawl speeds up (5 to 40 mm/s): both lines climb, i.e. the SVG y falls, left to right.
    for line in [&phase, &doppler] {
        assert!(line.windows(2).all(|w| w[1].0 > w[0].0), "time runs left to right");
        assert!(line.last().unwrap().1 < line[0].1, "speed rises: {line:?}");
    }
    // The truth is drawn (dashed: many short polylines), and both point counts below the speeds.
    assert!(polylines(&svg, TRUTH).len() > 2, "the truth is drawn");
    let stat = series(&svg, STATIC);
    let dynamic = series(&svg, DYNAMIC);
    assert_eq!((stat.len(), dynamic.len()), (12, 12));
    assert!(
        stat[0].1 > phase.iter().map(|p| p.1).fold(0.0, f64::max),
        "the counts are the lower panel"
    );
    // The σ bands are filled polygons in the series' colours.
    assert!(svg.contains("<polygon") && svg.contains(&format!("fill=\"{PHASE}\"")), "phase band");
    assert!(svg.contains(&format!("fill=\"{DOPPLER}\"")), "Doppler band");
    for label in [
        "phase (RadarTrack) ± σ",
        "Doppler ± σ",
        "ground truth",
        "static points",
        "dynamic points",
        "time (s)",
        "speed (m/s)",
    ] {
        assert!(svg.contains(label), "legend or axis '{label}' missing");
    }
}

#[test]
fn plot_reads_json_lines_and_refuses_png_and_an_existing_output() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, _) = estimates(dir.path(), "6");
    let res = run(&["estimate", sim.to_str().unwrap(), "--format", "jsonl"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let jsonl = dir.path().join("est.jsonl");
    fs::write(&jsonl, &res.stdout).unwrap();
    let svg_path = dir.path().join("j.svg");
    let res = run(&["plot", jsonl.to_str().unwrap(), "--out", svg_path.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let svg = fs::read_to_string(&svg_path).unwrap();
    assert_eq!(series(&svg, STATIC).len(), 6);
    assert!(series(&svg, PHASE).len() >= 5);
    assert!(polylines(&svg, TRUTH).is_empty(), "no truth without --truth");

    let again = run(&["plot", jsonl.to_str().unwrap(), "--out", svg_path.to_str().unwrap()]);
    assert_one_line_error(&again, 2, "--force");
    let png = dir.path().join("x.png");
    let res = run(&["plot", jsonl.to_str().unwrap(), "--out", png.to_str().unwrap()]);
    assert_one_line_error(&res, 2, ".svg");
    assert!(!png.exists());
    let bad = dir.path().join("bad.csv");
    fs::write(&bad, "a,b\n1,2\n").unwrap();
    let res =
        run(&["plot", bad.to_str().unwrap(), "--out", dir.path().join("b.svg").to_str().unwrap()]);
    assert_one_line_error(&res, 2, "timestamp_s");
}
