//! `estimate --allow-incomplete` (issue 17): with packet loss every frame is incomplete, and without the
//! flag every speed is blank; with it, the lost chirp loops are rebuilt from their neighbours and both
//! methods estimate, flagged `complete=false`. Measured so far: at 4 lost packets per frame (0.26 %)
//! every frame is estimated; at 1 % (15 per frame) most frames still are not (see the CLI's README).

use std::fs;

use crate::util::{run, stderr};

/// Payload bytes of one DCA1000 data packet at the RadarTrack profile's packet size.
const PACKET_BYTES: usize = 1456;

/// A simulated capture directory whose every frame lost `lost_per_frame` of its packets, the zero-filled
/// ranges listed in `gaps.csv` and `frames.csv` as the capture engine writes them.
fn lossy_capture(frames: &str, lost_per_frame: usize) -> (tempfile::TempDir, std::path::PathBuf) {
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
        let mut lost: Vec<usize> = (0..lost_per_frame)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x % packets as u64) as usize
            })
            .collect();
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
        rows.push(format!("{},{},0,{zeroed}", fields[0], fields[1]));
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

#[test]
fn light_packet_loss_is_estimated_with_allow_incomplete() {
    let (_d, cap) = lossy_capture("6", 4);
    // The failing case of issue 17: every frame incomplete, every speed blank.
    let res = run(&["estimate", cap.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let plain = rows(&res.stdout);
    assert_eq!(plain.len(), 6);
    for r in &plain {
        assert_eq!(r[9], "false", "{r:?}");
        assert_eq!(r[3], "", "no Doppler speed on an incomplete frame without the flag: {r:?}");
        assert_eq!(r[2], "", "nor a phase speed (it needs the Doppler fit's reflectors): {r:?}");
    }

    let res = run(&["estimate", cap.to_str().unwrap(), "--allow-incomplete"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let allowed = rows(&res.stdout);
    assert_eq!(allowed.len(), 6);
    for r in &allowed {
        assert_eq!(r[9], "false", "still flagged incomplete: {r:?}");
        let doppler: f64 = r[3].parse().unwrap_or_else(|_| panic!("a Doppler speed: {r:?}"));
        let phase: f64 = r[2].parse().unwrap_or_else(|_| panic!("a phase speed: {r:?}"));
        // oblique moves at 0.5 m/s; a whole frame's estimates are within 1 mm/s (phase) and 2 mm/s.
        assert!((doppler - 0.5).abs() < 0.005, "Doppler near the true 0.5 m/s: {r:?}");
        assert!((phase - 0.5).abs() < 0.005, "phase near the true 0.5 m/s: {r:?}");
    }
    let help = run(&["estimate", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("--allow-incomplete"));
}
