//! `radartrack cfg`: convert a `.cfg` between the firmware dialects, generate one from a profile of
//! wishes, show the built-in RadarTrack profile; and the leniency `configure`, `capture`, `run` and
//! `info` apply to a demo-dialect `.cfg` on studio_cli.

use std::{
    fs,
    io::Write as _,
    path::{Path, PathBuf},
};

use clap::{Args, Subcommand};
use iwr1843_config::{CfgFile, CliCommand, Firmware, Profile, Spanned};
use radar_hal::RadarConfig;

use crate::{args::parse_firmware, exit::usage};

/// Arguments of `radartrack cfg`.
#[derive(Debug, Args)]
pub(crate) struct CfgArgs {
    #[command(subcommand)]
    pub(crate) command: CfgCommand,
}

/// The `cfg` subcommands.
#[derive(Debug, Subcommand)]
pub(crate) enum CfgCommand {
    /// Rewrite a .cfg for a firmware: leave out the commands it does not implement (for studio-cli:
    /// the SDK demo's processing commands, which do not change the raw data), saying which.
    Convert(ConvertCfgArgs),
    /// Generate a .cfg from a profile TOML of wishes (range resolution, maximum range and speed,
    /// velocity resolution, frame rate); see iwr1843-config/profiles/ for examples.
    Generate(GenerateCfgArgs),
    /// Print a built-in profile as a .cfg: `radartrack` (the RadarTrack paper's Table I: 3 TX × 4 RX,
    /// 256 samples, 182 loops, 10 frames/s).
    Show(ShowCfgArgs),
}

/// Where a generated `.cfg` goes.
#[derive(Debug, Args)]
pub(crate) struct CfgOut {
    /// Write the .cfg here instead of standard output.
    #[arg(long, value_name = "FILE")]
    pub(crate) out: Option<PathBuf>,
    /// Overwrite --out if it exists.
    #[arg(long)]
    pub(crate) force: bool,
}

/// Arguments of `radartrack cfg convert`.
#[derive(Debug, Args)]
pub(crate) struct ConvertCfgArgs {
    /// The .cfg to convert.
    #[arg(value_name = "IN")]
    pub(crate) input: PathBuf,
    /// Target firmware: studio-cli (alias raw) or demo.
    #[arg(long, value_name = "NAME", value_parser = parse_firmware)]
    pub(crate) firmware: Firmware,
    #[command(flatten)]
    pub(crate) out: CfgOut,
}

/// Arguments of `radartrack cfg generate`.
#[derive(Debug, Args)]
pub(crate) struct GenerateCfgArgs {
    /// The profile (TOML): range_resolution_m, max_range_m, max_radial_speed_mps,
    /// velocity_resolution_mps, frame_rate_hz, and optionally firmware, tx, rx, start_freq_ghz, …
    #[arg(value_name = "PROFILE.toml")]
    pub(crate) profile: PathBuf,
    /// Firmware to generate for; default: the profile's `firmware` key (demo when absent).
    #[arg(long, value_name = "NAME", value_parser = parse_firmware)]
    pub(crate) firmware: Option<Firmware>,
    #[command(flatten)]
    pub(crate) out: CfgOut,
}

/// Arguments of `radartrack cfg show`.
#[derive(Debug, Args)]
pub(crate) struct ShowCfgArgs {
    /// The built-in profile: radartrack.
    #[arg(value_name = "NAME")]
    pub(crate) name: String,
    /// Firmware dialect: studio-cli (alias raw; the default, the only one whose memory holds the
    /// RadarTrack frame) or demo (printed with a warning naming the limits it breaks).
    #[arg(long, default_value = "studio-cli", value_name = "NAME", value_parser = parse_firmware)]
    pub(crate) firmware: Firmware,
    #[command(flatten)]
    pub(crate) out: CfgOut,
}

/// The built-in profiles `cfg show` knows.
pub(crate) const BUILTIN_PROFILES: &[&str] = &["radartrack"];

pub(crate) fn run(args: &CfgArgs) -> anyhow::Result<()> {
    match &args.command {
        CfgCommand::Convert(a) => convert(a),
        CfgCommand::Generate(a) => generate(a),
        CfgCommand::Show(a) => show(a),
    }
}

fn convert(args: &ConvertCfgArgs) -> anyhow::Result<()> {
    check_out(&args.out)?;
    let loaded = crate::commands::load_cfg(&args.input)?;
    let (kept, dropped) = loaded.cfg.for_firmware(args.firmware);
    if dropped.is_empty() {
        say(&format!(
            "{}: every command is implemented by the {} firmware; nothing dropped",
            args.input.display(),
            args.firmware.name()
        ));
    } else {
        say(&format!(
            "dropped {} command(s) the {} firmware does not implement: {}",
            dropped.len(),
            args.firmware.name(),
            list(&dropped)
        ));
    }
    warn_violations(&kept, args.firmware);
    emit(&kept.to_string(), &args.out)
}

fn generate(args: &GenerateCfgArgs) -> anyhow::Result<()> {
    check_out(&args.out)?;
    let mut profile = read_profile(&args.profile)?;
    if let Some(fw) = args.firmware {
        profile.firmware = fw;
    }
    let cfg = profile.to_cfg().map_err(|e| usage(format!("{}: {e}", args.profile.display())))?;
    emit(&cfg.to_string(), &args.out)
}

fn show(args: &ShowCfgArgs) -> anyhow::Result<()> {
    check_out(&args.out)?;
    let config = match args.name.as_str() {
        "radartrack" => RadarConfig::radartrack(),
        other => {
            return Err(usage(format!(
                "unknown built-in profile '{other}': expected {}",
                BUILTIN_PROFILES.join(", ")
            )));
        }
    };
    let cfg = iwr1843_config::from_radar_config(&config, args.firmware)
        .map_err(|e| usage(format!("cannot write the {} profile as .cfg: {e}", args.name)))?;
    let mut text = format!(
        "% The {} profile (radartrack cfg show {} --firmware {})\n",
        args.name,
        args.name,
        args.firmware.name()
    );
    text.push_str(&cfg.to_string());
    warn_violations(&cfg, args.firmware);
    emit(&text, &args.out)
}

/// Reads a profile TOML, every failure a usage error naming the file.
pub(crate) fn read_profile(path: &Path) -> anyhow::Result<Profile> {
    Profile::read(path).map_err(|e| usage(format!("{}: {e}", path.display())))
}

/// Whether `path` names a profile TOML rather than a `.cfg`.
pub(crate) fn is_profile(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml"))
}

/// The `.cfg` of the profile at `path`, in `firmware`'s dialect (default: the profile's own), without
/// checking the firmware's limits (the caller validates and reports them).
pub(crate) fn profile_cfg(
    path: &Path,
    firmware: Option<Firmware>,
) -> anyhow::Result<(CfgFile, Firmware)> {
    let profile = read_profile(path)?;
    let firmware = firmware.unwrap_or(profile.firmware);
    let config =
        profile.to_radar_config().map_err(|e| usage(format!("{}: {e}", path.display())))?;
    let cfg = iwr1843_config::from_radar_config(&config, firmware)
        .map_err(|e| usage(format!("{}: {e}", path.display())))?;
    Ok((cfg, firmware))
}

/// "line 12 cfarCfg, line 13 cfarCfg, …".
pub(crate) fn list(dropped: &[Spanned<CliCommand>]) -> String {
    dropped
        .iter()
        .map(|d| format!("line {} {}", d.line_no, d.value.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `cfg` without the commands `firmware` does not implement, with one warning naming them; with
/// `strict`, the `cfg` unchanged (the firmware check that follows then refuses it).
pub(crate) fn lenient_for(cfg: &CfgFile, firmware: Firmware, strict: bool) -> CfgFile {
    if strict {
        return cfg.clone();
    }
    let (kept, dropped) = cfg.for_firmware(firmware);
    if !dropped.is_empty() {
        tracing::warn!(
            "leaving out {} command(s) the {} firmware does not implement (they configure the SDK demo's processing, not the raw data; --strict refuses instead): {}",
            dropped.len(),
            firmware.name(),
            list(&dropped)
        );
    }
    kept
}

fn warn_violations(cfg: &CfgFile, firmware: Firmware) {
    let violations = iwr1843_config::validate(cfg, firmware);
    if let Some(first) = violations.first() {
        say(&format!(
            "warning: the result breaks {} limit(s) of the {} firmware (see radartrack info); the first: {}",
            violations.len(),
            firmware.name(),
            crate::commands::info::describe(first)
        ));
    }
}

fn check_out(out: &CfgOut) -> anyhow::Result<()> {
    if let Some(path) = &out.out {
        if path.is_dir() {
            return Err(usage(format!("--out {} is a directory, expected a file", path.display())));
        }
        if path.exists() && !out.force {
            return Err(usage(format!(
                "{} exists: refusing to overwrite it without --force",
                path.display()
            )));
        }
    }
    Ok(())
}

/// Writes `text` to `--out` (through a `.partial` file renamed when complete) or standard output.
fn emit(text: &str, out: &CfgOut) -> anyhow::Result<()> {
    match &out.out {
        Some(path) => {
            let mut partial = path.as_os_str().to_owned();
            partial.push(".partial");
            let partial = PathBuf::from(partial);
            fs::write(&partial, text)
                .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", partial.display()))?;
            fs::rename(&partial, path).map_err(|e| {
                anyhow::anyhow!("cannot rename {} to {}: {e}", partial.display(), path.display())
            })?;
            Ok(())
        }
        None => {
            let mut stdout = std::io::stdout().lock();
            stdout.write_all(text.as_bytes())?;
            stdout.flush()?;
            Ok(())
        }
    }
}

#[expect(clippy::print_stderr, reason = "what was dropped is for the person at the terminal")]
fn say(line: &str) {
    eprintln!("radartrack: {line}");
}
