//! Helpers shared by the integration tests.

use std::{path::PathBuf, time::Duration};

use iwr1843_config::{CfgFile, Firmware, Iwr1843, emulator::CliEmulator};

/// `shared/fixtures`, found by walking up from the crate; panics (fails the test) when absent.
pub(crate) fn fixtures_dir() -> PathBuf {
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        let candidate = dir.join("shared/fixtures");
        if candidate.is_dir() {
            return candidate;
        }
        assert!(dir.pop(), "shared/fixtures not found above {}", env!("CARGO_MANIFEST_DIR"));
    }
}

/// The real configurations under `shared/fixtures/cfg/`.
pub(crate) const FIXTURES: [&str; 3] = [
    "xwr18xx_visualizer_2tx_256.cfg",
    "xwr_raw_ros_1843_doppler_v0.cfg",
    "xwr_raw_ros_1843_range_v0.cfg",
];

/// Fixture `name`, parsed.
pub(crate) fn fixture(name: &str) -> CfgFile {
    let path = fixtures_dir().join("cfg").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    CfgFile::parse(&text).expect("fixture parses")
}

/// The RadarTrack profile as a studio_cli cfg.
pub(crate) fn radartrack_studio_cfg() -> CfgFile {
    iwr1843_config::from_radar_config(&radar_hal::RadarConfig::radartrack(), Firmware::StudioCli)
        .expect("RadarTrack renders")
}

/// Time a test waits for an answer: generous, because the build machines are heavily loaded and a
/// late answer must not fail a test; tests that expect silence shorten it with [`quick`].
pub(crate) const ANSWER_TIMEOUT: Duration = Duration::from_millis(1500);

/// Shortens `radar`'s timeouts for a test that expects no answer.
pub(crate) fn quick(radar: &mut Iwr1843) {
    radar.transport().set_timeouts(Duration::from_millis(300), Duration::from_millis(300));
}

/// Opens the emulator's port as the firmware's client would.
pub(crate) fn open(emulator: &CliEmulator, firmware: Firmware) -> Iwr1843 {
    let path = emulator.path().to_string_lossy().into_owned();
    let mut radar = Iwr1843::open_with(&path, firmware, firmware.cli_baud(), ANSWER_TIMEOUT)
        .expect("the emulator's port opens");
    radar.transport().set_timeouts(ANSWER_TIMEOUT, ANSWER_TIMEOUT);
    radar
}

/// The command lines of `cfg`, as sent.
pub(crate) fn command_lines(cfg: &CfgFile) -> Vec<String> {
    cfg.commands().map(|c| c.value.to_string()).collect()
}
