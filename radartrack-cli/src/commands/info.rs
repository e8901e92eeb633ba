//! `radartrack info`: what a configuration gives and every limit it breaks.

use std::io::Write as _;

use iwr1843_config::{Firmware, Violation, validate};
use radar_hal::RadarConfig;

use crate::{args::InfoArgs, commands::load_cfg, exit::UsageError};

/// The derived figures, with the JSON keys `--json` promises.
#[derive(Debug, serde::Serialize)]
struct Figures<'a> {
    firmware: &'static str,
    range_resolution_m: f64,
    max_range_m: f64,
    velocity_resolution_mps: f64,
    max_velocity_mps: f64,
    nominal_velocity_resolution_mps: f64,
    nominal_max_velocity_mps: f64,
    wavelength_m: f64,
    chirp_period_s: f64,
    loop_period_s: f64,
    frame_period_s: f64,
    chirps_per_frame: usize,
    frame_bytes: usize,
    data_rate_bps: f64,
    violations: &'a [Violation],
}

fn figures<'a>(
    config: &RadarConfig,
    firmware: Firmware,
    violations: &'a [Violation],
) -> Figures<'a> {
    Figures {
        firmware: firmware.name(),
        range_resolution_m: config.range_resolution_m(),
        max_range_m: config.max_range_m(),
        velocity_resolution_mps: config.velocity_resolution_mps(),
        max_velocity_mps: config.max_radial_velocity_mps(),
        nominal_velocity_resolution_mps: config.nominal_velocity_resolution_mps(),
        nominal_max_velocity_mps: config.nominal_max_radial_velocity_mps(),
        wavelength_m: config.wavelength_m(),
        chirp_period_s: config.chirp_period_s(),
        loop_period_s: config.loop_period_s(),
        frame_period_s: config.frame_period_s,
        chirps_per_frame: config.chirps_per_frame(),
        frame_bytes: config.frame_bytes(),
        data_rate_bps: config.data_rate_bps(),
        violations,
    }
}

pub(crate) fn run(args: &InfoArgs) -> anyhow::Result<()> {
    let loaded = load_cfg(&args.cfg)?;
    let violations = validate(&loaded.cfg, args.firmware);
    let f = figures(&loaded.config, args.firmware, &violations);
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &f)?;
        writeln!(out)?;
    } else {
        writeln!(out, "configuration      {}", args.cfg.display())?;
        writeln!(out, "firmware           {}", f.firmware)?;
        writeln!(out, "range resolution   {:.4} m", f.range_resolution_m)?;
        writeln!(out, "maximum range      {:.2} m", f.max_range_m)?;
        writeln!(
            out,
            "velocity resolution {:.4} m/s (at the sampled band centre, λ = {:.3} mm; {:.4} m/s at the start frequency)",
            f.velocity_resolution_mps,
            f.wavelength_m * 1e3,
            f.nominal_velocity_resolution_mps
        )?;
        writeln!(
            out,
            "max radial speed   ±{:.3} m/s ({:.3} m/s nominal)",
            f.max_velocity_mps, f.nominal_max_velocity_mps
        )?;
        writeln!(out, "chirp period       {:.3} µs", f.chirp_period_s * 1e6)?;
        writeln!(out, "loop period        {:.3} µs", f.loop_period_s * 1e6)?;
        writeln!(
            out,
            "frame              {} chirps, {} bytes every {:.1} ms",
            f.chirps_per_frame,
            f.frame_bytes,
            f.frame_period_s * 1e3
        )?;
        writeln!(out, "data rate          {:.2} Mb/s", f.data_rate_bps / 1e6)?;
        if violations.is_empty() {
            writeln!(out, "violations         none")?;
        } else {
            writeln!(out, "violations         {}", violations.len())?;
            for v in &violations {
                let line = v.line_no.map_or_else(|| "-".to_owned(), |l| l.to_string());
                writeln!(out, "  line {line:>3}  {}: {}", v.command, v.message)?;
            }
        }
    }
    out.flush()?;
    drop(out);
    if violations.is_empty() {
        Ok(())
    } else {
        Err(anyhow::Error::new(UsageError(format!(
            "{} is not valid for the {} firmware: {} violation(s), the first: {}",
            args.cfg.display(),
            args.firmware.name(),
            violations.len(),
            describe(&violations[0])
        ))))
    }
}

/// "line 8 frameCfg: …" or "frameCfg: …" for a missing command.
pub(crate) fn describe(v: &Violation) -> String {
    match v.line_no {
        Some(line) => format!("line {line} {}: {}", v.command, v.message),
        None => format!("{}: {}", v.command, v.message),
    }
}
