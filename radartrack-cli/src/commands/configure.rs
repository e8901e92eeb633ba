//! `radartrack configure`: validate a .cfg, then send it to the radar over its UART.

use std::io::Write as _;

use anyhow::Context as _;
use iwr1843_config::Iwr1843;

use crate::{args::ConfigureArgs, commands::load_cfg, hardware::open_radar};

pub(crate) fn run(args: &ConfigureArgs) -> anyhow::Result<()> {
    let loaded = load_cfg(&args.cfg)?;
    let (mut radar, cfg) = match &args.serial {
        Some(port) => open_radar(port, args.firmware, &loaded.cfg, args.strict)?,
        None => {
            let fw = args.firmware.unwrap_or_default();
            let radar =
                Iwr1843::discover(fw).context("no --serial given and no radar CLI port found")?;
            let path = radar.path().to_owned();
            drop(radar);
            open_radar(&path, args.firmware, &loaded.cfg, args.strict)?
        }
    };
    let path = radar.path().to_owned();
    let mut out = std::io::stdout().lock();
    writeln!(out, "radar CLI on {path}: {} firmware", radar.firmware().name())?;
    let mut write_error = None;
    let sent = radar.send_cfg(&cfg, |cmd, answer| {
        if let Err(e) = writeln!(out, "{:>4}  {}  ->  {answer}", cmd.line_no, cmd.value) {
            write_error.get_or_insert(e);
        }
    });
    out.flush()?;
    if let Some(e) = write_error {
        return Err(e.into());
    }
    sent.with_context(|| format!("radar CLI on {path}"))?;
    radar.leave_running();
    Ok(())
}
