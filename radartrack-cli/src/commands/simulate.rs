//! `radartrack simulate`: a capture directory from the simulated radar.

use std::{
    fs,
    io::{BufWriter, Write as _},
    path::Path,
};

use anyhow::Context as _;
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
    prepare_out_dir(&args.out)?;
    let mut sim = sim.with_frame_limit(args.frames);
    write_capture(&mut sim, &config, &cfg_text, &args.out)
}

/// The built-in scene `name`, or a usage error listing the names.
pub(crate) fn scene_by_name(name: &str) -> anyhow::Result<Scene> {
    Scene::builtin(name).ok_or_else(|| {
        let names: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
        usage(format!("unknown scene '{name}': expected one of {}", names.join(", ")))
    })
}

/// Creates `dir`, or accepts it when it exists and is empty.
pub(crate) fn prepare_out_dir(dir: &Path) -> anyhow::Result<()> {
    match fs::read_dir(dir) {
        Ok(mut entries) => {
            if entries.next().is_some() {
                return Err(usage(format!("output directory is not empty: {}", dir.display())));
            }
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

fn write_capture(
    sim: &mut SimRadar,
    config: &RadarConfig,
    cfg_text: &str,
    dir: &Path,
) -> anyhow::Result<()> {
    let create = |name: &str| -> anyhow::Result<BufWriter<fs::File>> {
        let path = dir.join(name);
        Ok(BufWriter::new(
            fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?,
        ))
    };
    fs::write(dir.join("capture.cfg"), cfg_text)
        .with_context(|| format!("cannot write {}", dir.join("capture.cfg").display()))?;
    let mut adc = create("adc_data.bin")?;
    let mut frames_csv = create("frames.csv")?;
    let mut truth_csv = create("truth.csv")?;
    writeln!(frames_csv, "index,timestamp_s,complete,zero_filled_bytes")?;
    writeln!(truth_csv, "frame,timestamp_s,speed_mps,heading_deg")?;
    let mut frame = AdcFrame::new(config.layout());
    let mut bytes = vec![0u8; config.frame_bytes()];
    let mut written = 0u64;
    loop {
        let meta = match sim.read_frame(&mut frame) {
            Ok(meta) => meta,
            Err(e) if e.kind() == radar_hal::ErrorKind::EndOfStream => break,
            Err(e) => return Err(e).context("simulated radar"),
        };
        radar_hal::wire::encode(frame.samples(), config.iq_order, &mut bytes)?;
        adc.write_all(&bytes).context("cannot write adc_data.bin")?;
        // A frame is listed only once its bytes are in the file, so a killed run leaves frames.csv true.
        adc.flush().context("cannot write adc_data.bin")?;
        writeln!(frames_csv, "{},{:.6},true,0", meta.index, meta.timestamp_s)?;
        let truth = sim.truth(meta.index);
        writeln!(
            truth_csv,
            "{},{:.6},{:.6},{:.3}",
            truth.frame,
            truth.timestamp_s,
            truth.speed_mps,
            truth.heading_rad.to_degrees()
        )?;
        written += 1;
    }
    frames_csv.flush()?;
    truth_csv.flush()?;
    let toml = format!(
        "# radartrack capture directory\ntool = \"radartrack {}\"\nsource = \"simulated radar\"\nscene = \"{}\"\nframes = {written}\nframe_bytes = {}\n",
        env!("CARGO_PKG_VERSION"),
        sim.scene().name,
        config.frame_bytes()
    );
    fs::write(dir.join("capture.toml"), toml).context("cannot write capture.toml")?;
    Ok(())
}
