//! Shared set-up: an emulator, a capture and a client wired together on 127.0.0.1.

use std::{
    net::{IpAddr, Ipv4Addr, SocketAddr},
    time::Duration,
};

use dca1000::{
    CaptureConfig, Dca1000, Dca1000Config, DcaCapture, StreamOrigin,
    emulator::{Dca1000Emulator, EmulatorConfig, Pacing, PatternSource},
    wire::{FpgaConfig, PacketConfig},
};
use radar_hal::{FrameLayout, IqOrder};

pub(crate) const LOCALHOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);
pub(crate) const SEED: u64 = 0x5eed_dca1;

/// 2 loops × 3 TX × 4 RX × 64 samples = 6144 bytes: 4.2 packets, so boundaries fall inside packets.
pub(crate) const SMALL: FrameLayout = FrameLayout { loops: 2, slots: 3, rx: 4, samples: 64 };

/// A client for the emulator at `card`: loopback, a free host port, short timeouts, no reset wait.
pub(crate) fn client_config(card: SocketAddr) -> Dca1000Config {
    Dca1000Config {
        host_ip: LOCALHOST,
        card_ip: card.ip(),
        host_config_port: 0,
        card_config_port: card.port(),
        card_reply_port: Some(card.port()),
        host_data_port: 0,
        command_timeout: Duration::from_millis(500),
        command_attempts: 3,
        reset_settle: Duration::ZERO,
        alive_polls: 5,
    }
}

pub(crate) struct Rig {
    pub(crate) capture: DcaCapture,
    pub(crate) emulator: Dca1000Emulator,
    pub(crate) card: Dca1000,
    pub(crate) source: PatternSource,
}

/// A capture of `frames` frames of `layout`, set up by `tweak` on the emulator config and `capture`.
pub(crate) fn rig(
    layout: FrameLayout,
    frames: u64,
    tweak: impl FnOnce(&mut EmulatorConfig),
    capture_tweak: impl FnOnce(&mut CaptureConfig),
) -> Rig {
    let mut capture_config =
        CaptureConfig::for_layout(SocketAddr::new(LOCALHOST, 0), layout, IqOrder::QFirst)
            .with_origin(StreamOrigin::ByteCount(0));
    capture_config.read_timeout = Duration::from_secs(3);
    capture_config.emit_partial_last_frame = true;
    // Room for every frame of a test, so only the overflow test loses frames to a slow reader.
    capture_config.queue_frames = 4096;
    capture_tweak(&mut capture_config);
    let capture = DcaCapture::open(capture_config).expect("bind the capture on loopback");
    let source = PatternSource::new(layout, Some(frames), SEED);
    let mut emulator_config = EmulatorConfig::loopback(capture.local_addr());
    emulator_config.pacing = Pacing::PacketDelay(Duration::from_micros(10));
    tweak(&mut emulator_config);
    let emulator = Dca1000Emulator::spawn(emulator_config, Box::new(source.clone()))
        .expect("spawn the emulator");
    let card = Dca1000::open(client_config(emulator.config_addr())).expect("bind the client");
    Rig { capture, emulator, card, source }
}

impl Rig {
    /// TI's bring-up, then RECORD_START.
    pub(crate) fn start(&mut self) {
        let version = self
            .card
            .bring_up(
                &FpgaConfig::default(),
                &PacketConfig::with_delay_us(5).expect("5 µs is in range"),
            )
            .expect("bring up the emulated card");
        assert_eq!(version.to_string(), "2.8 [Record]");
        self.card.record_start().expect("RECORD_START");
    }
}
