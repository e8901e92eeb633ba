//! `radartrack info`: what a configuration gives and every limit it breaks.

use std::io::Write as _;

use iwr1843_config::{Figures, Firmware, Violation, validate};

use crate::{
    args::InfoArgs,
    commands::{LoadedCfg, cfg, load_cfg},
    exit::{UsageError, usage},
};

/// What `--json` prints: the firmware, the configuration's figures, its violations, and the notes
/// (commands the firmware does not implement, which `configure`, `capture` and `run` leave out).
#[derive(Debug, serde::Serialize)]
struct Report<'a> {
    firmware: &'static str,
    #[serde(flatten)]
    figures: Figures,
    violations: &'a [Violation],
    notes: &'a [Violation],
}

pub(crate) fn run(args: &InfoArgs) -> anyhow::Result<()> {
    let (loaded, firmware) = if cfg::is_profile(&args.cfg) {
        let (cfg, firmware) = cfg::profile_cfg(&args.cfg, args.firmware)?;
        let config = iwr1843_config::to_radar_config(&cfg)
            .map_err(|e| usage(format!("{}: {e}", args.cfg.display())))?;
        (LoadedCfg { cfg, config }, firmware)
    } else {
        (load_cfg(&args.cfg)?, args.firmware.unwrap_or(Firmware::Demo))
    };
    let (kept, dropped) = loaded.cfg.for_firmware(firmware);
    let violations = validate(&kept, firmware);
    let notes: Vec<Violation> = dropped
        .iter()
        .map(|d| Violation {
            line_no: Some(d.line_no),
            command: d.value.name(),
            message: format!(
                "not implemented by the {} firmware: configure, capture and run leave it out (--strict refuses)",
                firmware.name()
            ),
        })
        .collect();
    let f = Figures::of(&loaded.config);
    let mut out = std::io::stdout().lock();
    if args.json {
        let report = Report {
            firmware: firmware.name(),
            figures: f,
            violations: &violations,
            notes: &notes,
        };
        serde_json::to_writer_pretty(&mut out, &report)?;
        writeln!(out)?;
    } else {
        writeln!(out, "configuration      {}", args.cfg.display())?;
        writeln!(out, "firmware           {}", firmware.name())?;
        writeln!(out, "range resolution   {:.4} m", f.range_resolution_m)?;
        writeln!(out, "maximum range      {:.2} m", f.max_range_m)?;
        writeln!(
            out,
            "speed resolution   {:.4} m/s (at the sampled band centre, λ = {:.3} mm; {:.4} m/s at the start frequency)",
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
        if !notes.is_empty() {
            writeln!(out, "notes              {}", notes.len())?;
            for v in &notes {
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
            firmware.name(),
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
