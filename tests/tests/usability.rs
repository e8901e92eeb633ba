//! What a new user meets at the command line (issue 17): counts are ≥ 1 everywhere, addresses take host
//! names, each cause of an error is said once, the version is the workspace's, the help lists every
//! command and says each output's axes, units and time base, and a live run shows its speeds.

use std::{
    io::Read as _,
    net::{TcpListener, UdpSocket},
    os::fd::OwnedFd,
    process::Stdio,
};

use crate::{
    capture::{rig, run_args},
    util::{assert_one_line_error, radartrack, run, stderr, workspace_root},
};

#[test]
fn frame_counts_must_be_at_least_one_in_every_command() {
    // The failing cases of issue 17: `--frames -5` was "unexpected argument '-5' found", and
    // `--frames 0` was accepted by demo.
    for command in [
        vec!["simulate", "--out", "/tmp/radartrack-never"],
        vec!["demo", "--no-dashboard"],
        vec!["run", "--no-dashboard"],
        vec!["emulate-dca", "--pattern"],
    ] {
        for value in ["0", "-5"] {
            let mut args = command.clone();
            args.extend(["--frames", value]);
            let res = run(&args);
            let err = stderr(&res);
            assert_eq!(res.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains("must be ≥ 1"), "{args:?}: {err}");
            assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
        }
    }
    assert!(!std::path::Path::new("/tmp/radartrack-never").exists());
}

#[test]
fn the_dashboard_address_may_be_a_host_name() {
    // The failing case of issue 17: `--dashboard localhost:8080` was refused.
    let res = run(&["demo", "--scene", "oblique", "--frames", "2", "--dashboard", "localhost:0"]);
    let err = stderr(&res);
    assert!(res.status.success(), "{err}");
    let url = err
        .lines()
        .find_map(|l| l.strip_prefix("radartrack: dashboard at "))
        .unwrap_or_else(|| panic!("no dashboard address: {err}"));
    assert!(url.starts_with("http://127.0.0.1:") || url.starts_with("http://[::1]:"), "{url}");
    let res = run(&["demo", "--frames", "2", "--dashboard", "localhost"]);
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    assert!(stderr(&res).contains("HOST:PORT"), "{}", stderr(&res));
}

/// The error line, checked to say `cause` exactly once.
fn assert_said_once(res: &std::process::Output, code: i32, context: &str, cause: &str) {
    assert_one_line_error(res, code, context);
    let err = stderr(res);
    assert_eq!(err.matches(context).count(), 1, "'{context}' once: {err}");
    assert_eq!(err.matches(cause).count(), 1, "'{cause}' once: {err}");
}

#[test]
fn each_cause_of_an_error_is_said_once() {
    // The failing cases of issue 17, each of which said its cause twice.
    let busy = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = busy.local_addr().unwrap().to_string();
    let res = run(&["demo", "--frames", "1", "--dashboard", &addr]);
    assert_said_once(&res, 2, "cannot serve the dashboard on", "already in use");

    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("small.cfg");
    std::fs::write(&cfg, crate::capture::SMALL_CFG).unwrap();
    let res = run(&[
        "configure",
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        "/dev/radartrack-no-such-tty",
        "--firmware",
        "studio-cli",
    ]);
    assert_said_once(&res, 1, "/dev/radartrack-no-such-tty", "No such file or directory");

    let busy = UdpSocket::bind("127.0.0.2:0").unwrap();
    let port = busy.local_addr().unwrap().port().to_string();
    let res = run(&["emulate-dca", "--pattern", "--card-ip", "127.0.0.2", "--config-port", &port]);
    let err = stderr(&res);
    assert_ne!(res.status.code(), Some(0), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(err.matches("already in use").count(), 1, "{err}");
}

#[test]
fn version_is_the_workspace_version_and_help_lists_every_command() {
    let manifest: toml::Table =
        std::fs::read_to_string(workspace_root().join("Cargo.toml")).unwrap().parse().unwrap();
    let version = manifest["workspace"]["package"]["version"].as_str().unwrap();
    assert_ne!(version, "0.0.0");
    let res = run(&["--version"]);
    assert_eq!(String::from_utf8_lossy(&res.stdout).trim(), format!("radartrack {version}"));

    let res = run(&["--help"]);
    let help = String::from_utf8_lossy(&res.stdout).into_owned();
    let commands: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != "help")
        .collect();
    for expected in [
        "simulate",
        "info",
        "demo",
        "configure",
        "capture",
        "run",
        "convert",
        "estimate",
        "emulate-dca",
    ] {
        assert!(commands.contains(&expected), "{expected} in the command list: {help}");
    }
    // The description above the list no longer names a subset of the commands (it left out emulate-dca).
    let about = help.lines().next().unwrap();
    let named = commands
        .iter()
        .filter(|c| about.split(|ch: char| !ch.is_alphanumeric() && ch != '-').any(|w| w == **c))
        .count();
    assert!(named == 0 || named == commands.len(), "the description names some commands: {about}");
}

#[test]
fn the_help_of_every_command_that_writes_estimates_states_axes_units_and_time_base() {
    for command in ["estimate", "demo", "run"] {
        let res = run(&[command, "--help"]);
        let help = String::from_utf8_lossy(&res.stdout).into_owned();
        for needle in
            ["[right, forward]", "REP-103", "heading_deg", "Unix time", "m/s", "complete=false"]
        {
            assert!(help.contains(needle), "{command} --help states {needle}: {help}");
        }
    }
    let readme = std::fs::read_to_string(workspace_root().join("README.md")).unwrap();
    let section = readme
        .split("\n## ")
        .find(|s| s.starts_with("Outputs: axes, units and time base"))
        .expect("README has the outputs section");
    for needle in ["[right, forward]", "REP-103", "heading_deg", "started_unix_s"] {
        assert!(section.contains(needle), "README's outputs section states {needle}");
    }
}

/// Runs `radartrack args` with standard error (and standard output when `both`) on a new pseudo-terminal;
/// returns what the terminal showed and standard output when it was a pipe.
fn on_a_terminal(args: &[&str], both: bool) -> (String, String) {
    let pty = nix::pty::openpty(None, None).unwrap();
    let slave: OwnedFd = pty.slave;
    let stdout = if both { Stdio::from(slave.try_clone().unwrap()) } else { Stdio::piped() };
    let mut child =
        radartrack().args(args).stdout(stdout).stderr(Stdio::from(slave)).spawn().unwrap();
    let mut master = std::fs::File::from(pty.master);
    let reader = std::thread::spawn(move || {
        let mut shown = Vec::new();
        // Reading the master ends with EIO once the child (the last holder of the slave) exits.
        let mut buf = [0u8; 4096];
        while let Ok(n) = master.read(&mut buf) {
            if n == 0 {
                break;
            }
            shown.extend_from_slice(&buf[..n]);
        }
        String::from_utf8_lossy(&shown).into_owned()
    });
    let mut out = String::new();
    if let Some(mut pipe) = child.stdout.take() {
        pipe.read_to_string(&mut out).unwrap();
    }
    let status = child.wait().unwrap();
    let shown = reader.join().unwrap();
    assert!(status.success(), "{args:?}: {shown}");
    (shown, out)
}

#[test]
fn demo_shows_a_live_readout_on_a_terminal_and_speeds_on_standard_output() {
    // The failing case of issue 17: demo printed no speeds at all.
    let args = ["demo", "--scene", "oblique", "--frames", "4", "--no-dashboard"];
    let (shown, out) = on_a_terminal(&args, false);
    assert!(shown.contains('\r'), "the readout line is rewritten in place: {shown:?}");
    for needle in ["phase 0.", "Doppler 0.", "±", "frames/s"] {
        assert!(shown.contains(needle), "{needle} in the readout: {shown:?}");
    }
    assert!(out.starts_with("frame,timestamp_s,"), "CSV on standard output: {out}");
    assert_eq!(out.lines().count(), 5, "a header and 4 frames: {out}");

    // Standard output on the terminal too: the readout alone, no CSV scrolling past.
    let (shown, _) = on_a_terminal(&args, true);
    assert!(shown.contains("frames/s"), "{shown:?}");
    assert!(!shown.contains("frame,timestamp_s"), "{shown:?}");

    // On pipes: the speeds on standard output, no readout and no control characters on standard error.
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(String::from_utf8_lossy(&res.stdout).lines().count(), 5);
    let err = stderr(&res);
    assert!(!err.contains('\r') && !err.contains("frames/s"), "{err:?}");
}

#[test]
fn run_without_out_writes_its_speeds_to_standard_output() {
    // The failing case of issue 17: `run --no-dashboard` without --out printed nothing.
    let rig = rig(30, |_| {});
    let cli = iwr1843_config::emulator::CliEmulator::builder(iwr1843_config::Firmware::StudioCli)
        .build()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut args = run_args(&rig, cli.path(), &dir.path().join("raw"), &dir.path().join("x.csv"));
    // Drop --record DIR --out FILE.
    args.truncate(args.len() - 4);
    args.extend(["--frames", "5", "--no-dashboard"].map(String::from));
    let res = radartrack().args(&args).output().unwrap();
    assert!(res.status.success(), "{}", stderr(&res));
    let out = String::from_utf8_lossy(&res.stdout);
    assert!(out.starts_with("frame,timestamp_s,"), "{out}");
    assert_eq!(out.lines().count(), 6, "a header and 5 frames: {out}");
    drop(rig.emulator.shutdown());
}

#[test]
fn the_readme_shows_every_command_the_help_lists() {
    // Issue 17's "Done when": the README shows the new commands. Each command of `radartrack --help`
    // (and each `cfg` subcommand) has a line of its own in the README's "Using it" block.
    let readme = std::fs::read_to_string(workspace_root().join("README.md")).unwrap();
    let block: Vec<&str> = readme
        .split("## Using it")
        .nth(1)
        .expect("README has a \"Using it\" section")
        .split("```sh")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("with a sh block")
        .lines()
        .collect();
    let commands_of = |args: &[&str]| -> Vec<String> {
        let res = run(args);
        assert!(res.status.success(), "{}", stderr(&res));
        String::from_utf8_lossy(&res.stdout)
            .lines()
            .skip_while(|l| !l.starts_with("Commands:"))
            .skip(1)
            .take_while(|l| l.starts_with("  "))
            .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
            .filter(|name| name != "help")
            .collect()
    };
    let top = commands_of(&["--help"]);
    let cfg = commands_of(&["cfg", "--help"]);
    assert!(top.len() >= 13 && cfg.len() == 3, "{top:?} {cfg:?}");
    let wanted = top
        .iter()
        .map(|c| format!("radartrack {c} "))
        .chain(cfg.iter().map(|c| format!("radartrack cfg {c} ")));
    for line in wanted {
        assert!(
            block.iter().any(|l| format!("{l} ").starts_with(&line)),
            "README's \"Using it\" shows `{}`",
            line.trim_end()
        );
    }
    // And the plot's PNG and the replay into the dashboard.
    assert!(block.iter().any(|l| l.starts_with("radartrack plot") && l.contains(".png")));
    assert!(
        block.iter().any(|l| l.starts_with("radartrack estimate") && l.contains("--dashboard"))
    );
}
