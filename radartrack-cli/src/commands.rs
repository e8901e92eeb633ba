//! One module per subcommand.

pub(crate) mod simulate;

use radar_hal::RadarConfig;

/// The SDK CLI lines of `config` (placeholder until iwr1843-config renders them).
pub(crate) fn cfg_text(config: &RadarConfig) -> String {
    let _ = config;
    String::from("% radartrack: RadarTrack profile\n")
}
