//! Limits of the SDK 3.x xWR18xx out-of-box demo (`raw-capture-firmware.md` §4): its L3 budget and
//! its mandatory commands.

use super::{Report, thousands};
use crate::{CfgFile, CliCommand, model::Model};

/// The L3 memory the demo hands to its object-detection chain, bytes (8 banks × 128 KiB).
pub const L3_CAPACITY_BYTES: usize = 1_048_576;

/// How the demo's object-detection chain would fill L3 for a configuration (`raw-capture-firmware.md`
/// §4.2–§4.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct L3Budget {
    /// Range bins: the sample count rounded up to a power of two.
    pub range_bins: usize,
    /// Doppler chirps (chirps per TX in a frame).
    pub doppler_chirps: usize,
    /// Doppler bins: Doppler chirps rounded up to a power of two, at least 8 for 4 chirps or fewer.
    pub doppler_bins: usize,
    /// Virtual antennas (TX × RX).
    pub virtual_antennas: usize,
    /// Virtual antennas of the azimuth row.
    pub azimuth_antennas: usize,
    /// Radar cube: range bins × Doppler chirps × virtual antennas × 4 B.
    pub radar_cube_bytes: usize,
    /// Detection matrix: range bins × Doppler bins × 2 B.
    pub detection_matrix_bytes: usize,
    /// Range-azimuth heat map (range bins × azimuth antennas × 4 B) when `guiMonitor` enables it.
    pub heat_map_bytes: usize,
}

impl L3Budget {
    /// Bytes needed in all.
    pub fn total_bytes(&self) -> usize {
        self.radar_cube_bytes + self.detection_matrix_bytes + self.heat_map_bytes
    }

    /// Whether it fits the demo's 1 MiB of L3.
    pub fn fits(&self) -> bool {
        self.total_bytes() <= L3_CAPACITY_BYTES
    }

    /// The budget of the same frame with `loops` loops of `chirps_per_loop` chirps.
    fn with_loops(self, loops: usize, chirps_per_loop: usize, tx: usize) -> Self {
        let doppler_chirps = chirps_per_loop * loops / tx.max(1);
        let doppler_bins = doppler_bins(doppler_chirps);
        Self {
            doppler_chirps,
            doppler_bins,
            radar_cube_bytes: self.range_bins * doppler_chirps * self.virtual_antennas * 4,
            detection_matrix_bytes: self.range_bins * doppler_bins * 2,
            ..self
        }
    }
}

fn doppler_bins(doppler_chirps: usize) -> usize {
    if doppler_chirps <= 4 { 8 } else { doppler_chirps.next_power_of_two() }
}

/// The demo's L3 budget for `cfg`, `None` when the frame, its chirps, a profile or `channelCfg` is
/// missing.
///
/// # Examples
///
/// ```
/// use iwr1843_config::{CfgFile, l3_budget};
/// let cfg = CfgFile::parse(
///     "channelCfg 15 7 0\nprofileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30\n\
///      chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2\n\
///      frameCfg 0 2 182 0 100 1 0\n",
/// )?;
/// let budget = l3_budget(&cfg).unwrap();
/// assert_eq!(budget.radar_cube_bytes, 2_236_416);
/// assert!(!budget.fits());
/// # Ok::<(), iwr1843_config::ParseError>(())
/// ```
pub fn l3_budget(cfg: &CfgFile) -> Option<L3Budget> {
    budget_of(&Model::of(cfg))
}

fn budget_of(m: &Model<'_>) -> Option<L3Budget> {
    let frame = m.frame.as_ref()?.value;
    let first = m.chirp_at(frame.chirp_start_idx.value())?;
    let profile = m.profile(first.value.profile_id.value())?;
    let tx_mask = m.frame_tx_mask();
    let tx = tx_mask.count_ones() as usize;
    let rx = m.rx_count();
    m.channel.as_ref()?;
    let virtual_antennas = tx * rx;
    let samples = usize::from(profile.value.num_adc_samples.value());
    let mut range_bins = samples.next_power_of_two();
    if virtual_antennas == 12 && range_bins == 1024 {
        range_bins = 1022;
    }
    let azimuth_antennas = (tx_mask & 0b101).count_ones() as usize * rx;
    let heat_map_on = m.gui.as_ref().is_some_and(|g| g.value.range_azimuth_heat_map.value() == 1);
    let chirps_per_loop = m.frame_chirp_indices().count();
    let base = L3Budget {
        range_bins,
        doppler_chirps: 0,
        doppler_bins: 0,
        virtual_antennas,
        azimuth_antennas,
        radar_cube_bytes: 0,
        detection_matrix_bytes: 0,
        heat_map_bytes: if heat_map_on { range_bins * azimuth_antennas * 4 } else { 0 },
    };
    Some(base.with_loops(usize::from(frame.num_loops.value()), chirps_per_loop, tx))
}

pub(super) fn check(cfg: &CfgFile, m: &Model<'_>, r: &mut Report) {
    check_mandatory(cfg, r);
    if let Some(buf) = &m.adcbuf
        && buf.value.sample_swap.value() != 1
    {
        r.at(
            buf.line_no,
            "adcbufCfg",
            format!(
                "sample swap {}: the demo's hardware accelerator needs 1 (Q in LSB)",
                buf.value.sample_swap
            ),
        );
    }
    for p in &m.profiles {
        if p.value.num_adc_samples.value() < 64 {
            r.at(
                p.line_no,
                "profileCfg",
                format!("{} ADC samples: the demo needs at least 64", p.value.num_adc_samples),
            );
        }
    }
    let (Some(frame), Some(b)) = (&m.frame, budget_of(m)) else { return };
    let tx = (b.virtual_antennas / m.rx_count().max(1)).max(1);
    if !b.fits() {
        let chirps_per_loop = m.frame_chirp_indices().count();
        let max_loops = (1..=255).rev().find(|&l| b.with_loops(l, chirps_per_loop, tx).fits());
        let heat = if b.heat_map_bytes > 0 {
            format!(" + range-azimuth heat map {} B", thousands(b.heat_map_bytes))
        } else {
            String::new()
        };
        let hint = match max_loops {
            Some(l) => format!("; at most {l} loops fit"),
            None => String::new(),
        };
        r.at(frame.line_no, "frameCfg", format!(
            "the demo's L3 cannot hold this frame: radar cube {} B ({} range bins × {} Doppler chirps × {} virtual antennas × 4 B) + detection matrix {} B ({} × {} Doppler bins × 2 B){heat} = {} B > {} B{hint}; the demo would hang silently after \"Init Calibration Status\" (use studio-cli for raw capture)",
            thousands(b.radar_cube_bytes), b.range_bins, b.doppler_chirps, b.virtual_antennas,
            thousands(b.detection_matrix_bytes), b.range_bins, b.doppler_bins,
            thousands(b.total_bytes()), thousands(L3_CAPACITY_BYTES),
        ));
    }
    let hwa_bank = 16_384;
    if b.virtual_antennas * b.doppler_chirps * 4 > hwa_bank
        || b.virtual_antennas * b.doppler_bins * 2 > hwa_bank
    {
        r.at(frame.line_no, "frameCfg", format!(
            "{} virtual antennas × {} Doppler chirps do not fit the Doppler DPU's 16 KiB HWA bank",
            b.virtual_antennas, b.doppler_chirps
        ));
    }
}

/// Commands the demo refuses to start without (SDK 3.x `mmw_cli.c` checks every processing
/// configuration at `sensorStart`).
const DEMO_MANDATORY: &[&str] = &[
    "lowPower",
    "guiMonitor",
    "multiObjBeamForming",
    "clutterRemoval",
    "calibDcRangeSig",
    "extendedMaxVelocity",
    "compRangeBiasAndRxChanPhase",
    "measureRangeBiasAndRxChanPhase",
    "CQRxSatMonitor",
    "CQSigImgMonitor",
    "analogMonitor",
    "aoaFovCfg",
    "calibData",
];

fn check_mandatory(cfg: &CfgFile, r: &mut Report) {
    for &name in DEMO_MANDATORY {
        if !cfg.commands().any(|c| c.value.name() == name) {
            r.missing(name, "missing: the SDK demo needs it before sensorStart");
        }
    }
    for direction in [0, 1] {
        let has_cfar = cfg.commands().any(
            |c| matches!(c.value, CliCommand::CfarCfg(f) if f.proc_direction.value() == direction),
        );
        if !has_cfar {
            r.missing("cfarCfg", format!("missing for direction {direction}: the SDK demo needs one per direction (0 range, 1 Doppler)"));
        }
        let has_fov = cfg.commands().any(|c| matches!(c.value, CliCommand::CfarFovCfg(f) if f.proc_direction.value() == direction));
        if !has_fov {
            r.missing(
                "cfarFovCfg",
                format!("missing for direction {direction}: the SDK demo needs one per direction"),
            );
        }
    }
}
