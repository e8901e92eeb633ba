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
    let (config, cfg_text) = match &args.cfg {
        Some(path) => {
            let loaded = crate::commands::load_cfg(path)?;
            (loaded.config, loaded.cfg.to_string())
        }
        None => {
            let config = RadarConfig::radartrack();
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

/// The built-in scene `name`, or a usage error listing the names.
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
    writeln!(truth_csv, "frame,timestamp_s,speed_mps,heading_deg")?;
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
            "{},{:.6},{:.6},{:.3}",
            truth.frame,
            truth.timestamp_s,
            truth.speed_mps,
            truth.heading_rad.to_degrees()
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
