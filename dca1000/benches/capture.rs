//! Loopback capture benchmark: emulator → `DcaCapture` → consumer, every byte checked.
//!
//! Run with `cargo bench -p dca1000 --bench capture`. Environment: `DCA_BENCH_GB` (sustained volume,
//! default 2.1), `DCA_BENCH_SWEEP_GB` (volume per sweep rate, default 0.4).
//!
//! It measures, on RadarTrack-sized frames (2,236,416 bytes):
//! 1. a sweep of packet rates, reporting for each the payload rate and whether anything was lost;
//! 2. the highest lossless rate sustained over `DCA_BENCH_GB` gigabytes;
//! 3. the receive thread's CPU (from `/proc/self/task/<tid>/stat`) at about 700 Mb/s;
//! 4. the latency from a frame's assembly (its last packet processed) to the consumer at 10 frames/s.

use std::{
    net::SocketAddr,
    time::{Duration, Instant},
};

use dca1000::{
    CaptureConfig, CaptureStats, Dca1000, Dca1000Config, DcaCapture, Error, StreamOrigin,
    emulator::{Dca1000Emulator, EmulatorConfig, Pacing, PatternSource},
    wire::{FpgaConfig, PacketConfig},
};
use radar_hal::{AdcFrame, FrameLayout, FrameMeta, FrameSource, IqOrder, RadarConfig};

/// Distinct frames the source cycles through: the check is then a memcmp, not a regeneration, so the
/// consumer measures the capture path rather than the pattern generator.
const DISTINCT_FRAMES: u64 = 4;

/// `limit` frames cycling through `DISTINCT_FRAMES` pattern frames.
struct CyclingSource {
    frames: Vec<AdcFrame>,
    limit: u64,
    next: u64,
}

impl CyclingSource {
    fn new(layout: FrameLayout, limit: u64) -> Self {
        let pattern = PatternSource::new(layout, None, 3);
        let frames = (0..DISTINCT_FRAMES)
            .map(|i| {
                let mut f = AdcFrame::new(layout);
                pattern.fill(i, &mut f);
                f
            })
            .collect();
        Self { frames, limit, next: 0 }
    }
}

impl FrameSource for CyclingSource {
    fn layout(&self) -> FrameLayout {
        self.frames[0].layout()
    }
    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, radar_hal::Error> {
        if self.next >= self.limit {
            return Err(radar_hal::Error::end_of_stream());
        }
        frame
            .samples_mut()
            .copy_from_slice(self.frames[(self.next % DISTINCT_FRAMES) as usize].samples());
        self.next += 1;
        Ok(FrameMeta { index: self.next - 1, ..FrameMeta::default() })
    }
}

const PAYLOAD_BITS: f64 = 1456.0 * 8.0;

struct Run {
    frames: u64,
    received: u64,
    sent_packets: u64,
    good_frames: u64,
    bytes: u64,
    elapsed_s: f64,
    stats: CaptureStats,
    rx_cpu_s: f64,
    latencies_s: Vec<f64>,
}

impl Run {
    fn lossless(&self) -> bool {
        self.good_frames == self.frames
            && self.stats.assembler.zero_filled_bytes == 0
            && self.stats.kernel_drops == 0
    }
    fn loss_summary(&self) -> String {
        let a = &self.stats.assembler;
        format!(
            "{} frames received, sent {} packets, received {} datagrams, zero-filled {} B, late {}, kernel drops {}, queue overflow {}, rx CPU {:.0} %",
            self.received,
            self.sent_packets,
            self.stats.datagrams,
            a.zero_filled_bytes,
            a.late_packets,
            self.stats.kernel_drops,
            self.stats.frames_dropped_overflow,
            100.0 * self.rx_cpu_s / self.elapsed_s
        )
    }

    fn rate_mbps(&self) -> f64 {
        self.bytes as f64 * 8.0 / self.elapsed_s / 1e6
    }
}

/// utime + stime of the thread named `name`, in seconds.
fn thread_cpu_s(name: &str) -> Option<f64> {
    let tick_s = 0.01; // USER_HZ is 100 on Linux.
    for entry in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        let comm = std::fs::read_to_string(entry.path().join("comm")).unwrap_or_default();
        if comm.trim() == name {
            let stat = std::fs::read_to_string(entry.path().join("stat")).ok()?;
            let after = stat.rsplit_once(')')?.1;
            let fields: Vec<&str> = after.split_whitespace().collect();
            let utime: f64 = fields.get(11)?.parse().ok()?;
            let stime: f64 = fields.get(12)?.parse().ok()?;
            return Some((utime + stime) * tick_s);
        }
    }
    None
}

fn run(
    radar: &RadarConfig,
    frames: u64,
    pacing: Pacing,
    frame_period: Option<Duration>,
    check: bool,
) -> Result<Run, Error> {
    let layout = radar.layout();
    let loopback = SocketAddr::from(([127, 0, 0, 1], 0));
    let mut config = CaptureConfig::new(loopback, radar).with_origin(StreamOrigin::ByteCount(0));
    config.queue_frames = 16;
    config.read_timeout = Duration::from_secs(5);
    let mut capture = DcaCapture::open(config)?;
    let pattern = PatternSource::new(layout, None, 3);
    let expected: Vec<Vec<u8>> =
        (0..DISTINCT_FRAMES).map(|i| pattern.frame_bytes(i, IqOrder::QFirst)).collect();
    let mut emu_config = EmulatorConfig::loopback(capture.local_addr());
    emu_config.pacing = pacing;
    emu_config.frame_period = frame_period;
    let emulator =
        Dca1000Emulator::spawn(emu_config, Box::new(CyclingSource::new(layout, frames)))?;
    let mut card = Dca1000::open(Dca1000Config {
        host_ip: loopback.ip(),
        card_ip: loopback.ip(),
        host_config_port: 0,
        card_config_port: emulator.config_addr().port(),
        reset_settle: Duration::ZERO,
        ..Dca1000Config::default()
    })?;
    card.bring_up(&FpgaConfig::default(), &PacketConfig::with_delay_us(5)?)?;
    let cpu_before = thread_cpu_s("dca1000-rx").unwrap_or(0.0);
    card.record_start()?;
    let start = Instant::now();
    let mut bytes = Vec::new();
    let (mut got, mut good) = (0u64, 0u64);
    let mut latencies_s = Vec::new();
    let mut last_arrival = start;
    while got < frames {
        match capture.read_raw_frame_at(&mut bytes) {
            Ok((meta, assembled_at)) => {
                last_arrival = Instant::now();
                latencies_s.push(last_arrival.duration_since(assembled_at).as_secs_f64());
                got += 1;
                if meta.is_complete() {
                    if check {
                        good +=
                            u64::from(bytes == expected[(meta.index % DISTINCT_FRAMES) as usize]);
                    } else {
                        good += 1;
                    }
                }
            }
            Err(Error::FrameTimeout { .. }) => break,
            Err(e) => return Err(e),
        }
    }
    let elapsed_s = last_arrival.duration_since(start).as_secs_f64();
    let rx_cpu_s = thread_cpu_s("dca1000-rx").unwrap_or(0.0) - cpu_before;
    // /proc/net/udp is read while the socket is still open.
    let kernel_drops = capture.stats().kernel_drops;
    capture.stop();
    let mut stats = capture.stats();
    stats.kernel_drops = stats.kernel_drops.max(kernel_drops);
    let sent_packets = emulator.shutdown().packets_sent;
    Ok(Run {
        frames,
        received: got,
        sent_packets,
        good_frames: good,
        bytes: got * layout.frame_bytes() as u64,
        elapsed_s,
        stats,
        rx_cpu_s,
        latencies_s,
    })
}

fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(((values.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or(f64::NAN)
}

fn env_f64(name: &str, default: f64) -> f64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

#[expect(clippy::print_stdout, reason = "a benchmark binary reports on stdout")]
fn main() -> Result<(), Error> {
    let radar = RadarConfig::radartrack();
    let frame_bytes = radar.frame_bytes() as f64;
    let sustained_gb = env_f64("DCA_BENCH_GB", 2.1);
    let sweep_gb = env_f64("DCA_BENCH_SWEEP_GB", 0.4);
    let frames_for = |gb: f64| ((gb * 1e9 / frame_bytes).ceil() as u64).max(2);
    println!(
        "frame = {} bytes ({} packets); CPU threads: {}",
        radar.frame_bytes(),
        radar.frame_bytes().div_ceil(1456),
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );

    println!("\n1. rate sweep ({sweep_gb} GB each, every byte compared)");
    let mut best: Option<(f64, Duration)> = None;
    let mut near_700: Option<(f64, Duration)> = None;
    for delay_us in [5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.6, 14.0] {
        let delay = Duration::from_secs_f64(delay_us * 1e-6);
        let r = run(&radar, frames_for(sweep_gb), Pacing::PacketDelay(delay), None, true)?;
        println!(
            "  packet every {delay_us:>4.1} µs (nominal {:>5.0} Mb/s): {:>5.0} Mb/s payload, {}/{} frames byte-exact, {}",
            PAYLOAD_BITS / (delay_us * 1e-6) / 1e6,
            r.rate_mbps(),
            r.good_frames,
            r.frames,
            r.loss_summary()
        );
        if near_700.is_none_or(|(rate, _)| (r.rate_mbps() - 700.0).abs() < (rate - 700.0).abs()) {
            near_700 = Some((r.rate_mbps(), delay));
        }
        if r.lossless() && best.is_none_or(|(rate, _)| r.rate_mbps() > rate) {
            best = Some((r.rate_mbps(), delay));
        }
    }
    let r = run(&radar, frames_for(sweep_gb), Pacing::Unpaced, None, true)?;
    println!(
        "  unpaced: {:>5.0} Mb/s payload, {}/{} frames complete, {}",
        r.rate_mbps(),
        r.good_frames,
        r.frames,
        r.loss_summary()
    );

    // The best sweep rate first; if that loses data over the long run, a packet every 8 µs
    // (1.46 Gb/s nominal), then 9 µs.
    let candidates = best
        .map(|(_, d)| d)
        .into_iter()
        .chain([8.0, 9.0].map(|us| Duration::from_secs_f64(us * 1e-6)));
    println!("\n2. sustained ({sustained_gb} GB, every byte compared)");
    for delay in candidates {
        let r = run(&radar, frames_for(sustained_gb), Pacing::PacketDelay(delay), None, true)?;
        print!("  packet every {:.1} µs: ", delay.as_secs_f64() * 1e6);
        println!(
            "  {:.2} GB in {:.1} s = {:.0} Mb/s payload; {}/{} frames byte-exact; lossless: {}; {}",
            r.bytes as f64 / 1e9,
            r.elapsed_s,
            r.rate_mbps(),
            r.good_frames,
            r.frames,
            r.lossless(),
            r.loss_summary()
        );
        if r.lossless() {
            break;
        }
    }

    // The emulator's pacing falls behind on a loaded host, so the delay that gave ~700 Mb/s in the
    // sweep is used rather than the nominal 16.6 µs.
    let delay_700 = near_700.map_or(Duration::from_nanos(16_640), |(_, d)| d);
    println!(
        "\n3. receive-thread CPU at ~700 Mb/s (a packet every {:.1} µs, the sweep's closest, 0.7 GB)",
        delay_700.as_secs_f64() * 1e6
    );
    let r = run(&radar, frames_for(0.7), Pacing::PacketDelay(delay_700), None, false)?;
    println!(
        "  {:.0} Mb/s: rx thread {:.2} s CPU in {:.2} s = {:.0} % of one core; {} receive calls for {} datagrams ({:.1} per call); lossless: {}",
        r.rate_mbps(),
        r.rx_cpu_s,
        r.elapsed_s,
        100.0 * r.rx_cpu_s / r.elapsed_s,
        r.stats.receive_calls,
        r.stats.datagrams,
        r.stats.datagrams as f64 / r.stats.receive_calls.max(1) as f64,
        r.lossless()
    );

    println!(
        "\n4. latency, frame assembled → consumer, 40 frames at 10 frames/s, 5 µs packet delay"
    );
    let mut r = run(
        &radar,
        40,
        Pacing::PacketDelay(Duration::from_micros(5)),
        Some(Duration::from_millis(100)),
        true,
    )?;
    println!(
        "  median {:.0} µs, p99 {:.0} µs, max {:.0} µs (frame period 100 ms); {}/{} frames byte-exact",
        percentile(&mut r.latencies_s, 0.5) * 1e6,
        percentile(&mut r.latencies_s, 0.99) * 1e6,
        percentile(&mut r.latencies_s, 1.0) * 1e6,
        r.good_frames,
        r.frames
    );
    Ok(())
}
