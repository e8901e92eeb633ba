//! Incomplete frames (issue 17): with packet loss every frame is incomplete. Each one that lost little
//! enough is repaired (`radartrack_core::lossy`: its lost chirp loops rebuilt from their whole
//! neighbours) and both methods estimate it, flagged `complete=false` with its σ widened; a frame that
//! lost too much says `frame_incomplete`. Figures at 0.1, 1 and 3 % loss: BENCHMARKS.md, "Packet loss".

use std::{
    fs,
    net::{SocketAddr, UdpSocket},
    time::Duration,
};

use dca1000::{Dca1000Emulator, emulator::EmulatorConfig};
use radar_hal::{
    RadarConfig,
    sim::{Scene, SimRadar},
};

use crate::{
    capture::capture_args,
    util::{run, stderr},
};

/// Payload bytes of one DCA1000 data packet at the RadarTrack profile's packet size.
const PACKET_BYTES: usize = 1456;

/// A simulated capture directory of the `oblique` scene (0.5 m/s) whose frames lost packets, the
/// zero-filled ranges listed in `gaps.csv` and `frames.csv` as the capture engine writes them. Each
/// packet of each frame is lost with probability `loss` (seeded, independent), as on a congested link.
fn lossy_capture(frames: &str, loss: f64) -> (tempfile::TempDir, std::path::PathBuf) {
    lossy_capture_with(frames, |_, packets, next| {
        (0..packets).filter(|_| (next() % 1_000_000) as f64 / 1e6 < loss).collect()
    })
}

/// As [`lossy_capture`], with `lost(frame, packets, rng)` choosing each frame's lost packets.
fn lossy_capture_with(
    frames: &str,
    mut lost: impl FnMut(usize, usize, &mut dyn FnMut() -> u64) -> Vec<usize>,
) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let cap = dir.path().join("lossy");
    let res = run(&[
        "simulate",
        "--scene",
        "oblique",
        "--out",
        cap.to_str().unwrap(),
        "--frames",
        frames,
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let toml: toml::Table = fs::read_to_string(cap.join("capture.toml")).unwrap().parse().unwrap();
    let frame_bytes = toml["info"]["frame_bytes"].as_integer().unwrap() as usize;
    let packets = frame_bytes.div_ceil(PACKET_BYTES);
    let mut adc = fs::read(cap.join("adc_data.bin")).unwrap();
    let frames_csv = fs::read_to_string(cap.join("frames.csv")).unwrap();
    let mut rows = vec![frames_csv.lines().next().unwrap().to_owned()];
    let mut gaps = vec!["index,start_byte,end_byte".to_owned()];
    let mut x = 0x9e37_79b9_7f4a_7c15_u64;
    for line in frames_csv.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let index: usize = fields[0].parse().unwrap();
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut lost = lost(index, packets, &mut next);
        lost.sort_unstable();
        lost.dedup();
        let mut zeroed = 0;
        for packet in lost {
            let start = packet * PACKET_BYTES;
            let end = (start + PACKET_BYTES).min(frame_bytes);
            adc[index * frame_bytes + start..index * frame_bytes + end].fill(0);
            gaps.push(format!("{index},{start},{end}"));
            zeroed += end - start;
        }
        rows.push(format!("{},{},{},{zeroed}", fields[0], fields[1], u8::from(zeroed == 0)));
    }
    fs::write(cap.join("adc_data.bin"), adc).unwrap();
    fs::write(cap.join("frames.csv"), rows.join("\n") + "\n").unwrap();
    fs::write(cap.join("gaps.csv"), gaps.join("\n") + "\n").unwrap();
    (dir, cap)
}

fn rows(out: &[u8]) -> Vec<Vec<String>> {
    String::from_utf8_lossy(out)
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect()
}

/// Column of `name` in the estimates CSV header of `out`.
fn column(out: &[u8], name: &str) -> usize {
    let text = String::from_utf8_lossy(out);
    let header = text.lines().next().unwrap();
    header.split(',').position(|c| c == name).unwrap_or_else(|| panic!("no {name} in {header}"))
}

/// The truth's speed by frame.
fn truth(cap: &std::path::Path) -> Vec<f64> {
    fs::read_to_string(cap.join("truth.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect()
}

/// Both methods estimate at least 90 % of the CSV's frames, each estimate within 3σ + 1 mm/s of
/// `truth` (by frame index).
fn assert_most_frames_estimated_within_sigma(out: &[u8], truth: &[f64]) {
    let all = rows(out);
    for (method, speed, sigma) in [
        ("phase", "phase_speed_mps", "phase_sigma_mps"),
        ("Doppler", "doppler_speed_mps", "doppler_sigma_mps"),
    ] {
        let (speed, sigma) = (column(out, speed), column(out, sigma));
        let estimated: Vec<&Vec<String>> = all.iter().filter(|r| !r[speed].is_empty()).collect();
        assert!(
            estimated.len() * 10 >= all.len() * 9,
            "{method}: {} of {} frames estimated",
            estimated.len(),
            all.len()
        );
        for r in estimated {
            let frame: usize = r[0].parse().unwrap();
            let (v, s): (f64, f64) = (r[speed].parse().unwrap(), r[sigma].parse().unwrap());
            let err = (v - truth[frame]).abs();
            assert!(
                err <= 3.0 * s + 0.001,
                "{method} frame {frame}: error {err} > 3σ + 1 mm/s, σ {s}"
            );
        }
    }
}

#[test]
fn one_percent_packet_loss_is_estimated_within_sigma_and_flagged_incomplete() {
    // The failing case of issue 17: at 1 % loss (about 15 of a frame's 1536 packets) most frames got
    // no estimate, with or without --allow-incomplete.
    let (_d, cap) = lossy_capture("24", 0.01);
    let frames_csv = fs::read_to_string(cap.join("frames.csv")).unwrap();
    assert!(frames_csv.lines().skip(1).all(|l| l.split(',').nth(2) == Some("0")), "all incomplete");
    let res = run(&["estimate", cap.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let all = rows(&res.stdout);
    assert_eq!(all.len(), 24);
    let truth = truth(&cap);
    let complete = column(&res.stdout, "complete");
    for r in &all {
        assert_eq!(r[complete], "false", "flagged incomplete: {r:?}");
    }
    assert_most_frames_estimated_within_sigma(&res.stdout, &truth);
    // The old flag is accepted and changes nothing.
    let flagged = run(&["estimate", cap.to_str().unwrap(), "--allow-incomplete"]);
    assert!(flagged.status.success(), "{}", stderr(&flagged));
    assert_eq!(flagged.stdout, res.stdout);
    let help = run(&["estimate", "--help"]);
    let help = String::from_utf8_lossy(&help.stdout);
    // --help says which: estimated from the complete part, no flag needed.
    assert!(
        help.contains("complete=false")
            && help.contains("estimated from its complete part")
            && help.contains("no flag needed"),
        "{help}"
    );
}

#[test]
fn the_sigma_of_a_repaired_frame_is_wider_than_of_the_whole_frame() {
    let (_d, cap) = lossy_capture("8", 0.01);
    let lossy = run(&["estimate", cap.to_str().unwrap()]);
    assert!(lossy.status.success(), "{}", stderr(&lossy));
    // The same frames whole: the simulated capture before the loss (frames.csv and gaps.csv say so).
    let whole = cap.with_file_name("whole");
    let res =
        run(&["simulate", "--scene", "oblique", "--out", whole.to_str().unwrap(), "--frames", "8"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let full = run(&["estimate", whole.to_str().unwrap()]);
    assert!(full.status.success(), "{}", stderr(&full));
    let sigma = column(&full.stdout, "doppler_sigma_mps");
    let median = |out: &[u8]| {
        let mut s: Vec<f64> = rows(out).iter().filter_map(|r| r[sigma].parse().ok()).collect();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    assert!(median(&lossy.stdout) > median(&full.stdout), "a repaired frame's σ is widened");
}

#[test]
fn a_frame_that_lost_too_much_says_frame_incomplete() {
    // Frame 2 loses two blocks of a twentieth of its packets (9 loops in a row each) at a third and
    // two thirds: too long a gap to rebuild, and no run of whole loops holds half the frame.
    // Frames 0, 1 and 3 lose one packet each.
    let (_d, cap) = lossy_capture_with("4", |frame, packets, _| {
        if frame == 2 {
            let block = |at: usize| at..at + packets / 20;
            block(packets / 3).chain(block(2 * packets / 3)).collect()
        } else {
            vec![packets / 3]
        }
    });
    let res = run(&["estimate", cap.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let all = rows(&res.stdout);
    let [speed, reason] = ["doppler_speed_mps", "doppler_reason"].map(|c| column(&res.stdout, c));
    let phase_reason = column(&res.stdout, "phase_reason");
    assert_eq!(all.len(), 4);
    for r in &all {
        if r[0] == "2" {
            assert_eq!((r[speed].as_str(), r[reason].as_str()), ("", "frame_incomplete"), "{r:?}");
            assert_eq!(r[phase_reason], "frame_incomplete", "{r:?}");
        } else {
            assert!(!r[speed].is_empty(), "one lost packet is repaired: {r:?}");
        }
    }
    assert!(stderr(&res).contains("frame_incomplete 1"), "the summary counts it: {}", stderr(&res));
}

#[test]
fn a_capture_through_the_emulated_card_at_one_percent_loss_is_estimated_within_sigma() {
    // The whole path of issue 17's report: the card (emulated on loopback) streams the oblique scene
    // and drops 1 % of its data packets, `capture` records it (every frame incomplete, the lost bytes
    // zero-filled and listed), and `estimate` still gives both speeds of nearly every frame, flagged
    // complete=false and within their σ of the truth (the same scene and seed simulated).
    let (frames, seed) = (12_u64, 5_u64);
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let res = run(&[
        "simulate",
        "--scene",
        "oblique",
        "--seed",
        &seed.to_string(),
        "--frames",
        &frames.to_string(),
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let truth = truth(&sim);

    let free = |ip: [u8; 4]| {
        UdpSocket::bind(SocketAddr::from((ip, 0))).unwrap().local_addr().unwrap().port()
    };
    let (config_port, data_port) = (free([127, 0, 0, 2]), free([127, 0, 0, 1]));
    let config = RadarConfig::radartrack();
    let mut emu = EmulatorConfig::loopback(SocketAddr::from(([127, 0, 0, 1], data_port)));
    emu.config_addr = SocketAddr::from(([127, 0, 0, 2], config_port));
    emu.data_bind_addr = SocketAddr::from(([127, 0, 0, 2], 0));
    emu.iq_order = config.iq_order;
    emu.frame_period = Some(Duration::from_secs_f64(config.frame_period_s));
    // Two frames more than the capture takes: a lost last packet leaves a frame open until the next.
    emu.frame_limit = Some(frames + 2);
    emu.faults.loss = 0.01;
    emu.faults.seed = seed;
    let scene = SimRadar::new(config, Scene::builtin("oblique").unwrap(), seed).unwrap();
    let card = Dca1000Emulator::spawn(emu, Box::new(scene)).unwrap();

    let cap = dir.path().join("cap");
    let ports = [config_port.to_string(), data_port.to_string()];
    let cfg = sim.join("capture.cfg");
    let mut args = capture_args(cap.to_str().unwrap(), cfg.to_str().unwrap(), &ports);
    let count = frames.to_string();
    args.extend(["--frames", &count]);
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    let report = card.shutdown();
    assert!(report.dropped.len() as u64 > frames * 5, "the card dropped packets: {report:?}");
    let frames_csv = fs::read_to_string(cap.join("frames.csv")).unwrap();
    assert_eq!(frames_csv.lines().count() as u64, frames + 1, "{frames_csv}");
    assert!(
        frames_csv.lines().skip(1).all(|l| l.split(',').nth(2) == Some("0")),
        "every frame lost packets: {frames_csv}"
    );

    let res = run(&["estimate", cap.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let all = rows(&res.stdout);
    assert_eq!(all.len() as u64, frames);
    let complete = column(&res.stdout, "complete");
    assert!(all.iter().all(|r| r[complete] == "false"), "all flagged incomplete");
    assert_most_frames_estimated_within_sigma(&res.stdout, &truth);
}

/// Frames transformed on worker threads (`--threads`, radartrack_core::DspWorkers) give the same
/// estimates and point clouds as one thread, byte for byte, with whole frames, repairable ones and
/// one beyond repair mixed: those are estimated on the calling thread after the frames before them,
/// and the IQ correction and the priors see every frame in order.
#[test]
fn the_estimates_and_points_are_the_same_on_one_thread_and_on_three_with_lost_frames_among_whole_ones()
 {
    let (_d, cap) = lossy_capture_with("12", |frame, packets, next| match frame {
        // Little lost (repaired), then most of a frame (beyond repair); the rest whole.
        3 | 4 | 9 => (0..4).map(|_| (next() % packets as u64) as usize).collect(),
        6 => (packets / 10..packets).collect(),
        _ => Vec::new(),
    });
    let dir = cap.parent().unwrap();
    let mut outputs = Vec::new();
    for threads in ["1", "3"] {
        let mcap = dir.join(format!("t{threads}.mcap"));
        let csv = run(&["estimate", cap.to_str().unwrap(), "--threads", threads]);
        assert!(csv.status.success(), "{}", stderr(&csv));
        let res = run(&[
            "estimate",
            cap.to_str().unwrap(),
            "--threads",
            threads,
            "--out",
            mcap.to_str().unwrap(),
        ]);
        assert!(res.status.success(), "{}", stderr(&res));
        outputs.push((csv.stdout, fs::read(&mcap).unwrap()));
    }
    let all = rows(&outputs[0].0);
    assert_eq!(all.len(), 12);
    let complete = column(&outputs[0].0, "complete");
    let flags: Vec<&str> = all.iter().map(|r| r[complete].as_str()).collect();
    assert_eq!(flags.iter().filter(|f| **f == "false").count(), 4, "{flags:?}");
    assert!(outputs[0].0 == outputs[1].0, "the CSVs differ");
    assert!(outputs[0].1 == outputs[1].1, "the MCAP files (estimates and point clouds) differ");
}
