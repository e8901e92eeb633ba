//! One module per subcommand.

pub(crate) mod capture;
pub(crate) mod cfg;
pub(crate) mod configure;
pub(crate) mod convert;
pub(crate) mod demo;
pub(crate) mod emulate_dca;
pub(crate) mod emulate_radar;
pub(crate) mod estimate;
pub(crate) mod info;
pub(crate) mod input;
pub(crate) mod plot;
pub(crate) mod ports;
pub(crate) mod replay;
pub(crate) mod run;
pub(crate) mod simulate;

use std::{
    fs,
    path::Path,
    sync::{
        Arc,
        atomic::{AtomicUsize, Ordering},
    },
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

/// Reads, parses and converts the `.cfg` at `path` (or generates it from a profile `.toml`, in the
/// profile's firmware dialect); every failure is a usage error naming the file.
pub(crate) fn load_cfg(path: &Path) -> anyhow::Result<LoadedCfg> {
    if cfg::is_profile(path) {
        let (cfg, _) = cfg::profile_cfg(path, None)?;
        let config = iwr1843_config::to_radar_config(&cfg)
            .map_err(|e| usage(format!("{}: {e}", path.display())))?;
        return Ok(LoadedCfg { cfg, config });
    }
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

/// The files a capture directory holds (a simulated one also `truth.csv`): what `--force` may replace.
const CAPTURE_FILES: [&str; 7] = [
    "adc_data.bin",
    "frames.csv",
    "gaps.csv",
    "capture.toml",
    "capture.toml.tmp",
    "capture.cfg",
    "truth.csv",
];

/// Creates `dir`, or accepts it when it exists and is empty. With `force`, an existing capture
/// directory is emptied of its capture files first; any other file in it is still refused, so `--force`
/// never deletes what radartrack did not write.
pub(crate) fn prepare_out_dir(dir: &Path, force: bool) -> anyhow::Result<()> {
    match fs::read_dir(dir) {
        Ok(entries) => {
            let names: Vec<std::ffi::OsString> =
                entries.filter_map(Result::ok).map(|e| e.file_name()).collect();
            if !names.is_empty() && !force {
                return Err(usage(format!(
                    "output directory is not empty: {} (use --force to replace a capture in it)",
                    dir.display()
                )));
            }
            if let Some(stray) = names.iter().find(|n| !CAPTURE_FILES.iter().any(|c| n == c)) {
                return Err(usage(format!(
                    "output directory {} holds {}, which is not a capture file: refusing to replace it even with --force",
                    dir.display(),
                    stray.to_string_lossy()
                )));
            }
            for name in &names {
                fs::remove_file(dir.join(name)).map_err(|e| {
                    usage(format!("cannot replace {}: {e}", dir.join(name).display()))
                })?;
            }
        }
        Err(_) if dir.exists() => {
            return Err(usage(format!("{} exists and is not a directory", dir.display())));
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

/// Set by SIGINT or SIGTERM: remembers the signal, so the exit code can say which one stopped the run.
#[derive(Debug, Clone)]
pub(crate) struct StopFlag(Arc<AtomicUsize>);

impl StopFlag {
    /// Registers SIGINT and SIGTERM to set the flag.
    pub(crate) fn install() -> anyhow::Result<Self> {
        let flag = Self(Arc::new(AtomicUsize::new(0)));
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let Ok(number) = usize::try_from(signal) else { continue };
            signal_hook::flag::register_usize(signal, Arc::clone(&flag.0), number)
                .context("cannot install the signal handler")?;
        }
        Ok(flag)
    }

    /// Whether a signal asked to stop.
    pub(crate) fn is_set(&self) -> bool {
        self.0.load(Ordering::Relaxed) != 0
    }

    /// The exit code of a run a signal stopped, by the shell convention 128 + the signal's number: 130 after
    /// SIGINT (Ctrl-C), 143 after SIGTERM (the latest signal when both came). `None` if none came.
    pub(crate) fn exit_code(&self) -> Option<u8> {
        match self.0.load(Ordering::Relaxed) {
            0 => None,
            n => Some(u8::try_from(128 + n).unwrap_or(u8::MAX)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_flag_exits_128_plus_the_signal_that_set_it() {
        let flag = StopFlag(Arc::new(AtomicUsize::new(0)));
        assert!(!flag.is_set());
        assert_eq!(flag.exit_code(), None);
        for (signal, code) in
            [(signal_hook::consts::SIGINT, 130), (signal_hook::consts::SIGTERM, 143)]
        {
            flag.0.store(usize::try_from(signal).unwrap(), Ordering::Relaxed);
            assert!(flag.is_set());
            assert_eq!(flag.exit_code(), Some(code));
        }
    }
}
