//! The configuration a `.cfg` leaves in the firmware: the last value of each command, with its line.

use crate::{
    AdcCfg, AdcbufCfg, CfgFile, ChannelCfg, ChirpCfg, CliCommand, DfeDataOutputMode, FrameCfg,
    GuiMonitor, LvdsStreamCfg, ProfileCfg, Spanned,
};

/// The state the commands of a file build up, as the demo's CLI stores it (`flushCfg` clears it).
#[derive(Debug, Default)]
pub(crate) struct Model<'a> {
    pub(crate) dfe: Option<Spanned<&'a DfeDataOutputMode>>,
    pub(crate) channel: Option<Spanned<&'a ChannelCfg>>,
    pub(crate) adc: Option<Spanned<&'a AdcCfg>>,
    pub(crate) adcbuf: Option<Spanned<&'a AdcbufCfg>>,
    pub(crate) profiles: Vec<Spanned<&'a ProfileCfg>>,
    pub(crate) chirps: Vec<Spanned<&'a ChirpCfg>>,
    pub(crate) frame: Option<Spanned<&'a FrameCfg>>,
    pub(crate) lvds: Option<Spanned<&'a LvdsStreamCfg>>,
    pub(crate) gui: Option<Spanned<&'a GuiMonitor>>,
}

impl<'a> Model<'a> {
    pub(crate) fn of(cfg: &'a CfgFile) -> Self {
        let mut m = Self::default();
        for Spanned { line_no, value } in cfg.commands() {
            match value {
                CliCommand::FlushCfg(_) => m = Self::default(),
                CliCommand::DfeDataOutputMode(c) => m.dfe = Some(Spanned { line_no, value: c }),
                CliCommand::ChannelCfg(c) => m.channel = Some(Spanned { line_no, value: c }),
                CliCommand::AdcCfg(c) => m.adc = Some(Spanned { line_no, value: c }),
                CliCommand::AdcbufCfg(c) => m.adcbuf = Some(Spanned { line_no, value: c }),
                CliCommand::ProfileCfg(c) => {
                    m.profiles.retain(|p| p.value.profile_id != c.profile_id);
                    m.profiles.push(Spanned { line_no, value: c });
                }
                CliCommand::ChirpCfg(c) => m.chirps.push(Spanned { line_no, value: c }),
                CliCommand::FrameCfg(c) => m.frame = Some(Spanned { line_no, value: c }),
                CliCommand::LvdsStreamCfg(c) => m.lvds = Some(Spanned { line_no, value: c }),
                CliCommand::GuiMonitor(c) => m.gui = Some(Spanned { line_no, value: c }),
                _ => {}
            }
        }
        m
    }

    pub(crate) fn profile(&self, id: u8) -> Option<&Spanned<&'a ProfileCfg>> {
        self.profiles.iter().find(|p| p.value.profile_id.value() == id)
    }

    /// The last `chirpCfg` that covers chirp RAM index `idx` (later lines overwrite earlier ones).
    pub(crate) fn chirp_at(&self, idx: u16) -> Option<&Spanned<&'a ChirpCfg>> {
        self.chirps
            .iter()
            .rev()
            .find(|c| (c.value.start_idx.value()..=c.value.end_idx.value()).contains(&idx))
    }

    /// The chirp RAM indices of one loop of the frame.
    pub(crate) fn frame_chirp_indices(&self) -> std::ops::RangeInclusive<u16> {
        match &self.frame {
            Some(f) => f.value.chirp_start_idx.value()..=f.value.chirp_end_idx.value(),
            #[expect(clippy::reversed_empty_ranges, reason = "no frame: an empty range")]
            None => 1..=0,
        }
    }

    /// The OR of the TX masks of the frame's chirps.
    pub(crate) fn frame_tx_mask(&self) -> u8 {
        self.frame_chirp_indices()
            .filter_map(|i| self.chirp_at(i))
            .fold(0, |m, c| m | c.value.tx_enable_mask.value())
    }

    /// RX channels enabled in `channelCfg`.
    pub(crate) fn rx_count(&self) -> usize {
        self.channel.as_ref().map_or(0, |c| c.value.rx_mask.value().count_ones() as usize)
    }

    /// Duration of one loop (every chirp of the frame range once), s; `None` when a chirp or its
    /// profile is missing.
    pub(crate) fn loop_time_s(&self) -> Option<f64> {
        self.frame_chirp_indices()
            .map(|i| {
                let chirp = self.chirp_at(i)?;
                let p = self.profile(chirp.value.profile_id.value())?;
                Some(
                    (p.value.idle_time_us.value()
                        + chirp.value.idle_time_var_us.value()
                        + p.value.ramp_end_time_us.value())
                        * 1e-6,
                )
            })
            .sum()
    }
}
