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
use radar_hal::{
    AdcFrame, Error, FrameLayout, FrameMeta, FrameSource, RadarConfig,
    sim::{Scene, SimRadar},
};

use crate::{
    args::DemoArgs,
    commands::{StopFlag, simulate::scene_by_name},
    dashboard::DashboardInfo,
    live::{self, LiveOutputs},
    session::with_running_radar,
};

/// The scene restarts (or, in the story, the next scene begins) every this many frames, so an endless
/// demo never drives out of its room.
/// The `--scene` help of `demo`: the catalogue, and what runs without the flag.
pub(crate) fn scene_help() -> String {
    format!(
        "{}\nWithout --scene: the story, crawl, stopgo and walk in turn, each announced, showing where \
         each method wins.",
        crate::commands::simulate::scene_help()
    )
}

pub(crate) const SCENE_LOOP_FRAMES: u64 = 80;

/// The scenes `demo` cycles through without `--scene`, each where one method shows what it can do,
/// with what the viewer should look for.
pub(crate) const STORY: &[(&str, &str)] = &[
    (
        "crawl",
        "a crawl from 5 to 40 mm/s, below one Doppler bin: the phase method follows it within a fraction of a mm/s, Doppler is off by several %",
    ),
    (
        "stopgo",
        "0.5 m/s, a full stop of 1.5 s, then on again: both see the stop; phase holds zero and starts again without a bin's jitter",
    ),
    (
        "walk",
        "hand-held walking, 0.2 to 1.5 m/s, two people nearby: fast and changing speed, moving people rejected by both methods",
    ),
];

/// A simulated radar that plays its scenes one after the other, `period` frames each, round and
/// round, with ever-increasing frame indices.
///
/// It stands in for a radar that costs the host nothing, so it yields the CPU to everything else: the
/// thread that reads its first frame (the DCA1000 emulator's data thread, which also paces the
/// packets) drops to [`SIMULATED_HARDWARE_NICE`], and the threads that synthesise each frame, started
/// from it, inherit that. Otherwise the next frame's synthesis (12–16 ms of CPU on two threads) and the
/// emulator's packet pacing compete with the capture engine and the pipeline whenever a busy machine
/// has delayed an estimate (issue 15). `run` on hardware has no such threads.
pub(crate) struct LoopingSim {
    sims: Vec<SimRadar>,
    period: u64,
    next: u64,
    /// The thread whose priority was lowered last (a new recording reads on a new thread).
    lowered: Option<std::thread::ThreadId>,
}

/// The nice value of the demo's simulated hardware (0 is normal, 19 the lowest priority).
pub(crate) const SIMULATED_HARDWARE_NICE: i32 = 10;

impl LoopingSim {
    pub(crate) fn new(sims: Vec<SimRadar>, period: u64) -> Self {
        Self { sims, period: period.max(1), next: 0, lowered: None }
    }
}

/// Lowers the calling thread's priority to `nice` unless it is that low already (threads it starts
/// afterwards inherit it); a no-op where that is not supported.
fn lower_this_threads_priority(nice: i32) {
    // On Linux each thread has its own nice value, and `setpriority(PRIO_PROCESS, 0, …)` reads and
    // sets the calling thread's only (setpriority(2), "BUGS"). Raising one's nice needs no privilege.
    #[cfg(target_os = "linux")]
    {
        use rustix::process::{getpriority_process, setpriority_process};
        let lowered = getpriority_process(None)
            .and_then(|now| if now < nice { setpriority_process(None, nice) } else { Ok(()) });
        if let Err(error) = lowered {
            tracing::debug!(%error, "cannot lower the simulated radar's priority");
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = nice;
}

/// Which of `n` scenes, and which frame of it, global frame `frame` is.
fn slot(frame: u64, period: u64, n: usize) -> (usize, u64) {
    let period = period.max(1);
    let scene = usize::try_from((frame / period) % (n.max(1) as u64)).unwrap_or(0);
    (scene, frame % period)
}

impl FrameSource for LoopingSim {
    fn layout(&self) -> FrameLayout {
        self.sims.first().map_or_else(|| RadarConfig::radartrack().layout(), SimRadar::layout)
    }

    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error> {
        let thread = std::thread::current().id();
        if self.lowered != Some(thread) {
            self.lowered = Some(thread);
            lower_this_threads_priority(SIMULATED_HARDWARE_NICE);
        }
        let (scene, local) = slot(self.next, self.period, self.sims.len());
        let Some(sim) = self.sims.get_mut(scene) else { return Err(Error::end_of_stream()) };
        if frame.layout() != sim.layout() {
            frame.reshape(sim.layout());
        }
        sim.synthesize(local, frame);
        let meta = FrameMeta {
            index: self.next,
            timestamp_s: self.next as f64 * sim.config().frame_period_s,
            zero_filled: Vec::new(),
        };
        self.next += 1;
        Ok(meta)
    }
}

/// Ground truth of a looping demo for any frame index, and which scene it is in.
pub(crate) struct LoopingTruth {
    /// Each scene's name, what to look for, and its simulated radar.
    pub(crate) scenes: Vec<(String, String, SimRadar)>,
    pub(crate) period: u64,
    /// The scene last announced, plus one (0: none yet).
    announced: std::sync::atomic::AtomicUsize,
}

impl LoopingTruth {
    pub(crate) fn new(scenes: Vec<(String, String, SimRadar)>, period: u64) -> Self {
        Self { scenes, period, announced: std::sync::atomic::AtomicUsize::new(0) }
    }

    fn at(&self, frame: u64) -> Option<(&(String, String, SimRadar), u64)> {
        let (scene, local) = slot(frame, self.period, self.scenes.len());
        self.scenes.get(scene).map(|s| (s, local))
    }

    pub(crate) fn speed_mps(&self, frame: u64) -> f64 {
        self.at(frame).map_or(f64::NAN, |((_, _, sim), local)| sim.truth(local).speed_mps)
    }

    /// The scene's name and what to look for in it.
    pub(crate) fn scene(&self, frame: u64) -> Option<(&str, &str)> {
        self.at(frame).map(|((name, note, _), _)| (name.as_str(), note.as_str()))
    }

    /// Announces the scene on standard error when `frame` begins a new one.
    pub(crate) fn observe(&self, frame: u64) {
        use std::sync::atomic::Ordering;
        let (scene, _) = slot(frame, self.period, self.scenes.len());
        if self.announced.swap(scene + 1, Ordering::Relaxed) != scene + 1
            && let Some((name, note, _)) = self.scenes.get(scene)
        {
            announce_scene(frame, name, note);
        }
    }
}

#[expect(clippy::print_stderr, reason = "the story is told to the person at the terminal")]
fn announce_scene(frame: u64, name: &str, note: &str) {
    eprintln!("radartrack: frame {frame}: scene {name}: {note}");
}

/// The scenes of the run: `--scene NAME` alone (looped), or the story.
fn scenes_of(args: &DemoArgs) -> anyhow::Result<Vec<(String, String, Scene)>> {
    match &args.scene {
        Some(name) => {
            let scene = scene_by_name(name)?;
            let note = radar_hal::sim::BUILTIN_SCENES
                .iter()
                .find(|(n, _)| n == name)
                .map_or_else(String::new, |(_, d)| (*d).to_owned());
            Ok(vec![(name.clone(), note, scene)])
        }
        None => STORY
            .iter()
            .map(|(name, note)| Ok(((*name).to_owned(), (*note).to_owned(), scene_by_name(name)?)))
            .collect(),
    }
}

pub(crate) fn run(args: &DemoArgs) -> anyhow::Result<Option<u8>> {
    let scenes = scenes_of(args)?;
    let plan = live::plan_estimates(&args.output)?;
    let config = RadarConfig::radartrack();
    let stop = StopFlag::install()?;
    let names: Vec<&str> = scenes.iter().map(|(n, _, _)| n.as_str()).collect();
    let info = DashboardInfo {
        title: "radartrack demo".into(),
        source: if names.len() == 1 {
            format!("simulated radar, scene {}", names[0])
        } else {
            format!("simulated radar, scenes {} in turn", names.join(" → "))
        },
        truth_available: true,
    };
    let dashboard = live::start_dashboard(&args.dashboard, info)?;
    let writer = live::open_estimates(plan.as_ref())?;
    let ros2 = crate::ros2::Ros2Out::start(&args.ros2, "simulated IWR1843 + DCA1000 emulator")?;
    let mut truth_scenes = Vec::new();
    let mut sims = Vec::new();
    for (name, note, scene) in scenes {
        truth_scenes.push((name, note, SimRadar::new(config.clone(), scene.clone(), args.seed)?));
        sims.push(SimRadar::new(config.clone(), scene, args.seed)?);
    }
    let truth = LoopingTruth::new(truth_scenes, args.scene_frames);
    let sim = LoopingSim::new(sims, args.scene_frames);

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
            .with_origin(StreamOrigin::AfterReset)
            // The emulator's data socket binds 127.0.0.1: nothing else is taken as data.
            .from_card(std::net::Ipv4Addr::LOCALHOST.into()),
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
        readout: crate::readout::Readout::on_terminal(),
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
        "radartrack: {} frames ({} incomplete, {} dropped, {} packet gaps), phase estimates {}, Doppler estimates {}, first estimate after {:.2} s, latency median {:.1} ms, p99 {:.1} ms, max {:.1} ms ({:.1} ms after the first second)",
        stats.frames,
        stats.incomplete_frames,
        stats.frames_dropped,
        stats.packet_gaps,
        stats.phase_estimates,
        stats.doppler_estimates,
        stats.first_estimate_s,
        stats.median_latency_ms,
        stats.p99_latency_ms,
        stats.max_latency_ms,
        stats.max_latency_after_1s_ms
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    #[test]
    fn issue_15_the_simulated_radar_runs_below_normal_priority_on_the_thread_that_reads_it() {
        use rustix::process::getpriority_process;
        let config = RadarConfig::radartrack();
        let sim = SimRadar::new(config.clone(), scene_by_name("corridor").unwrap(), 1).unwrap();
        let (before, after) = std::thread::spawn(move || {
            let before = getpriority_process(None).unwrap();
            let mut looping = LoopingSim::new(vec![sim], SCENE_LOOP_FRAMES);
            let mut frame = AdcFrame::new(config.layout());
            looping.read_frame(&mut frame).unwrap();
            (before, getpriority_process(None).unwrap())
        })
        .join()
        .unwrap();
        assert_eq!(after, before.max(SIMULATED_HARDWARE_NICE));
        // Only that thread: this one keeps its priority.
        assert_eq!(getpriority_process(None).unwrap(), before);
    }
}
