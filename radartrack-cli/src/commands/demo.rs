//! `radartrack demo`: the whole live pipeline on the simulated radar, through the same code that drives the
//! hardware: the radar is configured over a pseudo-terminal by the real UART transport (talking to the
//! radar CLI emulator), and frames arrive over loopback UDP from the DCA1000 emulator into the real
//! capture engine.

use std::{net::SocketAddr, time::Duration};

use anyhow::Context as _;
use dca1000::{
    CaptureConfig, Dca1000, Dca1000Config, Dca1000Emulator, DcaCapture, StreamOrigin,
    emulator::EmulatorConfig,
    wire::{FpgaConfig, PacketConfig},
};
use iwr1843_config::{Firmware, Iwr1843, emulator::CliEmulator};
use radar_hal::{AdcFrame, Error, FrameLayout, FrameMeta, FrameSource, RadarConfig, sim::SimRadar};

use crate::{
    args::DemoArgs,
    commands::{StopFlag, simulate::scene_by_name},
    dashboard::DashboardInfo,
    live::{self, LiveOutputs},
    session::with_running_radar,
};

/// The scene restarts every this many frames, so an endless demo never drives out of its room.
pub(crate) const SCENE_LOOP_FRAMES: u64 = 80;

/// A simulated radar that replays its scene every `period` frames with ever-increasing frame indices.
pub(crate) struct LoopingSim {
    sim: SimRadar,
    period: u64,
    next: u64,
}

impl LoopingSim {
    pub(crate) fn new(sim: SimRadar, period: u64) -> Self {
        Self { sim, period, next: 0 }
    }
}

impl FrameSource for LoopingSim {
    fn layout(&self) -> FrameLayout {
        self.sim.layout()
    }

    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error> {
        let local = self.next % self.period;
        if frame.layout() != self.sim.layout() {
            frame.reshape(self.sim.layout());
        }
        self.sim.synthesize(local, frame);
        let meta = FrameMeta {
            index: self.next,
            timestamp_s: self.next as f64 * self.sim.config().frame_period_s,
            zero_filled: Vec::new(),
        };
        self.next += 1;
        Ok(meta)
    }
}

/// Ground truth of a looping demo for any frame index.
pub(crate) struct LoopingTruth {
    pub(crate) sim: SimRadar,
    pub(crate) period: u64,
}

impl LoopingTruth {
    pub(crate) fn speed_mps(&self, frame: u64) -> f64 {
        self.sim.truth(frame % self.period).speed_mps
    }
}

pub(crate) fn run(args: &DemoArgs) -> anyhow::Result<Option<u8>> {
    let scene = scene_by_name(&args.scene)?;
    let config = RadarConfig::radartrack();
    let stop = StopFlag::install()?;
    let info = DashboardInfo {
        title: "radartrack demo".into(),
        source: format!("simulated radar, scene {}", args.scene),
        truth_available: true,
    };
    let dashboard = live::start_dashboard(&args.dashboard, info)?;
    let writer = live::estimate_file(args.out.as_deref())?;
    let ros2 = crate::ros2::Ros2Out::start(&args.ros2, "simulated IWR1843 + DCA1000 emulator")?;
    let truth = LoopingTruth {
        sim: SimRadar::new(config.clone(), scene.clone(), args.seed)?,
        period: SCENE_LOOP_FRAMES,
    };
    let sim = LoopingSim::new(SimRadar::new(config.clone(), scene, args.seed)?, SCENE_LOOP_FRAMES);

    // The radar CLI emulator on a pseudo-terminal, configured by the real UART transport.
    let cli = CliEmulator::builder(Firmware::StudioCli)
        .build()
        .context("cannot open a pseudo-terminal for the radar CLI emulator")?;
    let cli_path = cli.path().to_string_lossy().into_owned();
    let mut radar = Iwr1843::open(&cli_path, Firmware::StudioCli)
        .context("cannot open the emulated radar CLI")?;

    // The DCA1000 emulator streams the simulated frames over loopback UDP into the real capture engine.
    let mut capture = DcaCapture::open(
        CaptureConfig::new(SocketAddr::from(([127, 0, 0, 1], 0)), &config)
            .with_origin(StreamOrigin::AfterReset),
    )?;
    let mut emu_config = EmulatorConfig::loopback(capture.local_addr());
    emu_config.frame_period = Some(Duration::from_secs_f64(config.frame_period_s));
    let emulator = Dca1000Emulator::spawn(emu_config, Box::new(sim))?;
    let mut card = Dca1000::open(Dca1000Config::loopback(emulator.config_addr()))?;
    let version = card.bring_up(&FpgaConfig::default(), &PacketConfig::with_delay_us(5)?)?;
    tracing::info!("capture card emulator answers as FPGA {version}");
    card.record_start()?;

    let mut outputs = LiveOutputs {
        writer,
        dashboard,
        truth: Some(truth),
        frame_limit: args.frames,
        recorder: None,
        ros2,
    };
    let result = with_running_radar(&mut radar, &config, |_| {
        live::run(&mut capture, &config, &mut outputs, &stop)
    });
    if let Err(e) = card.record_stop() {
        tracing::warn!("could not stop the capture card emulator: {e}");
    }
    if let Some(ros2) = outputs.ros2.take() {
        ros2.finish();
    }
    let stats = result?;
    if let Some(w) = outputs.writer.take() {
        w.finish()?;
    }
    drop(emulator.shutdown());
    drop(cli);
    report(&stats);
    Ok(stop.exit_code())
}

#[expect(clippy::print_stderr, reason = "the closing summary is for the person at the terminal")]
fn report(stats: &live::LiveStats) {
    eprintln!(
        "radartrack: {} frames ({} incomplete, {} dropped, {} packet gaps), phase estimates {}, Doppler estimates {}, first estimate after {:.2} s, latency median {:.1} ms, max {:.1} ms",
        stats.frames,
        stats.incomplete_frames,
        stats.frames_dropped,
        stats.packet_gaps,
        stats.phase_estimates,
        stats.doppler_estimates,
        stats.first_estimate_s,
        stats.median_latency_ms,
        stats.max_latency_ms
    );
}
