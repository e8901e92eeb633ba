//! `radartrack simulate`: a capture directory from the simulated radar.
//!
//! Frames are stamped with the wall-clock time they were made (`capture.toml`'s `started_unix_s` plus
//! the frame's time in the scene), as a real capture's are, so an MCAP made from it starts today. A
//! SIGINT or SIGTERM ends the capture after the frame being written: `frames.csv`, `truth.csv` and
//! `capture.toml` then agree on the frames written, and `capture.toml` says `interrupted = true`.

use std::{
    fs,
    io::{BufWriter, Write as _},
    path::Path,
};

use anyhow::Context as _;
use dca1000::format::{CaptureInfo, CaptureWriter};
use radar_hal::{
    AdcFrame, FrameSource as _, RadarConfig,
    sim::{BUILTIN_SCENES, Scene, SimRadar},
};

use crate::{args::SimulateArgs, commands::StopFlag, exit::usage};

pub(crate) fn run(args: &SimulateArgs) -> anyhow::Result<Option<u8>> {
    let scene = scene_by_name(&args.scene)?;
    // --cfg first, then the scene's own configuration (a real capture's), then the RadarTrack profile.
    let (config, cfg_text) = match &args.cfg {
        Some(path) => {
            let loaded = crate::commands::load_cfg(path)?;
            (loaded.config, loaded.cfg.to_string())
        }
        None => {
            let config = scene.config.clone().unwrap_or_else(RadarConfig::radartrack);
            let text = crate::commands::cfg_text(&config, iwr1843_config::Firmware::StudioCli)?;
            (config, text)
        }
    };
    let sim = SimRadar::new(config.clone(), scene, args.seed)
        .map_err(|e| usage(format!("cannot simulate this configuration: {e}")))?;
    crate::commands::prepare_out_dir(&args.out, args.force)?;
    let stop = StopFlag::install()?;
    let mut sim = sim.with_frame_limit(args.frames);
    write_capture(&mut sim, args.seed, &config, &cfg_text, &args.out, &stop)?;
    if let Some(code) = stop.exit_code() {
        tracing::warn!("interrupted: {} holds the frames written so far", args.out.display());
        return Ok(Some(code));
    }
    Ok(None)
}

/// The long help of `--scene`: every named scene with its one-line description, from radar-hal's
/// catalogue.
pub(crate) fn scene_help() -> String {
    let width = Scene::catalogue().iter().map(|(name, _)| name.len()).max().unwrap_or(0);
    let mut help = String::from("Named scene of the simulated radar:\n");
    for (name, description) in Scene::catalogue() {
        help.push_str(&format!("  {name:<width$}  {description}\n"));
    }
    help.push_str(
        "Scenes with a configuration of their own (still-clutter) use it unless --cfg is given.",
    );
    help
}

/// The named scene `name`, or a usage error listing the names.
pub(crate) fn scene_by_name(name: &str) -> anyhow::Result<Scene> {
    Scene::builtin(name).ok_or_else(|| {
        let names: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
        usage(format!("unknown scene '{name}': expected one of {}", names.join(", ")))
    })
}

fn write_capture(
    sim: &mut SimRadar,
    seed: u64,
    config: &RadarConfig,
    cfg_text: &str,
    dir: &Path,
    stop: &StopFlag,
) -> anyhow::Result<()> {
    let mut info =
        CaptureInfo::for_config(config, concat!("radartrack ", env!("CARGO_PKG_VERSION")));
    let started_unix_s = info.started_unix_s;
    info.card_firmware = Some(format!("simulated radar, scene {}", sim.scene().name));
    let mut writer = CaptureWriter::create(dir, cfg_text, info)?;
    let truth_path = dir.join("truth.csv");
    let mut truth_csv = BufWriter::new(
        fs::File::create(&truth_path)
            .with_context(|| format!("cannot create {}", truth_path.display()))?,
    );
    // The first four columns are those of earlier versions; vx/vy are the radar's mean velocity over
    // the frame's chirps in the radar frame (x right, y forward), of which speed and heading are the
    // length and direction; yaw rate is the platform's mean turn rate (counter-clockwise).
    writeln!(truth_csv, "frame,timestamp_s,speed_mps,heading_deg,vx_mps,vy_mps,yaw_rate_dps")?;
    let mut frame = AdcFrame::new(config.layout());
    let mut bytes = vec![0u8; config.frame_bytes()];
    while !stop.is_set() {
        let mut meta = match sim.read_frame(&mut frame) {
            Ok(meta) => meta,
            Err(e) if e.kind() == radar_hal::ErrorKind::EndOfStream => break,
            Err(e) => return Err(e).context("simulated radar"),
        };
        radar_hal::wire::encode(frame.samples(), config.iq_order, &mut bytes)?;
        meta.timestamp_s += started_unix_s;
        writer.write_frame(&bytes, &meta)?;
        let truth = sim.truth(meta.index);
        writeln!(
            truth_csv,
            "{},{:.6},{:.6},{:.3},{:.6},{:.6},{:.4}",
            truth.frame,
            truth.timestamp_s + started_unix_s,
            truth.speed_mps,
            truth.heading_rad.to_degrees(),
            truth.velocity_mps[0],
            truth.velocity_mps[1],
            truth.yaw_rate_rad_per_s.to_degrees()
        )?;
    }
    truth_csv.flush().with_context(|| format!("cannot write {}", truth_path.display()))?;
    let frames_written = writer.frames_written();
    let stats = SimStats {
        scene: sim.scene().name.clone(),
        seed,
        frames_written,
        interrupted: stop.is_set(),
    };
    writer.finish(&stats)?;
    Ok(())
}

/// The statistics section of a simulated capture's `capture.toml`.
#[derive(serde::Serialize)]
struct SimStats {
    scene: String,
    seed: u64,
    frames_written: u64,
    interrupted: bool,
}
