//! One module per subcommand.

pub(crate) mod capture;
pub(crate) mod configure;
pub(crate) mod convert;
pub(crate) mod demo;
pub(crate) mod emulate_dca;
pub(crate) mod estimate;
pub(crate) mod info;
pub(crate) mod input;
pub(crate) mod run;
pub(crate) mod simulate;

use std::{
    fs,
    path::Path,
    sync::{Arc, atomic::AtomicBool},
};

use anyhow::Context as _;
use iwr1843_config::{CfgFile, Firmware};
use radar_hal::RadarConfig;

use crate::exit::usage;

/// A parsed `.cfg` file and the radar configuration it describes.
pub(crate) struct LoadedCfg {
    pub(crate) cfg: CfgFile,
    pub(crate) config: RadarConfig,
}

/// Reads, parses and converts the `.cfg` at `path`; every failure is a usage error naming the file.
pub(crate) fn load_cfg(path: &Path) -> anyhow::Result<LoadedCfg> {
    let bytes = std::fs::read(path)
        .map_err(|e| usage(format!("cannot read configuration {}: {e}", path.display())))?;
    let cfg =
        CfgFile::parse_bytes(&bytes).map_err(|e| usage(format!("{}: {e}", path.display())))?;
    let config = iwr1843_config::to_radar_config(&cfg)
        .map_err(|e| usage(format!("{}: {e}", path.display())))?;
    Ok(LoadedCfg { cfg, config })
}

/// The SDK CLI lines of `config` for `firmware`.
pub(crate) fn cfg_text(config: &RadarConfig, firmware: Firmware) -> anyhow::Result<String> {
    let cfg = iwr1843_config::from_radar_config(config, firmware)
        .context("cannot render the configuration as .cfg")?;
    Ok(cfg.to_string())
}

/// Creates `dir`, or accepts it when it exists and is empty.
pub(crate) fn prepare_out_dir(dir: &Path) -> anyhow::Result<()> {
    match fs::read_dir(dir) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                return Err(usage(format!("output directory is not empty: {}", dir.display())));
            }
        }
        Err(_) => fs::create_dir_all(dir)
            .map_err(|e| usage(format!("cannot create output directory {}: {e}", dir.display())))?,
    }
    let probe = dir.join(".radartrack-write-test");
    fs::write(&probe, b"")
        .map_err(|e| usage(format!("output directory is not writable: {}: {e}", dir.display())))?;
    fs::remove_file(&probe).ok();
    Ok(())
}

/// Exit code after SIGINT or SIGTERM: the shell convention 128 + SIGINT.
pub(crate) const INTERRUPTED_EXIT: u8 = 130;

/// Registers SIGINT and SIGTERM to set the returned flag.
pub(crate) fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&flag))
            .context("cannot install the signal handler")?;
    }
    Ok(flag)
}
