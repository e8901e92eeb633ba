//! Conversions between `.cfg` commands and the device-neutral [`RadarConfig`].

use radar_hal::{IqOrder, RadarConfig, SampleFormat};

use crate::{
    AdcCfg, AdcbufCfg, AnalogMonitor, AoaFovCfg, CalibData, CalibDcRangeSig, CfarCfg, CfarFovCfg,
    CfgFile, ChannelCfg, ChirpCfg, CliCommand, ClutterRemoval, CompRangeBiasAndRxChanPhase,
    CqRxSatMonitor, CqSigImgMonitor, DfeDataOutputMode, ExtendedMaxVelocity, Firmware, FlushCfg,
    FrameCfg, GuiMonitor, LowPower, LvdsStreamCfg, MeasureRangeBiasAndRxChanPhase,
    MultiObjBeamForming, Num, ProfileCfg, SensorStart, SensorStop, model::Model,
};

/// Why a configuration cannot be converted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConvertError {
    /// A command the conversion needs is absent.
    #[error("missing {command}: it is needed to describe the frame")]
    Missing {
        /// The command.
        command: &'static str,
    },
    /// A command uses a feature [`RadarConfig`] cannot describe.
    #[error("line {line_no}: {command}: {message}")]
    Unsupported {
        /// The line.
        line_no: usize,
        /// The command.
        command: &'static str,
        /// What is not supported.
        message: String,
    },
    /// A [`RadarConfig`] field has no `.cfg` spelling.
    #[error("{field} = {value} cannot be written as a command: {message}")]
    NotRepresentable {
        /// The field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What was expected.
        message: &'static str,
    },
}

fn unsupported(line_no: usize, command: &'static str, message: impl Into<String>) -> ConvertError {
    ConvertError::Unsupported { line_no, command, message: message.into() }
}

/// The [`RadarConfig`] a `.cfg` sets up: TX order from the `chirpCfg` lines in `frameCfg`'s chirp
/// order, RX channels from `channelCfg`'s mask, I/Q order from `adcbufCfg`'s sample swap, all in SI
/// units.
///
/// # Errors
///
/// [`ConvertError::Missing`] when `channelCfg`, `adcCfg`, `adcbufCfg`, `frameCfg`, a chirp of the frame
/// or its profile is absent; [`ConvertError::Unsupported`] for chirps that differ in profile, use
/// per-chirp variations or several TX at once, or for a sample format other than 16-bit complex.
///
/// # Examples
///
/// ```
/// use iwr1843_config::{CfgFile, to_radar_config};
/// let cfg = CfgFile::parse(
///     "channelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 1 1 1\n\
///      profileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30\nchirpCfg 0 0 0 0 0 0 0 1\n\
///      chirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2\nframeCfg 0 2 182 0 100 1 0\n",
/// )?;
/// let config = to_radar_config(&cfg)?;
/// assert_eq!(config.tx_of_slot, [0, 2, 1]);
/// assert_eq!(config.frame_bytes(), 2_236_416);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn to_radar_config(cfg: &CfgFile) -> Result<RadarConfig, ConvertError> {
    let m = Model::of(cfg);
    let missing = |command| ConvertError::Missing { command };
    let channel = m.channel.as_ref().ok_or(missing("channelCfg"))?;
    let adc = m.adc.as_ref().ok_or(missing("adcCfg"))?;
    let adcbuf = m.adcbuf.as_ref().ok_or(missing("adcbufCfg"))?;
    let frame = m.frame.as_ref().ok_or(missing("frameCfg"))?;
    if (adc.value.num_adc_bits.value(), adc.value.adc_output_fmt.value()) != (2, 1)
        || adcbuf.value.adc_output_fmt.value() != 0
    {
        return Err(unsupported(
            adc.line_no,
            "adcCfg",
            "only 16-bit complex 1x samples (adcCfg 2 1, adcbufCfg format 0) are supported",
        ));
    }
    let iq_order = match adcbuf.value.sample_swap.value() {
        1 => IqOrder::QFirst,
        0 => IqOrder::IFirst,
        other => {
            return Err(unsupported(
                adcbuf.line_no,
                "adcbufCfg",
                format!("sample swap {other} is neither 0 nor 1"),
            ));
        }
    };
    let mut tx_of_slot = Vec::new();
    let mut profile_id = None;
    for idx in m.frame_chirp_indices() {
        let chirp = m.chirp_at(idx).ok_or(missing("chirpCfg"))?;
        let c = chirp.value;
        let mask = c.tx_enable_mask.value();
        if mask.count_ones() != 1 {
            return Err(unsupported(
                chirp.line_no,
                "chirpCfg",
                format!("TX mask {mask}: each chirp must use exactly one TX (TDM-MIMO)"),
            ));
        }
        let variations = [
            &c.start_freq_var_hz,
            &c.freq_slope_var_khz_per_us,
            &c.idle_time_var_us,
            &c.adc_start_time_var_us,
        ];
        if variations.iter().any(|v| v.value() != 0.0) {
            return Err(unsupported(
                chirp.line_no,
                "chirpCfg",
                "per-chirp variations are not supported: all must be 0",
            ));
        }
        if *profile_id.get_or_insert(c.profile_id.value()) != c.profile_id.value() {
            return Err(unsupported(
                chirp.line_no,
                "chirpCfg",
                "all chirps of the frame must use the same profile",
            ));
        }
        tx_of_slot.push(mask.trailing_zeros() as u8);
    }
    let profile =
        m.profile(profile_id.ok_or(missing("chirpCfg"))?).ok_or(missing("profileCfg"))?.value;
    let rx_mask = channel.value.rx_mask.value();
    Ok(RadarConfig {
        start_freq_hz: profile.start_freq_ghz.value() * 1e9,
        slope_hz_per_s: profile.freq_slope_mhz_per_us.value() * 1e12,
        idle_time_s: profile.idle_time_us.value() * 1e-6,
        adc_start_time_s: profile.adc_start_time_us.value() * 1e-6,
        ramp_end_time_s: profile.ramp_end_time_us.value() * 1e-6,
        samples_per_chirp: usize::from(profile.num_adc_samples.value()),
        sample_rate_hz: f64::from(profile.dig_out_sample_rate_ksps.value()) * 1e3,
        tx_of_slot,
        rx_channels: (0..4).filter(|r| rx_mask & (1 << r) != 0).collect(),
        loops_per_frame: usize::from(frame.value.num_loops.value()),
        frame_period_s: frame.value.frame_period_ms.value() * 1e-3,
        sample_format: SampleFormat::ComplexI16,
        iq_order,
    })
}

fn mask_of(field: &'static str, indices: &[u8], max: u8) -> Result<u8, ConvertError> {
    indices.iter().try_fold(0u8, |mask, &i| {
        if i < max {
            Ok(mask | 1 << i)
        } else {
            Err(ConvertError::NotRepresentable {
                field,
                value: format!("{indices:?}"),
                message: "an index beyond the IWR1843's antennas",
            })
        }
    })
}

fn int<T: crate::Arg + TryFrom<usize>>(
    field: &'static str,
    value: usize,
) -> Result<Num<T>, ConvertError> {
    T::try_from(value).map(Num::new).map_err(|_| ConvertError::NotRepresentable {
        field,
        value: value.to_string(),
        message: "out of the command's range",
    })
}

fn us(seconds: f64) -> Num<f64> {
    Num::rounded(seconds * 1e6, 3)
}

fn num<T: crate::Arg>(value: T) -> Num<T> {
    Num::new(value)
}

/// A full `.cfg` for `firmware` that sets up `config`: the SDK demo's whole command set, or the
/// studio_cli subset (`raw-capture-firmware.md` §1.9), from `sensorStop` to `sensorStart`.
///
/// What [`RadarConfig`] does not say takes TI's usual values: one profile (id 0), TX start 1 µs, no
/// TX back-off or phase shift, HPF corners 175/350 kHz, RX gain 30 dB, infinite frames on a
/// software trigger, 2 LVDS lanes of ADC data without header. The demo's processing is set to do as
/// little as possible (no point cloud on the UART, no heat maps, clutter removal off).
///
/// # Errors
///
/// [`ConvertError::NotRepresentable`] for a TX index above 2 or RX above 3, RX channels not ascending
/// or repeated, a sample rate that is not a whole number of ksps, a count beyond its command's range,
/// or (demo firmware) a zero slope or chirp period, which gives an infinite maximum range or speed.
///
/// # Examples
///
/// ```
/// use iwr1843_config::{Firmware, from_radar_config, to_radar_config, validate};
/// let config = radar_hal::RadarConfig::radartrack();
/// let cfg = from_radar_config(&config, Firmware::StudioCli)?;
/// assert!(cfg.to_string().contains("profileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30\n"));
/// assert!(validate(&cfg, Firmware::StudioCli).is_empty());
/// assert_eq!(to_radar_config(&cfg)?.tx_of_slot, config.tx_of_slot);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn from_radar_config(
    config: &RadarConfig,
    firmware: Firmware,
) -> Result<CfgFile, ConvertError> {
    let rate_ksps = config.sample_rate_hz / 1e3;
    if (rate_ksps - rate_ksps.round()).abs() > 1e-6
        || !(1.0..=f64::from(u32::MAX)).contains(&rate_ksps)
    {
        return Err(ConvertError::NotRepresentable {
            field: "sample_rate_hz",
            value: config.sample_rate_hz.to_string(),
            message: "profileCfg takes a whole number of ksps",
        });
    }
    let tx_mask = mask_of("tx_of_slot", &config.tx_of_slot, 3)?;
    if !config.rx_channels.windows(2).all(|w| w[0] < w[1]) {
        return Err(ConvertError::NotRepresentable {
            field: "rx_channels",
            value: format!("{:?}", config.rx_channels),
            message: "channelCfg enables RX channels by mask: ascending, each once",
        });
    }
    let rx_mask = mask_of("rx_channels", &config.rx_channels, 4)?;
    let last_slot = int::<u16>("tx_of_slot", config.tx_of_slot.len().saturating_sub(1))?;
    let mut cmds: Vec<CliCommand> = vec![
        SensorStop {}.into(),
        FlushCfg {}.into(),
        DfeDataOutputMode { mode: num(1) }.into(),
        ChannelCfg { rx_mask: num(rx_mask), tx_mask: num(tx_mask), cascading: num(0) }.into(),
        AdcCfg { num_adc_bits: num(2), adc_output_fmt: num(1) }.into(),
        AdcbufCfg {
            subframe_idx: num(-1),
            adc_output_fmt: num(0),
            sample_swap: num(u8::from(config.iq_order == IqOrder::QFirst)),
            chan_interleave: num(1),
            chirp_threshold: num(1),
        }
        .into(),
        ProfileCfg {
            profile_id: num(0),
            start_freq_ghz: Num::rounded(config.start_freq_hz / 1e9, 6),
            idle_time_us: us(config.idle_time_s),
            adc_start_time_us: us(config.adc_start_time_s),
            ramp_end_time_us: us(config.ramp_end_time_s),
            tx_out_power: num(0),
            tx_phase_shifter: num(0),
            freq_slope_mhz_per_us: Num::rounded(config.slope_hz_per_s / 1e12, 6),
            tx_start_time_us: num(1.0),
            num_adc_samples: int("samples_per_chirp", config.samples_per_chirp)?,
            dig_out_sample_rate_ksps: num(rate_ksps.round() as u32),
            hpf1_corner: num(0),
            hpf2_corner: num(0),
            rx_gain_db: num(30),
        }
        .into(),
    ];
    for (slot, &tx) in config.tx_of_slot.iter().enumerate() {
        let idx = int::<u16>("tx_of_slot", slot)?;
        cmds.push(
            ChirpCfg {
                start_idx: idx.clone(),
                end_idx: idx,
                profile_id: num(0),
                start_freq_var_hz: num(0.0),
                freq_slope_var_khz_per_us: num(0.0),
                idle_time_var_us: num(0.0),
                adc_start_time_var_us: num(0.0),
                tx_enable_mask: num(1 << tx),
            }
            .into(),
        );
    }
    cmds.push(
        FrameCfg {
            chirp_start_idx: num(0),
            chirp_end_idx: last_slot,
            num_loops: int("loops_per_frame", config.loops_per_frame)?,
            num_frames: num(0),
            frame_period_ms: Num::rounded(config.frame_period_s * 1e3, 6),
            trigger_select: num(1),
            trigger_delay_ms: num(0.0),
        }
        .into(),
    );
    cmds.push(LowPower { reserved: num(0), lp_adc_mode: num(0) }.into());
    if firmware == Firmware::Demo {
        cmds.extend(demo_processing(config));
    }
    cmds.push(
        LvdsStreamCfg {
            subframe_idx: num(-1),
            enable_header: num(0),
            data_fmt: num(1),
            enable_sw: num(0),
        }
        .into(),
    );
    if firmware == Firmware::Demo {
        let max_range_m = config.max_range_m();
        if !max_range_m.is_finite() {
            return Err(ConvertError::NotRepresentable {
                field: "slope_hz_per_s",
                value: config.slope_hz_per_s.to_string(),
                message: "cfarFovCfg needs a finite maximum range (a non-zero slope)",
            });
        }
        if !config.nominal_max_radial_velocity_mps().is_finite() {
            return Err(ConvertError::NotRepresentable {
                field: "idle_time_s",
                value: config.idle_time_s.to_string(),
                message: "cfarFovCfg needs a finite maximum speed (a non-zero chirp period)",
            });
        }
        cmds.extend(demo_calibration(config));
    }
    cmds.push(SensorStart { reconfig: None }.into());
    Ok(CfgFile::from_commands(cmds))
}

/// The demo's processing commands, set to do as little as possible (no point cloud to the UART).
fn demo_processing(_config: &RadarConfig) -> Vec<CliCommand> {
    let cfar = |dir: u8, win: u8, guard: u8, div: u8| CfarCfg {
        subframe_idx: num(-1),
        proc_direction: num(dir),
        average_mode: num(if dir == 0 { 2 } else { 0 }),
        win_len: num(win),
        guard_len: num(guard),
        noise_div: num(div),
        cyclic_mode: num(dir),
        threshold_db: num(15.0),
        peak_grouping: num(1),
    };
    vec![
        GuiMonitor {
            subframe_idx: num(-1),
            detected_objects: num(0),
            log_mag_range: num(0),
            noise_profile: num(0),
            range_azimuth_heat_map: num(0),
            range_doppler_heat_map: num(0),
            stats_info: num(0),
        }
        .into(),
        cfar(0, 8, 4, 3).into(),
        cfar(1, 4, 2, 3).into(),
        MultiObjBeamForming { subframe_idx: num(-1), enabled: num(1), threshold: num(0.5) }.into(),
        ClutterRemoval { subframe_idx: num(-1), enabled: num(0) }.into(),
        CalibDcRangeSig {
            subframe_idx: num(-1),
            enabled: num(0),
            negative_bin_idx: num(-5),
            positive_bin_idx: num(8),
            num_avg_chirps: num(256),
        }
        .into(),
        ExtendedMaxVelocity { subframe_idx: num(-1), enabled: num(0) }.into(),
    ]
}

/// The demo's calibration, monitor and field-of-view commands (TI's defaults).
#[expect(clippy::expect_used, reason = "parses a literal, no outside data")]
fn demo_calibration(config: &RadarConfig) -> Vec<CliCommand> {
    let unity = (num(1.0), num(0.0));
    let fov = |dir: u8, min: f64, max: f64| CfarFovCfg {
        subframe_idx: num(-1),
        proc_direction: num(dir),
        min_value: Num::rounded(min, 2),
        max_value: Num::rounded(max, 2),
    };
    let max_range_m = config.max_range_m() * 0.9;
    let max_speed_mps = config.nominal_max_radial_velocity_mps();
    vec![
        CompRangeBiasAndRxChanPhase {
            range_bias_m: Num::parse("0.0").expect("literal"),
            rx_chan_phase: vec![unity; CompRangeBiasAndRxChanPhase::VIRTUAL_ANTENNAS],
        }
        .into(),
        MeasureRangeBiasAndRxChanPhase {
            enabled: num(0),
            target_distance_m: num(1.5),
            search_win_m: num(0.2),
        }
        .into(),
        CqRxSatMonitor {
            profile_id: num(0),
            sat_mon_sel: num(3),
            primary_slice_duration: num(5),
            num_slices: num(121),
            rx_channel_mask: num(0),
        }
        .into(),
        CqSigImgMonitor { profile_id: num(0), num_slices: num(127), num_samples_per_slice: num(4) }
            .into(),
        AnalogMonitor { rx_saturation: num(0), sig_img_band: num(0) }.into(),
        AoaFovCfg {
            subframe_idx: num(-1),
            min_azimuth_deg: num(-90.0),
            max_azimuth_deg: num(90.0),
            min_elevation_deg: num(-90.0),
            max_elevation_deg: num(90.0),
        }
        .into(),
        fov(0, 0.0, max_range_m).into(),
        fov(1, -max_speed_mps, max_speed_mps).into(),
        CalibData { save_enable: num(0), restore_enable: num(0), flash_offset: num(0) }.into(),
    ]
}

#[cfg(test)]
mod tests;
