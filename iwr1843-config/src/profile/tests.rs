//! Profile tests: the shipped examples and each wish that cannot be met.

use super::*;
use crate::validate;

fn shipped(name: &str) -> Profile {
    let path = format!("{}/profiles/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Profile::from_toml(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn every_shipped_profile_yields_a_cfg_valid_for_its_firmware() {
    let dir = format!("{}/profiles", env!("CARGO_MANIFEST_DIR"));
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if !name.ends_with(".toml") {
            continue;
        }
        let profile = shipped(&name);
        let cfg = profile.to_cfg().unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(validate(&cfg, profile.firmware).is_empty(), "{name}");
        let config = profile.to_radar_config().unwrap();
        assert!(config.range_resolution_m() <= profile.range_resolution_m * (1.0 + 1e-3), "{name}");
        assert!(config.max_range_m() >= profile.max_range_m * (1.0 - 1e-3), "{name}");
        assert!(config.max_radial_velocity_mps() >= profile.max_radial_speed_mps, "{name}");
        assert!(
            config.nominal_velocity_resolution_mps() <= profile.velocity_resolution_mps,
            "{name}"
        );
        seen += 1;
    }
    assert!(seen >= 4, "only {seen} profiles in {dir}");
}

#[test]
fn radartrack_toml_produces_the_radartrack_figures() {
    let c = shipped("radartrack.toml").to_radar_config().unwrap();
    assert_eq!(
        (c.samples_per_chirp, c.loops_per_frame, c.tx_of_slot.as_slice()),
        (256, 182, &[0, 2, 1][..])
    );
    assert!(close(c.range_resolution_m(), 0.0429, 0.002), "{}", c.range_resolution_m());
    assert!(close(c.max_range_m(), 10.99, 0.002), "{}", c.max_range_m());
    assert!(close(c.chirp_period_s(), 72e-6, 1e-9) && close(c.loop_period_s(), 216e-6, 1e-9));
    assert!(close(c.nominal_velocity_resolution_mps(), 0.0496, 0.002));
    assert!(close(c.nominal_max_radial_velocity_mps(), 4.5, 0.002));
    assert_eq!(c.frame_bytes(), 2_236_416);
}

#[test]
fn radartrack_wishes_on_the_demo_are_refused_with_the_l3_numbers() {
    let mut profile = shipped("radartrack.toml");
    profile.firmware = Firmware::Demo;
    let err = profile.to_cfg().unwrap_err();
    let ProfileError::Firmware { violations, .. } = &err else { panic!("{err}") };
    assert!(violations.iter().any(|v| v.message.contains("2,236,416 B")), "{err}");
}

#[test]
fn too_fine_velocity_resolution_names_the_wish_and_the_loop_count() {
    let mut profile = shipped("radartrack.toml");
    profile.velocity_resolution_mps = 0.02;
    let err = profile.to_radar_config().unwrap_err();
    assert!(
        matches!(&err, ProfileError::Unmet { wish: "velocity_resolution_mps", reason } if reason.contains("more than the 255")),
        "{err}"
    );
}

#[test]
fn too_high_speed_names_the_wish_and_the_speed_reached() {
    let mut profile = shipped("radartrack.toml");
    profile.max_radial_speed_mps = 9.0;
    let err = profile.to_radar_config().unwrap_err();
    assert!(
        matches!(&err, ProfileError::Unmet { wish: "max_radial_speed_mps", reason } if reason.contains("216.0 µs loop")),
        "{err}"
    );
}

#[test]
fn frame_rate_too_high_for_the_chirps_is_refused() {
    let mut profile = shipped("radartrack.toml");
    profile.frame_rate_hz = 30.0;
    let err = profile.to_radar_config().unwrap_err();
    assert!(matches!(&err, ProfileError::Unmet { wish: "frame_rate_hz", .. }), "{err}");
}

#[test]
fn range_too_long_for_the_adc_buffer_is_refused() {
    let mut profile = shipped("radartrack.toml");
    profile.max_range_m = 100.0;
    let err = profile.to_radar_config().unwrap_err();
    assert!(matches!(&err, ProfileError::Unmet { wish: "max_range_m", .. }), "{err}");
}

#[test]
fn rejects_unknown_keys_and_non_positive_wishes() {
    let err = Profile::from_toml("range_resolution_m = 0.04\nmax_rang_m = 10\n").unwrap_err();
    assert!(err.to_string().contains("max_rang_m"), "{err}");
    let mut profile = shipped("radartrack.toml");
    profile.frame_rate_hz = -1.0;
    assert!(matches!(
        profile.to_radar_config(),
        Err(ProfileError::Invalid { field: "frame_rate_hz", .. })
    ));
    profile.frame_rate_hz = 10.0;
    profile.tx = vec![3];
    assert!(matches!(profile.to_radar_config(), Err(ProfileError::Invalid { field: "tx", .. })));
}

#[test]
fn raw_firmware_name_and_toml_round_trip() {
    let profile = shipped("studio-cli-1tx-fast.toml");
    assert_eq!(profile.firmware, Firmware::StudioCli);
    assert_eq!(Profile::from_toml(&profile.to_toml().unwrap()).unwrap(), profile);
}
