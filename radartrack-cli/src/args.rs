//! Command-line arguments.

use std::{net::SocketAddr, path::PathBuf};

use clap::{Args, Parser, Subcommand, ValueEnum};

pub(crate) mod help;
pub(crate) mod values;

/// Ego-speed of a robot, drone or hand-held stick from one TI IWR1843 radar: phase-based (RadarTrack)
/// beside the classic Doppler-based estimate, live or from recordings.
#[derive(Debug, Parser)]
#[command(
    name = "radartrack",
    version,
    about,
    long_about = None,
    propagate_version = true,
    after_help = "Exit codes: 0 success, 1 runtime failure, 2 usage or configuration error, \
                  130 interrupted by Ctrl-C (SIGINT), 143 stopped by SIGTERM."
)]
pub(crate) struct Cli {
    /// Log verbosity: error, warn, info, debug or trace (also RADARTRACK_LOG).
    #[arg(long, global = true, default_value = "warn", value_name = "LEVEL")]
    pub(crate) log: String,
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Write a capture directory from the simulated radar, with ground truth in truth.csv.
    Simulate(SimulateArgs),
    /// Show the figures a .cfg gives (resolutions, limits, data rate) and every limit it breaks.
    Info(InfoArgs),
    /// The live pipeline on the simulated radar, through the emulated radar CLI and capture card, with the dashboard.
    #[command(after_long_help = help::OUTPUTS)]
    Demo(DemoArgs),
    /// Validate a .cfg, then send it to the radar over its UART, printing each command's answer.
    Configure(ConfigureArgs),
    /// Bring up the DCA1000 (and the radar with --serial) and record raw frames losslessly.
    Capture(CaptureArgs),
    /// Capture, estimate and show live on the dashboard, recording the estimates (and raw frames with --record).
    #[command(after_long_help = help::OUTPUTS)]
    Run(RunArgs),
    /// Convert any supported capture format into a capture directory.
    Convert(ConvertArgs),
    /// Estimate phase-based and Doppler-based speed for every frame of a recording.
    #[command(after_long_help = help::OUTPUTS)]
    Estimate(EstimateArgs),
    /// Play the DCA1000EVM capture card on loopback UDP, streaming simulated or pattern frames.
    EmulateDca(EmulateDcaArgs),
    /// Convert a .cfg for a firmware, generate one from a profile TOML, or show the built-in RadarTrack one.
    Cfg(crate::commands::cfg::CfgArgs),
    /// List the serial ports with their USB description, and which one is the radar's CLI port.
    Ports(crate::commands::ports::PortsArgs),
    /// Play the radar's UART CLI on a pseudo-terminal (prints its path), to try configure without hardware.
    EmulateRadar(crate::commands::emulate_radar::EmulateRadarArgs),
    /// Draw an estimates file as SVG or PNG: phase and Doppler speed with σ bands (and the truth), point counts.
    Plot(crate::commands::plot::PlotArgs),
}

/// Arguments of `radartrack simulate`.
#[derive(Debug, Args)]
pub(crate) struct SimulateArgs {
    /// Named scene of the simulated radar (the list and what each holds: --help).
    #[arg(long, default_value = "corridor", value_name = "NAME", long_help = crate::commands::simulate::scene_help())]
    pub(crate) scene: String,
    /// Capture directory to create (must not exist, or be empty).
    #[arg(long, value_name = "DIR")]
    pub(crate) out: PathBuf,
    /// Number of frames to write (≥ 1).
    #[arg(long, default_value_t = 40, value_name = "N", allow_negative_numbers = true, value_parser = values::frame_count)]
    pub(crate) frames: u64,
    /// Seed of the receiver noise.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub(crate) seed: u64,
    /// Radar configuration (.cfg); default: the RadarTrack profile.
    #[arg(long, value_name = "FILE")]
    pub(crate) cfg: Option<PathBuf>,
    /// Replace the capture files in a non-empty --out directory.
    #[arg(long)]
    pub(crate) force: bool,
}

/// Output format of estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Format {
    /// Comma-separated values with a header line.
    Csv,
    /// One JSON object per line, with the covariance.
    Jsonl,
}

/// Which estimators run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Method {
    /// Phase-based (RadarTrack) only.
    Phase,
    /// Doppler-based only.
    Doppler,
    /// Both, side by side.
    Both,
}

/// Where the dashboard listens.
#[derive(Debug, Args, Clone)]
pub(crate) struct DashboardArgs {
    /// Address of the live dashboard, HOST:PORT with an IP address or a host name (use 0.0.0.0:8080 to
    /// watch from another machine).
    #[arg(long, default_value = "127.0.0.1:8080", value_name = "ADDR", value_parser = values::host_port)]
    pub(crate) dashboard: SocketAddr,
    /// Do not serve the dashboard.
    #[arg(long)]
    pub(crate) no_dashboard: bool,
}

/// Arguments of `radartrack info`.
#[derive(Debug, Args)]
pub(crate) struct InfoArgs {
    /// Radar configuration (.cfg, mmWave SDK CLI commands), or a profile (.toml) to generate one from.
    #[arg(long, value_name = "FILE")]
    pub(crate) cfg: PathBuf,
    /// Radar firmware whose limits apply: demo (SDK out-of-box demo) or studio-cli (alias raw);
    /// default: demo, or a profile's `firmware`.
    #[arg(long, value_name = "NAME", value_parser = parse_firmware)]
    pub(crate) firmware: Option<iwr1843_config::Firmware>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Parses a firmware name (`demo`, `studio-cli`, `raw`).
pub(crate) fn parse_firmware(s: &str) -> Result<iwr1843_config::Firmware, String> {
    s.parse().map_err(|e: iwr1843_config::UnknownFirmware| e.to_string())
}

/// The format of a recorded input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum InputFormat {
    /// Decide from the path: a directory is a capture directory, `.pcap`/`.pcapng` a packet capture,
    /// `adc_data_Raw_N.bin` mmWave Studio's raw file, `*_Raw_N.bin` the TI DCA1000 CLI's, anything else
    /// a plain `adc_data.bin`.
    Auto,
    /// A radartrack capture directory (`capture.cfg`, `adc_data.bin`, `frames.csv`, `capture.toml`).
    Dir,
    /// Frames back to back (mmWave Studio `adc_data.bin`, or the directory's file).
    AdcData,
    /// mmWave Studio `adc_data_Raw_N.bin` with per-packet headers.
    StudioRaw,
    /// TI DCA1000 CLI `<prefix>_Raw_N.bin` (reordered, as its default `reorderEnable 1` writes).
    TiCli,
    /// A pcap or pcapng file of DCA1000 traffic, as tcpdump records it.
    Pcap,
}

/// Arguments of `radartrack estimate`.
#[derive(Debug, Args)]
pub(crate) struct EstimateArgs {
    /// Capture directory, adc_data.bin, TI CLI raw file, Studio raw file or pcap.
    #[arg(value_name = "INPUT")]
    pub(crate) input: PathBuf,
    /// Radar configuration (.cfg); default for a capture directory: its capture.cfg. Required otherwise.
    #[arg(long, value_name = "FILE")]
    pub(crate) cfg: Option<PathBuf>,
    /// Output file: its extension decides the format (.csv, .jsonl, or .mcap for Foxglove); default:
    /// standard output.
    #[arg(long, value_name = "FILE")]
    pub(crate) out: Option<PathBuf>,
    /// Format of standard output (default csv); with --out it must agree with the file's extension.
    #[arg(long, value_enum)]
    pub(crate) format: Option<Format>,
    /// Replace an existing --out file.
    #[arg(long)]
    pub(crate) force: bool,
    /// Estimate the whole frames of a raw file whose size is not a whole number of frames (the
    /// leftover bytes are ignored); without it such a file is refused, as a sign of the wrong --cfg.
    #[arg(long)]
    pub(crate) allow_partial: bool,
    /// Accepted for compatibility and does nothing: incomplete frames are always estimated when they
    /// lost little enough (see "complete=false" below).
    #[arg(long, hide = true)]
    pub(crate) allow_incomplete: bool,
    /// Which speeds to estimate.
    #[arg(long, value_enum, default_value_t = Method::Both)]
    pub(crate) method: Method,
    /// Format of INPUT.
    #[arg(long, value_enum, default_value_t = InputFormat::Auto, value_name = "KIND")]
    pub(crate) input_format: InputFormat,
    /// UDP port of the DCA1000 data packets in a pcap.
    #[arg(long, default_value_t = 4098, value_name = "PORT")]
    pub(crate) data_port: u16,
    /// Also replay the recording into the live dashboard at this address (HOST:PORT), one frame per
    /// frame period of its configuration; the page stays up after the last frame until Ctrl-C.
    #[arg(long, value_name = "ADDR")]
    pub(crate) dashboard: Option<String>,
    /// The DCA1000's address in a pcap that holds other senders; default: the first sender of data packets.
    #[arg(long, value_name = "ADDR")]
    pub(crate) dca_ip: Option<std::net::IpAddr>,
    /// Threads that transform frames, one frame each, while another estimates them in order (the
    /// estimates are the same whatever the number); 1 runs everything on one thread, as a replay at
    /// the recording's pace (--dashboard, --ros2) always does. Default: the cores available, at most
    /// 3 (each more holds one more frame, about 7 MB for the RadarTrack profile); at most 16.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=16))]
    pub(crate) threads: Option<u64>,
    #[command(flatten)]
    pub(crate) ros2: crate::ros2::Ros2Args,
}

/// Arguments of `radartrack demo`.
#[derive(Debug, Args)]
pub(crate) struct DemoArgs {
    /// Named scene of the simulated radar (the list and what each holds: --help); default: the
    /// story, crawl, stopgo and walk in turn, each announced, showing where each method wins.
    #[arg(long, value_name = "NAME", long_help = crate::commands::demo::scene_help())]
    pub(crate) scene: Option<String>,
    /// Frames of each scene before it restarts or the story moves on (≥ 1; 80: 8 s).
    #[arg(long, default_value_t = crate::commands::demo::SCENE_LOOP_FRAMES, value_name = "N",
          allow_negative_numbers = true, value_parser = values::frame_count)]
    pub(crate) scene_frames: u64,
    /// Stop after N frames (≥ 1, 10 per second); default: run until Ctrl-C.
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = values::frame_count)]
    pub(crate) frames: Option<u64>,
    /// Seed of the receiver noise.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub(crate) seed: u64,
    #[command(flatten)]
    pub(crate) output: LiveOutputArgs,
    #[command(flatten)]
    pub(crate) dashboard: DashboardArgs,
    #[command(flatten)]
    pub(crate) ros2: crate::ros2::Ros2Args,
}

/// Where the estimates of a live run go, shared by `demo` and `run`.
#[derive(Debug, Args, Clone)]
pub(crate) struct LiveOutputArgs {
    /// Write the estimates to this file, flushed every frame: its extension decides the format (.csv,
    /// .jsonl, or .mcap, which is complete once the run ends). Without it the estimates go to standard
    /// output when that is not a terminal; a terminal gets a live one-line readout on standard error.
    #[arg(long, value_name = "FILE")]
    pub(crate) out: Option<PathBuf>,
    /// Format of standard output (default csv); with --out it must agree with the file's extension.
    #[arg(long, value_enum)]
    pub(crate) format: Option<Format>,
    /// Replace an existing --out file (and the capture files of a --record directory).
    #[arg(long)]
    pub(crate) force: bool,
}

/// The capture card and radar connection, shared by `capture` and `run`.
#[derive(Debug, Args, Clone)]
pub(crate) struct HardwareArgs {
    /// Radar configuration (.cfg) to send and record; default: the RadarTrack profile (studio_cli lines).
    #[arg(long, value_name = "FILE")]
    pub(crate) cfg: Option<PathBuf>,
    /// The radar's CLI serial port (e.g. /dev/ttyACM0); without it, data from a radar started elsewhere is recorded.
    #[arg(long, value_name = "PORT")]
    pub(crate) serial: Option<String>,
    /// Radar firmware: demo or studio-cli (alias raw); default: detected from the port's baud rate and answers.
    #[arg(long, value_name = "NAME", value_parser = parse_firmware)]
    pub(crate) firmware: Option<iwr1843_config::Firmware>,
    /// Refuse a .cfg with commands the firmware does not implement, instead of leaving them out.
    #[arg(long)]
    pub(crate) strict: bool,
    /// The DCA1000's IP address.
    #[arg(long, default_value = "192.168.33.180", value_name = "ADDR")]
    pub(crate) dca_ip: std::net::IpAddr,
    /// This host's IP address on the card's network.
    #[arg(long, default_value = "192.168.33.30", value_name = "ADDR")]
    pub(crate) host_ip: std::net::IpAddr,
    /// UDP config port (the same on host and card).
    #[arg(long, default_value_t = 4096, value_name = "PORT")]
    pub(crate) config_port: u16,
    /// UDP data port on this host.
    #[arg(long, default_value_t = 4098, value_name = "PORT")]
    pub(crate) data_port: u16,
    /// Gap between the card's data packets, µs (5 to 500).
    #[arg(long, default_value_t = 5, value_name = "US")]
    pub(crate) packet_delay_us: u32,
    /// Wait after resetting the radar and the FPGA, ms.
    #[arg(long, default_value_t = 2500, value_name = "MS")]
    pub(crate) reset_settle_ms: u64,
}

/// Arguments of `radartrack capture`.
#[derive(Debug, Args)]
pub(crate) struct CaptureArgs {
    /// Capture directory to create (must not exist, or be empty).
    #[arg(long, value_name = "DIR")]
    pub(crate) out: PathBuf,
    /// Stop after N frames (N ≥ 1).
    #[arg(long, value_name = "N", conflicts_with = "duration", allow_negative_numbers = true,
          value_parser = crate::commands::capture::parse_frame_count)]
    pub(crate) frames: Option<u64>,
    /// Stop after S seconds.
    #[arg(long, value_name = "S")]
    pub(crate) duration: Option<f64>,
    /// Replace the capture files in a non-empty --out directory.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) hardware: HardwareArgs,
}

/// Arguments of `radartrack run`.
#[derive(Debug, Args)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    pub(crate) output: LiveOutputArgs,
    /// Also record the raw frames into this capture directory.
    #[arg(long, value_name = "DIR")]
    pub(crate) record: Option<PathBuf>,
    /// Stop after N frames (≥ 1); default: until Ctrl-C.
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = values::frame_count)]
    pub(crate) frames: Option<u64>,
    #[command(flatten)]
    pub(crate) hardware: HardwareArgs,
    #[command(flatten)]
    pub(crate) dashboard: DashboardArgs,
    #[command(flatten)]
    pub(crate) ros2: crate::ros2::Ros2Args,
}

/// Arguments of `radartrack configure`.
#[derive(Debug, Args)]
pub(crate) struct ConfigureArgs {
    /// Radar configuration (.cfg) to send.
    #[arg(long, value_name = "FILE")]
    pub(crate) cfg: PathBuf,
    /// The radar's CLI serial port; default: found by its USB description (XDS110 Application/User UART).
    #[arg(long, value_name = "PORT")]
    pub(crate) serial: Option<String>,
    /// Radar firmware: demo or studio-cli (alias raw); default: detected.
    #[arg(long, value_name = "NAME", value_parser = parse_firmware)]
    pub(crate) firmware: Option<iwr1843_config::Firmware>,
    /// Refuse a .cfg with commands the firmware does not implement, instead of leaving them out.
    #[arg(long)]
    pub(crate) strict: bool,
}

/// Arguments of `radartrack convert`.
#[derive(Debug, Args)]
pub(crate) struct ConvertArgs {
    /// Capture directory, adc_data.bin, TI CLI raw file, Studio raw file or pcap.
    #[arg(value_name = "INPUT")]
    pub(crate) input: PathBuf,
    /// Capture directory to create (must not exist, or be empty).
    #[arg(long, value_name = "DIR")]
    pub(crate) out: PathBuf,
    /// Replace the capture files in a non-empty --out directory.
    #[arg(long)]
    pub(crate) force: bool,
    /// Convert the whole frames of a raw file whose size is not a whole number of frames; without it
    /// such a file is refused, as a sign of the wrong --cfg.
    #[arg(long)]
    pub(crate) allow_partial: bool,
    /// Radar configuration (.cfg); required unless INPUT is a capture directory.
    #[arg(long, value_name = "FILE")]
    pub(crate) cfg: Option<PathBuf>,
    /// Format of INPUT.
    #[arg(long, value_enum, default_value_t = InputFormat::Auto, value_name = "KIND")]
    pub(crate) input_format: InputFormat,
    /// UDP port of the DCA1000 data packets in a pcap.
    #[arg(long, default_value_t = 4098, value_name = "PORT")]
    pub(crate) data_port: u16,
    /// The DCA1000's address in a pcap that holds other senders; default: the first sender of data packets.
    #[arg(long, value_name = "ADDR")]
    pub(crate) dca_ip: Option<std::net::IpAddr>,
}

/// Arguments of `radartrack emulate-dca`.
#[derive(Debug, Args)]
pub(crate) struct EmulateDcaArgs {
    /// Loopback address the emulated card answers on (all of 127/8 is loopback on Linux, so it can
    /// keep TI's port numbers beside a client on 127.0.0.1).
    #[arg(long, default_value = "127.0.0.2", value_name = "A")]
    pub(crate) card_ip: std::net::IpAddr,
    /// UDP port of the card's config socket (TI: 4096; 0 for a free one).
    #[arg(long, default_value_t = 4096, value_name = "P")]
    pub(crate) config_port: u16,
    /// Where data packets go: the host's data address (TI: port 4098).
    #[arg(long, default_value = "127.0.0.1:4098", value_name = "ADDR", value_parser = values::host_port)]
    pub(crate) data_dest: SocketAddr,
    /// Stream frames of this named simulated scene (the list and what each holds: --help).
    #[arg(long, value_name = "NAME", conflicts_with = "pattern", long_help = crate::commands::simulate::scene_help())]
    pub(crate) scene: Option<String>,
    /// Stream deterministic pseudo-random frames (dca1000's PatternSource) instead of a scene.
    #[arg(long)]
    pub(crate) pattern: bool,
    /// Frames per recording; with it the emulator exits after one recording of N frames once the host
    /// has sent RECORD_STOP (or 10 s later). Default: stream until Ctrl-C.
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = values::frame_count)]
    pub(crate) frames: Option<u64>,
    /// Gap between data packets in µs (0: as fast as possible); default: the delay the host
    /// configures with CONFIG_PACKET_DATA.
    #[arg(long, value_name = "D")]
    pub(crate) packet_delay_us: Option<u32>,
    /// Probability that a data packet is not sent.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub(crate) loss: f64,
    /// Probability that a data packet is sent after its successor.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub(crate) reorder: f64,
    /// Probability that a data packet is sent twice.
    #[arg(long, default_value_t = 0.0, value_name = "P")]
    pub(crate) duplicate: f64,
    /// Seed of the injected faults, the pattern and the simulated receiver noise.
    #[arg(long, default_value_t = 1, value_name = "S")]
    pub(crate) seed: u64,
    /// Radar configuration (.cfg) giving the frame shape and period; default: the RadarTrack profile.
    #[arg(long, value_name = "FILE")]
    pub(crate) cfg: Option<PathBuf>,
    /// Also write the wire bytes of every streamed frame, back to back, to this file.
    #[arg(long, value_name = "FILE")]
    pub(crate) sent: Option<PathBuf>,
    /// Replace an existing --sent file.
    #[arg(long)]
    pub(crate) force: bool,
}
