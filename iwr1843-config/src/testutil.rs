//! Fixtures and helpers shared by the unit tests.

use std::path::PathBuf;

use crate::CfgFile;

/// The real configurations under `shared/fixtures/cfg/`.
pub(crate) const FIXTURES: [&str; 3] = [
    "xwr18xx_visualizer_2tx_256.cfg",
    "xwr_raw_ros_1843_doppler_v0.cfg",
    "xwr_raw_ros_1843_range_v0.cfg",
];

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

/// The text of fixture `name`.
pub(crate) fn fixture_text(name: &str) -> String {
    let path = fixtures_dir().join("cfg").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("fixture {}: {e}", path.display()))
}

/// Fixture `name`, parsed.
pub(crate) fn fixture(name: &str) -> CfgFile {
    CfgFile::parse(&fixture_text(name)).unwrap_or_else(|e| panic!("fixture {name}: {e}"))
}

/// The RadarTrack profile's commands from `shared/fixtures/README.md`, framed as a studio_cli cfg
/// (`raw-capture-firmware.md` §1.9).
pub(crate) const RADARTRACK_CFG: &str = "sensorStop
flushCfg
dfeDataOutputMode 1
channelCfg 15 7 0
adcCfg 2 1
adcbufCfg -1 0 1 1 1
profileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 4
chirpCfg 2 2 0 0 0 0 0 2
frameCfg 0 2 182 0 100 1 0
lowPower 0 0
lvdsStreamCfg -1 0 1 0
sensorStart
";

/// [`RADARTRACK_CFG`], parsed.
pub(crate) fn radartrack_cfg() -> CfgFile {
    CfgFile::parse(RADARTRACK_CFG).expect("RadarTrack cfg parses")
}

/// `cfg` with its first line starting with `prefix` replaced by `replacement`.
pub(crate) fn replace_line(cfg: &CfgFile, prefix: &str, replacement: &str) -> CfgFile {
    let text = cfg.to_string();
    let mut done = false;
    let lines: Vec<&str> = text
        .lines()
        .map(|l| {
            if !done && l.starts_with(prefix) {
                done = true;
                replacement
            } else {
                l
            }
        })
        .collect();
    assert!(done, "no line starts with {prefix}");
    CfgFile::parse(&(lines.join("\n") + "\n")).expect("edited cfg parses")
}
