//! `radartrack estimate` on simulated captures and on bad input.

use std::fs;

use crate::util::{assert_one_line_error, run, stderr};

fn simulated(scene: &str, frames: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cap");
    let res =
        run(&["simulate", "--scene", scene, "--out", out.to_str().unwrap(), "--frames", frames]);
    assert!(res.status.success(), "{}", stderr(&res));
    (dir, out)
}

#[test]
fn estimate_prints_both_speeds_per_frame_in_the_design_columns() {
    let (_d, cap) = simulated("oblique", "6");
    let res = run(&["estimate", cap.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let text = String::from_utf8_lossy(&res.stdout);
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "frame,timestamp_s,phase_speed_mps,doppler_speed_mps,heading_deg,phase_sigma_mps,doppler_sigma_mps,static_points,dynamic_points,complete,phase_reason,doppler_reason,yaw_rate_rad_per_s,yaw_rate_sigma_rad_per_s"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 6);
    for r in &rows {
        let phase: f64 = r[2].parse().expect("a phase speed on oblique");
        let doppler: f64 = r[3].parse().expect("a Doppler speed on oblique");
        assert!((phase - 0.5).abs() < 0.02 && (doppler - 0.5).abs() < 0.05, "{r:?}");
        assert_eq!(r[9], "true");
        assert_eq!((r[10], r[11]), ("", ""), "no reason when both speeds are there: {r:?}");
    }
    let summary = stderr(&res);
    assert!(
        summary.contains("6 frames: phase 6, Doppler 6"),
        "the closing summary line: {summary}"
    );
}

#[test]
fn estimate_writes_jsonl_with_covariance_to_a_file() {
    let (d, cap) = simulated("oblique", "3");
    let out = d.path().join("est.jsonl");
    let res = run(&[
        "estimate",
        cap.to_str().unwrap(),
        "--format",
        "jsonl",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let text = fs::read_to_string(&out).unwrap();
    let first: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(first["frame"], 0);
    assert_eq!(first["velocity_covariance"].as_array().map(Vec::len), Some(4));
    assert!(!d.path().join("est.jsonl.partial").exists());
}

#[test]
fn estimate_of_a_missing_input_names_it() {
    let res = run(&["estimate", "/nonexistent/capture"]);
    assert_one_line_error(&res, 2, "/nonexistent/capture");
}

#[test]
fn estimate_of_raw_data_without_cfg_says_what_is_needed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("adc_data.bin");
    fs::write(&path, vec![0u8; 1024]).unwrap();
    let res = run(&["estimate", path.to_str().unwrap()]);
    assert_one_line_error(&res, 2, "--cfg");
}

#[test]
fn estimate_of_a_file_smaller_than_a_frame_gives_both_sizes() {
    let (d, cap) = simulated("crawl", "1");
    let path = d.path().join("short.bin");
    fs::write(&path, vec![0u8; 1000]).unwrap();
    let res = run(&[
        "estimate",
        path.to_str().unwrap(),
        "--cfg",
        cap.join("capture.cfg").to_str().unwrap(),
    ]);
    assert_one_line_error(&res, 2, "1000");
    assert!(
        stderr(&res).contains("2236416") || stderr(&res).contains("2,236,416"),
        "{}",
        stderr(&res)
    );
}

#[test]
fn estimate_refuses_a_trailing_partial_frame_unless_allowed() {
    let (_d, cap) = simulated("crawl", "2");
    let adc = cap.join("adc_data.bin");
    let mut bytes = fs::read(&adc).unwrap();
    bytes.truncate(bytes.len() - 1000);
    let path = cap.with_file_name("partial.bin");
    fs::write(&path, &bytes).unwrap();
    let cfg = cap.join("capture.cfg");
    // Issue 17: only a warning and garbage speeds before; now an error with the cfg's frame size.
    let res = run(&["estimate", path.to_str().unwrap(), "--cfg", cfg.to_str().unwrap()]);
    assert_one_line_error(&res, 2, "frames of 2236416 bytes");
    assert!(stderr(&res).contains("--allow-partial"), "{}", stderr(&res));
    assert!(res.stdout.is_empty(), "no estimates for a refused input");
    let res = run(&[
        "estimate",
        path.to_str().unwrap(),
        "--cfg",
        cfg.to_str().unwrap(),
        "--allow-partial",
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(
        String::from_utf8_lossy(&res.stdout).lines().count(),
        2,
        "header and the one whole frame"
    );
    assert!(stderr(&res).contains("partial"), "{}", stderr(&res));
}

#[test]
fn estimate_of_random_bytes_is_an_error_or_garbage_estimates_never_a_panic() {
    let (d, cap) = simulated("crawl", "1");
    let path = d.path().join("noise.bin");
    let mut x = 0x1234_5678_u64;
    let bytes: Vec<u8> = (0..2_236_416 * 2)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    fs::write(&path, bytes).unwrap();
    let res = run(&[
        "estimate",
        path.to_str().unwrap(),
        "--cfg",
        cap.join("capture.cfg").to_str().unwrap(),
    ]);
    assert!(!stderr(&res).contains("panicked"), "{}", stderr(&res));
    assert!(res.status.code() == Some(0) || res.status.code() == Some(1));
}

/// `radartrack info`'s unambiguous radial speed of `cfg`, m/s.
fn max_radial_speed_mps(cfg: &str) -> f64 {
    let res = run(&["info", "--cfg", cfg]);
    assert!(res.status.success(), "{}", stderr(&res));
    let text = String::from_utf8(res.stdout).unwrap();
    let line = text.lines().find(|l| l.starts_with("max radial speed")).expect("a speed line");
    let value = line.split('±').nth(1).and_then(|v| v.split_whitespace().next()).unwrap();
    value.parse().unwrap()
}

/// `simulate --scene SCENE --cfg CFG` for 40 frames, then `estimate`: each frame's estimate CSV
/// fields with the true speed from `truth.csv`, m/s.
fn estimated_with_truth(scene: &str, cfg: &str) -> Vec<(Vec<String>, f64)> {
    let dir = tempfile::tempdir().unwrap();
    let cap = dir.path().join("cap");
    let cap_s = cap.to_str().unwrap();
    let res = run(&["simulate", "--scene", scene, "--cfg", cfg, "--out", cap_s, "--frames", "40"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let csv = cap.join("est.csv");
    let res = run(&["estimate", cap_s, "--out", csv.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let est = fs::read_to_string(&csv).unwrap();
    let truth = fs::read_to_string(cap.join("truth.csv")).unwrap();
    est.lines()
        .skip(1)
        .zip(truth.lines().skip(1))
        .map(|(e, t)| {
            let fields = e.split(',').map(str::to_owned).collect();
            (fields, t.split(',').nth(2).unwrap().parse().unwrap())
        })
        .collect()
}

/// The fixture's 2-TX visualizer configuration can measure radial speeds up to ±0.97 m/s, and the
/// walk scene speeds up to 1.5 m/s. A Doppler that wrapped by one span used to leave the static
/// points near the heading split-beamed and looking like movers, and the rest fitted a wrong
/// velocity (frame 38: 0.81 m/s backwards for 1.5 m/s forwards, σ 17 mm/s). The DSP now unfolds it,
/// so each frame above the limit says `beyond_unambiguous` and every estimate below it is right.
#[test]
fn a_walk_faster_than_the_configuration_can_measure_is_beyond_unambiguous_never_wrong() {
    let cfg = crate::util::fixture("cfg/xwr18xx_visualizer_2tx_256.cfg");
    let cfg = cfg.to_str().unwrap();
    let v_max = max_radial_speed_mps(cfg);
    assert!((0.9..1.1).contains(&v_max), "{v_max}");
    let (mut above, mut below) = (0, 0);
    for (e, speed) in estimated_with_truth("walk", cfg) {
        for (value, reason) in [(e[2].as_str(), e[10].as_str()), (e[3].as_str(), e[11].as_str())] {
            if speed > v_max {
                assert_eq!((value, reason), ("", "beyond_unambiguous"), "{e:?} at {speed} m/s");
            } else {
                let v: f64 = value.parse().unwrap_or_else(|_| panic!("{e:?} at {speed} m/s"));
                assert!((v - speed).abs() < 0.01, "{e:?} at {speed} m/s");
            }
        }
        if speed > v_max { above += 1 } else { below += 1 }
    }
    assert!(above >= 15 && below >= 15, "{above} frames above the limit, {below} below");
}

/// Beside a reflecting wall on the 20-loop fixture configuration, a ghost at −50° whose echo's range
/// rate belongs to another line of sight tilted the phase heading fit by 10°, and frame 1 read
/// 0.562 m/s for a true 0.500 with σ 2.7 mm/s (22 σ off, with the Doppler σ wide enough to pass the
/// methods' agreement). Every phase estimate must now hold its truth within 5 σ + 1 mm/s.
#[test]
fn a_ghost_beside_a_reflecting_wall_never_gives_a_confident_wrong_phase_speed() {
    let cfg = crate::util::fixture("cfg/xwr_raw_ros_1843_doppler_v0.cfg");
    let mut estimates = 0;
    for (e, speed) in estimated_with_truth("multipath", cfg.to_str().unwrap()) {
        let (Ok(v), Ok(sigma)) = (e[2].parse::<f64>(), e[5].parse::<f64>()) else { continue };
        estimates += 1;
        assert!((v - speed).abs() <= 5.0 * sigma + 0.001, "{e:?} for {speed} m/s");
    }
    assert!(estimates >= 36, "{estimates} phase estimates of 40 frames");
}

/// Faster than twice the span, a fold by two spans turns the second TDM slot by 2π and cannot be
/// seen in the beam, and a fold by one is unfolded to the wrong side; six points of the hall then
/// formed a rigid set at 0.43 m/s for a true 2.40 m/s (σ 2.5 mm/s). The static reflectors' range
/// rates over the frame show the fold: every frame of the fast ramp (1 to 4 m/s, up to four times the
/// visualizer cfg's ±0.97 m/s) is either right or without an estimate.
#[test]
fn a_ramp_to_four_times_the_span_is_never_misread_by_whole_folds() {
    let cfg = crate::util::fixture("cfg/xwr18xx_visualizer_2tx_256.cfg");
    let mut beyond = 0;
    for (e, speed) in estimated_with_truth("fast", cfg.to_str().unwrap()) {
        for (value, reason) in [(e[2].as_str(), e[10].as_str()), (e[3].as_str(), e[11].as_str())] {
            match value.parse::<f64>() {
                Ok(v) => assert!((v - speed).abs() < 0.05, "{e:?} at {speed} m/s"),
                Err(_) => assert!(!reason.is_empty(), "{e:?}: no estimate and no reason"),
            }
            beyond += usize::from(reason == "beyond_unambiguous");
        }
    }
    assert!(beyond >= 40, "{beyond} method-frames beyond the span");
}
