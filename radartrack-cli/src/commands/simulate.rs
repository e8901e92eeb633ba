//! `radartrack simulate`: a capture directory from the simulated radar.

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

use crate::{args::SimulateArgs, exit::usage};

pub(crate) fn run(args: &SimulateArgs) -> anyhow::Result<()> {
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
    if args.frames == 0 {
        return Err(usage("--frames must be at least 1"));
    }
    let sim = SimRadar::new(config.clone(), scene, args.seed)
        .map_err(|e| usage(format!("cannot simulate this configuration: {e}")))?;
    crate::commands::prepare_out_dir(&args.out)?;
    let mut sim = sim.with_frame_limit(args.frames);
    write_capture(&mut sim, args.seed, &config, &cfg_text, &args.out)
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
) -> anyhow::Result<()> {
    let mut info =
        CaptureInfo::for_config(config, concat!("radartrack ", env!("CARGO_PKG_VERSION")));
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
    loop {
        let meta = match sim.read_frame(&mut frame) {
            Ok(meta) => meta,
            Err(e) if e.kind() == radar_hal::ErrorKind::EndOfStream => break,
            Err(e) => return Err(e).context("simulated radar"),
        };
        radar_hal::wire::encode(frame.samples(), config.iq_order, &mut bytes)?;
        writer.write_frame(&bytes, &meta)?;
        let truth = sim.truth(meta.index);
        writeln!(
            truth_csv,
            "{},{:.6},{:.6},{:.3},{:.6},{:.6},{:.4}",
            truth.frame,
            truth.timestamp_s,
            truth.speed_mps,
            truth.heading_rad.to_degrees(),
            truth.velocity_mps[0],
            truth.velocity_mps[1],
            truth.yaw_rate_rad_per_s.to_degrees()
        )?;
    }
    truth_csv.flush().with_context(|| format!("cannot write {}", truth_path.display()))?;
    writer.finish(&SimStats { scene: sim.scene().name.clone(), seed })?;
    Ok(())
}

/// The statistics section of a simulated capture's `capture.toml`.
#[derive(serde::Serialize)]
struct SimStats {
    scene: String,
    seed: u64,
}
