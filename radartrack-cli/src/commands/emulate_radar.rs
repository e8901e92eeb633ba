//! `radartrack emulate-radar`: the radar's UART CLI played on a pseudo-terminal, so that `configure`
//! (and `capture`/`run --serial`) can be tried without hardware, as `emulate-dca` allows for the card.
//!
//! It prints one JSON line `{"ready": {"path", "firmware", "baud"}}` on standard output (and the
//! path on standard error for a person), answers like the chosen firmware until SIGINT or SIGTERM,
//! then prints `{"received": [lines…]}` and exits 0.

use std::{io::Write as _, time::Duration};

use anyhow::Context as _;
use clap::Args;
use iwr1843_config::{Firmware, emulator::CliEmulator};

use crate::{args::parse_firmware, exit::usage};

/// Arguments of `radartrack emulate-radar`.
#[derive(Debug, Args)]
pub(crate) struct EmulateRadarArgs {
    /// Firmware to answer as: studio-cli (alias raw; 921,600 baud) or demo (115,200 baud).
    #[arg(long, default_value = "studio-cli", value_name = "NAME", value_parser = parse_firmware)]
    pub(crate) firmware: Firmware,
    /// Answer `Error <CODE>` to this command (NAME=CODE, e.g. frameCfg=-52); may be repeated.
    #[arg(long, value_name = "NAME=CODE")]
    pub(crate) error_on: Vec<String>,
    /// Answer at any baud rate (by default a client at the wrong one hears noise, as on the real port).
    #[arg(long)]
    pub(crate) any_baud: bool,
}

/// How often the main thread looks at the signal flag.
const POLL: Duration = Duration::from_millis(20);

pub(crate) fn run(args: &EmulateRadarArgs) -> anyhow::Result<()> {
    let mut builder = CliEmulator::builder(args.firmware).check_baud(!args.any_baud);
    for spec in &args.error_on {
        let (name, code) = spec
            .split_once('=')
            .and_then(|(n, c)| Some((n, c.trim().parse::<i32>().ok()?)))
            .ok_or_else(|| {
                usage(format!("--error-on {spec}: expected NAME=CODE, e.g. frameCfg=-52"))
            })?;
        builder = builder.error_on(name.trim(), code);
    }
    let stop = crate::commands::StopFlag::install()?;
    let emulator = builder.build().context("cannot open a pseudo-terminal")?;
    let path = emulator.path().to_string_lossy().into_owned();
    let mut out = std::io::stdout().lock();
    serde_json::to_writer(
        &mut out,
        &serde_json::json!({
            "ready": {
                "path": path,
                "firmware": args.firmware.name(),
                "baud": args.firmware.cli_baud(),
            }
        }),
    )?;
    writeln!(out)?;
    out.flush()?;
    drop(out);
    announce(&path, args.firmware);
    while !stop.is_set() {
        std::thread::sleep(POLL);
    }
    let received = emulator.received();
    drop(emulator);
    let mut out = std::io::stdout().lock();
    serde_json::to_writer(&mut out, &serde_json::json!({ "received": received }))?;
    writeln!(out)?;
    out.flush()?;
    Ok(())
}

#[expect(clippy::print_stderr, reason = "the port's path is for the person at the terminal")]
fn announce(path: &str, firmware: Firmware) {
    eprintln!(
        "radartrack: radar CLI emulator ({} firmware, {} baud) on {path}; try: radartrack configure --serial {path} --cfg …; Ctrl-C to stop",
        firmware.name(),
        firmware.cli_baud()
    );
}
