//! Validation tests on the fixtures and on edited copies of them.

use super::*;
use crate::testutil::{fixture, radartrack_cfg, replace_line};

fn messages(v: &[Violation]) -> String {
    v.iter().map(ToString::to_string).collect::<Vec<_>>().join("\n")
}

#[test]
fn every_fixture_validates_for_the_demo_without_violation() {
    for name in crate::testutil::FIXTURES {
        let cfg = fixture(name);
        let v = validate(&cfg, Firmware::Demo);
        assert!(v.is_empty(), "{name}:\n{}", messages(&v));
    }
}

#[test]
fn range_fixture_ending_a_tenth_of_a_megahertz_above_81_ghz_is_accepted() {
    let cfg = fixture("xwr_raw_ros_1843_range_v0.cfg");
    let text = cfg.to_string();
    assert!(text.contains("profileCfg 0 77 60 7 61.54 0 0 65"), "fixture changed");
    assert!(validate(&cfg, Firmware::Demo).is_empty());
}

#[test]
fn radartrack_profile_validates_for_studio_cli() {
    let v = validate(&radartrack_cfg(), Firmware::StudioCli);
    assert!(v.is_empty(), "{}", messages(&v));
}

#[test]
fn radartrack_profile_is_refused_for_the_demo_with_the_l3_numbers() {
    let v = validate(&radartrack_cfg(), Firmware::Demo);
    let l3 = v.iter().find(|v| v.message.contains("L3")).expect("an L3 violation");
    assert_eq!(l3.command, "frameCfg");
    for number in ["2,236,416 B", "131,072 B", "2,367,488 B", "1,048,576 B", "at most 80 loops"] {
        assert!(l3.message.contains(number), "{number} missing from: {}", l3.message);
    }
}

fn demo_budget_violations(tx_masks: &[u8], loops: u16, heat_map: bool) -> Vec<Violation> {
    let mut text =
        String::from("channelCfg 15 7 0\nprofileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30\n");
    for (idx, mask) in tx_masks.iter().enumerate() {
        text += &format!("chirpCfg {idx} {idx} 0 0 0 0 0 {mask}\n");
    }
    text += &format!("frameCfg 0 {} {loops} 0 100 1 0\n", tx_masks.len() - 1);
    text += &format!("guiMonitor -1 1 0 0 {} 0 0\n", u8::from(heat_map));
    let cfg = CfgFile::parse(&text).unwrap();
    validate(&cfg, Firmware::Demo).into_iter().filter(|v| v.message.contains("L3")).collect()
}

#[test]
fn demo_l3_allows_80_loops_of_3_tx_and_refuses_81() {
    assert!(demo_budget_violations(&[1, 4, 2], 80, false).is_empty());
    assert_eq!(demo_budget_violations(&[1, 4, 2], 81, false).len(), 1);
}

#[test]
fn demo_l3_with_heat_map_allows_79_loops_of_3_tx_and_refuses_80() {
    assert!(demo_budget_violations(&[1, 4, 2], 79, true).is_empty());
    let v = demo_budget_violations(&[1, 4, 2], 80, true);
    assert!(
        v[0].message.contains("heat map 8,192 B") && v[0].message.contains("at most 79 loops"),
        "{}",
        v[0]
    );
}

#[test]
fn demo_l3_allows_120_loops_of_2_tx_and_224_of_1_tx() {
    assert!(demo_budget_violations(&[1, 4], 120, false).is_empty());
    assert_eq!(demo_budget_violations(&[1, 4], 121, false).len(), 1);
    assert!(demo_budget_violations(&[1], 224, false).is_empty());
    assert_eq!(demo_budget_violations(&[1], 225, false).len(), 1);
}

#[test]
fn studio_cli_has_no_l3_limit() {
    let v = validate(&radartrack_cfg(), Firmware::StudioCli);
    assert!(!v.iter().any(|v| v.message.contains("L3")));
}

#[test]
fn demo_requires_its_processing_commands() {
    let v = validate(&radartrack_cfg(), Firmware::Demo);
    for name in ["cfarCfg", "guiMonitor", "calibData", "cfarFovCfg"] {
        assert!(
            v.iter().any(|v| v.command == name && v.line_no.is_none()),
            "{name}: {}",
            messages(&v)
        );
    }
}

#[test]
fn studio_cli_refuses_the_demos_processing_commands_by_line() {
    let cfg = fixture("xwr18xx_visualizer_2tx_256.cfg");
    let v = validate(&cfg, Firmware::StudioCli);
    let cfar = v.iter().find(|v| v.command == "cfarCfg").expect("cfarCfg refused");
    assert_eq!(cfar.line_no, Some(35));
    assert!(cfar.message.contains("Error -50"));
}

fn violations_after(line_prefix: &str, replacement: &str, firmware: Firmware) -> String {
    let cfg = replace_line(&radartrack_cfg(), line_prefix, replacement);
    messages(&validate(&cfg, firmware))
}

#[test]
fn rejects_ramp_beyond_81_ghz() {
    let m = violations_after(
        "profileCfg",
        "profileCfg 0 78 7 6 65 0 0 60.012 1 256 4400 0 0 30",
        Firmware::StudioCli,
    );
    assert!(m.contains("ramp ends at 81.9008 GHz"), "{m}");
}

#[test]
fn rejects_start_below_76_ghz() {
    let m = violations_after(
        "profileCfg",
        "profileCfg 0 75 7 6 65 0 0 60.012 1 256 4400 0 0 30",
        Firmware::StudioCli,
    );
    assert!(m.contains("start frequency 75 GHz"), "{m}");
}

#[test]
fn rejects_slope_over_100_mhz_per_us_and_adc_rate_outside_range() {
    let m = violations_after(
        "profileCfg",
        "profileCfg 0 76 7 6 35 0 0 110 1 256 13000 0 0 30",
        Firmware::StudioCli,
    );
    assert!(m.contains("slope 110 MHz/µs"), "{m}");
    assert!(m.contains("ADC rate 13000 ksps"), "{m}");
    assert!(m.contains("IF bandwidth 11.70 MHz"), "{m}");
}

#[test]
fn rejects_adc_window_past_the_ramp_end() {
    let m = violations_after(
        "profileCfg",
        "profileCfg 0 77 7 6 40 0 0 60.012 1 256 4400 0 0 30",
        Firmware::StudioCli,
    );
    assert!(m.contains("ADC window") && m.contains("after the ramp ends at 40 µs"), "{m}");
}

#[test]
fn rejects_chirp_with_unknown_profile_and_tx_not_enabled() {
    let m = violations_after("chirpCfg 2 2", "chirpCfg 2 2 1 0 0 0 0 2", Firmware::StudioCli);
    assert!(m.contains("refers to profile 1"), "{m}");
    let cfg = replace_line(&radartrack_cfg(), "channelCfg", "channelCfg 15 5 0");
    let m = messages(&validate(&cfg, Firmware::StudioCli));
    assert!(m.contains("TX mask 2 uses a TX that channelCfg's TX mask 5 does not enable"), "{m}");
}

#[test]
fn rejects_chirp_outside_chirp_ram_and_frame_chirp_without_chirp_cfg() {
    let m = violations_after("chirpCfg 2 2", "chirpCfg 2 512 0 0 0 0 0 2", Firmware::StudioCli);
    assert!(m.contains("outside chirp RAM"), "{m}");
    let m = violations_after("frameCfg", "frameCfg 0 3 182 0 100 1 0", Firmware::StudioCli);
    assert!(m.contains("chirp 3 is in the frame but no chirpCfg defines it"), "{m}");
}

#[test]
fn rejects_loops_and_frames_out_of_range() {
    let m = violations_after("frameCfg", "frameCfg 0 2 256 70000 1000 1 0", Firmware::StudioCli);
    assert!(m.contains("256 loops is outside 1..=255"), "{m}");
    assert!(m.contains("70000 frames"), "{m}");
}

#[test]
fn rejects_chirps_longer_than_the_frame_period() {
    let m = violations_after("frameCfg", "frameCfg 0 2 182 0 39 1 0", Firmware::StudioCli);
    assert!(m.contains("the chirps take 39.312 ms"), "{m}");
}

#[test]
fn rejects_chirp_whose_bytes_exceed_the_two_lane_lvds_budget() {
    let m = violations_after(
        "profileCfg",
        "profileCfg 0 77 2 6 30 0 0 30 1 1024 12000 0 0 30",
        Firmware::StudioCli,
    );
    assert!(m.contains("more than two LVDS lanes"), "{m}");
}

#[test]
fn requires_lvds_stream_cfg_for_raw_capture() {
    let cfg = replace_line(&radartrack_cfg(), "lvdsStreamCfg", "% no lvds");
    let v = validate(&cfg, Firmware::StudioCli);
    assert!(
        v.iter().any(|v| v.command == "lvdsStreamCfg" && v.line_no.is_none()),
        "{}",
        messages(&v)
    );
    let m = violations_after("lvdsStreamCfg", "lvdsStreamCfg -1 0 0 0", Firmware::StudioCli);
    assert!(m.contains("data format 0"), "{m}");
}

#[test]
fn studio_cli_refuses_lvds_header_with_error_55() {
    let m = violations_after("lvdsStreamCfg", "lvdsStreamCfg -1 1 1 1", Firmware::StudioCli);
    assert!(m.contains("Error -55"), "{m}");
}

#[test]
fn chirp_threshold_must_be_1_and_demo_needs_sample_swap_1() {
    let m = violations_after("adcbufCfg", "adcbufCfg -1 0 0 1 2", Firmware::Demo);
    assert!(m.contains("chirpThreshold 2: must be 1"), "{m}");
    assert!(m.contains("sample swap 0"), "{m}");
    let m = violations_after("adcbufCfg", "adcbufCfg -1 0 0 1 1", Firmware::StudioCli);
    assert!(!m.contains("sample swap"), "{m}");
}

#[test]
fn thousands_separates_groups_of_three() {
    assert_eq!(thousands(2_236_416), "2,236,416");
    assert_eq!(thousands(999), "999");
    assert_eq!(thousands(1000), "1,000");
}
