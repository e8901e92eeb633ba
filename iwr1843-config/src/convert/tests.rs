//! Conversion tests: fixture figures against `shared/fixtures/README.md`, and round trips.

use radar_hal::{IqOrder, RadarConfig};

use super::*;
use crate::{
    testutil::{FIXTURES, fixture, radartrack_cfg, replace_line},
    validate,
};

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn fixtures_derive_the_figures_of_the_fixtures_readme() {
    // (file, TX order, samples, rate Hz, slope Hz/s, idle s, loops, period s)
    let expected = [
        ("xwr18xx_visualizer_2tx_256.cfg", vec![0, 2], 256, 5.209e6, 70e12, 429e-6, 16, 0.1),
        ("xwr_raw_ros_1843_doppler_v0.cfg", vec![0, 2], 128, 4.0e6, 100e12, 360e-6, 20, 0.033),
        ("xwr_raw_ros_1843_range_v0.cfg", vec![0, 2, 1], 112, 2.091e6, 65e12, 60e-6, 20, 0.033),
    ];
    for (name, tx, samples, rate, slope, idle, loops, period) in expected {
        let c = to_radar_config(&fixture(name)).unwrap();
        assert_eq!(c.tx_of_slot, tx, "{name}");
        assert_eq!(c.rx_channels, [0, 1, 2, 3], "{name}");
        assert_eq!((c.samples_per_chirp, c.loops_per_frame), (samples, loops), "{name}");
        assert!(
            close(c.sample_rate_hz, rate, 1e-12) && close(c.slope_hz_per_s, slope, 1e-12),
            "{name}"
        );
        assert!(
            close(c.idle_time_s, idle, 1e-12) && close(c.frame_period_s, period, 1e-12),
            "{name}"
        );
        assert_eq!(c.iq_order, IqOrder::QFirst, "{name}");
        c.check().unwrap();
    }
}

#[test]
fn radartrack_commands_derive_the_readme_figures() {
    let c = to_radar_config(&radartrack_cfg()).unwrap();
    assert!(close(c.range_resolution_m(), 0.0429, 0.002), "{}", c.range_resolution_m());
    assert!(close(c.max_range_m(), 10.99, 0.001), "{}", c.max_range_m());
    assert!(close(c.chirp_period_s(), 72e-6, 1e-9) && close(c.loop_period_s(), 216e-6, 1e-9));
    assert!(close(c.nominal_velocity_resolution_mps(), 0.0496, 0.002));
    assert!(close(c.nominal_max_radial_velocity_mps(), 4.5, 0.002));
    assert_eq!((c.chirps_per_frame(), c.frame_bytes()), (546, 2_236_416));
    assert_eq!(c.frame_bytes().div_ceil(1456), 1536);
    assert!(close(c.data_rate_bps() / 8.0, 22.4e6, 0.002));
}

#[test]
fn radartrack_commands_match_the_hal_profile() {
    let c = to_radar_config(&radartrack_cfg()).unwrap();
    let r = RadarConfig::radartrack();
    assert_eq!(
        (&c.tx_of_slot, &c.rx_channels, c.samples_per_chirp, c.loops_per_frame),
        (&r.tx_of_slot, &r.rx_channels, 256, 182)
    );
    for (a, b) in [
        (c.start_freq_hz, r.start_freq_hz),
        (c.slope_hz_per_s, r.slope_hz_per_s),
        (c.ramp_end_time_s, r.ramp_end_time_s),
    ] {
        assert!(close(a, b, 1e-12), "{a} vs {b}");
    }
}

#[test]
fn tx_order_comes_from_the_chirp_lines_in_frame_order() {
    let cfg = replace_line(&radartrack_cfg(), "chirpCfg 0 0", "chirpCfg 0 0 0 0 0 0 0 2");
    let cfg = replace_line(&cfg, "chirpCfg 2 2", "chirpCfg 2 2 0 0 0 0 0 1");
    assert_eq!(to_radar_config(&cfg).unwrap().tx_of_slot, [1, 2, 0]);
    let cfg = replace_line(&radartrack_cfg(), "frameCfg", "frameCfg 1 2 182 0 100 1 0");
    assert_eq!(to_radar_config(&cfg).unwrap().tx_of_slot, [2, 1]);
}

#[test]
fn rx_channels_come_from_the_channel_mask_and_iq_order_from_the_swap() {
    let cfg = replace_line(&radartrack_cfg(), "channelCfg", "channelCfg 5 7 0");
    let cfg = replace_line(&cfg, "adcbufCfg", "adcbufCfg -1 0 0 1 1");
    let c = to_radar_config(&cfg).unwrap();
    assert_eq!(c.rx_channels, [0, 2]);
    assert_eq!(c.iq_order, IqOrder::IFirst);
}

#[test]
fn refuses_chirps_with_two_tx_or_different_profiles() {
    let cfg = replace_line(&radartrack_cfg(), "chirpCfg 1 1", "chirpCfg 1 1 0 0 0 0 0 6");
    let err = to_radar_config(&cfg).unwrap_err();
    assert!(matches!(err, ConvertError::Unsupported { line_no: 9, .. }), "{err}");
    let cfg = replace_line(&radartrack_cfg(), "frameCfg", "% none");
    assert_eq!(to_radar_config(&cfg).unwrap_err(), ConvertError::Missing { command: "frameCfg" });
}

#[test]
fn fixture_to_config_to_cfg_to_config_is_identity_for_both_firmwares() {
    for name in FIXTURES.iter().copied().chain(std::iter::once("radartrack")) {
        let cfg = if name == "radartrack" { radartrack_cfg() } else { fixture(name) };
        let config = to_radar_config(&cfg).unwrap();
        for firmware in Firmware::ALL {
            let rendered = from_radar_config(&config, firmware).unwrap();
            let reparsed = CfgFile::parse(&rendered.to_string()).unwrap();
            assert_eq!(to_radar_config(&reparsed).unwrap(), config, "{name} via {firmware}");
        }
    }
}

#[test]
fn rendered_fixtures_validate_for_the_demo_and_radartrack_for_studio_cli() {
    for name in FIXTURES {
        let config = to_radar_config(&fixture(name)).unwrap();
        let v = validate(&from_radar_config(&config, Firmware::Demo).unwrap(), Firmware::Demo);
        assert!(v.is_empty(), "{name}: {v:?}");
    }
    let rendered = from_radar_config(&RadarConfig::radartrack(), Firmware::StudioCli).unwrap();
    assert!(validate(&rendered, Firmware::StudioCli).is_empty());
}

#[test]
fn studio_cli_rendering_is_the_section_1_9_subset() {
    let text =
        from_radar_config(&RadarConfig::radartrack(), Firmware::StudioCli).unwrap().to_string();
    let names: Vec<&str> = text.lines().map(|l| l.split(' ').next().unwrap_or_default()).collect();
    assert_eq!(
        names,
        [
            "sensorStop",
            "flushCfg",
            "dfeDataOutputMode",
            "channelCfg",
            "adcCfg",
            "adcbufCfg",
            "profileCfg",
            "chirpCfg",
            "chirpCfg",
            "chirpCfg",
            "frameCfg",
            "lowPower",
            "lvdsStreamCfg",
            "sensorStart"
        ]
    );
    assert!(
        text.contains("chirpCfg 1 1 0 0 0 0 0 4\n")
            && text.contains("frameCfg 0 2 182 0 100 1 0\n"),
        "{text}"
    );
}

#[test]
fn refuses_a_sample_rate_that_is_not_whole_ksps_and_tx_beyond_three() {
    let mut c = RadarConfig::radartrack();
    c.sample_rate_hz = 4.4005e6;
    assert!(matches!(
        from_radar_config(&c, Firmware::Demo),
        Err(ConvertError::NotRepresentable { field: "sample_rate_hz", .. })
    ));
    let mut c = RadarConfig::radartrack();
    c.tx_of_slot = vec![0, 3];
    assert!(matches!(
        from_radar_config(&c, Firmware::Demo),
        Err(ConvertError::NotRepresentable { field: "tx_of_slot", .. })
    ));
}
