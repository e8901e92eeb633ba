//! The IWR1843's own limits (`dca1000-iwr1843-protocols.md` §C.5, `raw-capture-firmware.md` §1.5),
//! which apply whatever firmware runs.

use super::Report;
use crate::{Firmware, model::Model};

/// The RF band, Hz.
pub(crate) const BAND_MIN_HZ: f64 = 76e9;
/// The RF band's upper edge, Hz.
pub(crate) const BAND_MAX_HZ: f64 = 81e9;
/// TI's tools print the ramp end time rounded to 10 ns, so a ramp computed to end exactly at 81 GHz
/// can end up to one slope × 10 ns above it (the range fixture ends 0.1 MHz above); such files run on
/// hardware, so that much is tolerated.
pub(crate) const RAMP_ROUNDING_S: f64 = 10e-9;
/// Steepest slope, Hz/s (100 MHz/µs).
pub(crate) const MAX_SLOPE_HZ_PER_S: f64 = 100e12;
/// Widest IF band, Hz.
pub(crate) const MAX_IF_BANDWIDTH_HZ: f64 = 10e6;
/// Usable share of the complex sample rate as IF bandwidth (TI's 0.9 × fs for complex 1x).
pub(crate) const IF_SHARE_OF_COMPLEX_RATE: f64 = 0.9;
/// ADC output rate range for complex 1x sampling, ksps.
pub(crate) const ADC_RATE_KSPS: std::ops::RangeInclusive<u32> = 2_000..=12_500;
/// Last chirp RAM index.
pub(crate) const MAX_CHIRP_IDX: u16 = 511;
/// Profiles the radar holds.
pub(crate) const MAX_PROFILES: u8 = 4;
/// Loop count range of `frameCfg`.
pub(crate) const LOOPS: std::ops::RangeInclusive<u16> = 1..=255;
/// Longest frame period, ms.
pub(crate) const MAX_FRAME_PERIOD_MS: f64 = 1342.0;
/// Time the radar subsystem needs between the last chirp and the next frame, s.
pub(crate) const INTER_FRAME_S: f64 = 300e-6;
/// One LVDS lane's bit rate, bits/s; the IWR1843 drives two.
pub(crate) const LVDS_LANE_BPS: f64 = 600e6;
/// ADC buffer (ping half) bytes: all RX samples of one chirp must fit.
pub(crate) const ADC_BUFFER_BYTES: usize = 16_384;

pub(crate) fn check(m: &Model<'_>, firmware: Firmware, r: &mut Report) {
    check_mandatory(m, r);
    check_channel_and_adc(m, firmware, r);
    check_profiles(m, r);
    check_chirps(m, r);
    check_frame(m, firmware, r);
    check_lvds(m, firmware, r);
}

fn check_mandatory(m: &Model<'_>, r: &mut Report) {
    let required = [
        ("dfeDataOutputMode", m.dfe.is_some()),
        ("channelCfg", m.channel.is_some()),
        ("adcCfg", m.adc.is_some()),
        ("adcbufCfg", m.adcbuf.is_some()),
        ("profileCfg", !m.profiles.is_empty()),
        ("chirpCfg", !m.chirps.is_empty()),
        ("frameCfg", m.frame.is_some()),
        ("lvdsStreamCfg", m.lvds.is_some()),
    ];
    for (name, present) in required {
        if !present {
            let why = if name == "lvdsStreamCfg" {
                "missing: raw capture needs lvdsStreamCfg -1 0 1 0 to stream ADC data over LVDS"
            } else {
                "missing: every raw-capture configuration needs it"
            };
            r.missing(name, why);
        }
    }
}

fn check_channel_and_adc(m: &Model<'_>, firmware: Firmware, r: &mut Report) {
    if let Some(dfe) = &m.dfe
        && dfe.value.mode.value() != 1
    {
        r.at(
            dfe.line_no,
            "dfeDataOutputMode",
            format!("mode {} is not supported: expected 1 (legacy frames)", dfe.value.mode),
        );
    }
    if let Some(ch) = &m.channel {
        let c = ch.value;
        if !(1..=15).contains(&c.rx_mask.value()) {
            r.at(
                ch.line_no,
                "channelCfg",
                format!("RX mask {} is outside 1..=15 (4 RX)", c.rx_mask),
            );
        }
        if !(1..=7).contains(&c.tx_mask.value()) {
            r.at(
                ch.line_no,
                "channelCfg",
                format!("TX mask {} is outside 1..=7 (3 TX)", c.tx_mask),
            );
        }
        if c.cascading.value() != 0 {
            r.at(ch.line_no, "channelCfg", "cascading must be 0 on a single IWR1843");
        }
    }
    if let Some(adc) = &m.adc {
        if adc.value.num_adc_bits.value() != 2 {
            r.at(
                adc.line_no,
                "adcCfg",
                format!(
                    "{} ADC bits code: expected 2 (16-bit, the only width both firmwares stream)",
                    adc.value.num_adc_bits
                ),
            );
        }
        if adc.value.adc_output_fmt.value() != 1 {
            r.at(
                adc.line_no,
                "adcCfg",
                format!("output format {}: expected 1 (complex 1x)", adc.value.adc_output_fmt),
            );
        }
    }
    if let Some(buf) = &m.adcbuf {
        let b = buf.value;
        if b.adc_output_fmt.value() != 0 {
            r.at(
                buf.line_no,
                "adcbufCfg",
                format!("format {}: expected 0 (complex)", b.adc_output_fmt),
            );
        }
        if b.sample_swap.value() > 1 {
            r.at(
                buf.line_no,
                "adcbufCfg",
                format!("sample swap {}: expected 0 (I first) or 1 (Q first)", b.sample_swap),
            );
        }
        if b.chan_interleave.value() != 1 {
            r.at(buf.line_no, "adcbufCfg", format!("channel interleave {}: expected 1 (non-interleaved, the layout the capture path decodes)", b.chan_interleave));
        }
        if b.chirp_threshold.value() != 1 {
            let code =
                if firmware == Firmware::StudioCli { " (studio_cli: Error -52)" } else { "" };
            r.at(
                buf.line_no,
                "adcbufCfg",
                format!("chirpThreshold {}: must be 1{code}", b.chirp_threshold),
            );
        }
    }
}

fn check_profiles(m: &Model<'_>, r: &mut Report) {
    let rx = m.rx_count().max(1);
    for p in &m.profiles {
        let (line, c) = (p.line_no, p.value);
        let at = |r: &mut Report, msg: String| r.at(line, "profileCfg", msg);
        if c.profile_id.value() >= MAX_PROFILES {
            at(r, format!("profile id {} is outside 0..=3", c.profile_id));
        }
        let start_hz = c.start_freq_ghz.value() * 1e9;
        let slope = c.freq_slope_mhz_per_us.value() * 1e12;
        let ramp_end_s = c.ramp_end_time_us.value() * 1e-6;
        let end_hz = start_hz + slope * ramp_end_s;
        let tolerance_hz = slope.abs() * RAMP_ROUNDING_S;
        if !(BAND_MIN_HZ..=BAND_MAX_HZ).contains(&start_hz) {
            at(
                r,
                format!("start frequency {} GHz is outside the 76–81 GHz band", c.start_freq_ghz),
            );
        }
        if end_hz > BAND_MAX_HZ + tolerance_hz || end_hz < BAND_MIN_HZ - tolerance_hz {
            at(
                r,
                format!(
                    "the ramp ends at {:.4} GHz ({} GHz + {} MHz/µs × {} µs), outside the 76–81 GHz band",
                    end_hz / 1e9,
                    c.start_freq_ghz,
                    c.freq_slope_mhz_per_us,
                    c.ramp_end_time_us
                ),
            );
        }
        if !(slope > 0.0 && slope <= MAX_SLOPE_HZ_PER_S * (1.0 + 1e-9)) {
            at(
                r,
                format!(
                    "slope {} MHz/µs is outside 0 < slope ≤ 100 MHz/µs",
                    c.freq_slope_mhz_per_us
                ),
            );
        }
        let rate_ksps = c.dig_out_sample_rate_ksps.value();
        if !ADC_RATE_KSPS.contains(&rate_ksps) {
            at(r, format!("ADC rate {rate_ksps} ksps is outside 2000..=12500 ksps (complex 1x)"));
        }
        let if_bw_hz = IF_SHARE_OF_COMPLEX_RATE * f64::from(rate_ksps) * 1e3;
        if if_bw_hz > MAX_IF_BANDWIDTH_HZ {
            at(
                r,
                format!(
                    "IF bandwidth {:.2} MHz (0.9 × {rate_ksps} ksps) exceeds the 10 MHz IF limit",
                    if_bw_hz / 1e6
                ),
            );
        }
        let n = usize::from(c.num_adc_samples.value());
        if n < 2 {
            at(r, format!("{n} ADC samples: at least 2"));
        }
        if n * rx * 4 > ADC_BUFFER_BYTES {
            at(
                r,
                format!(
                    "{n} samples × {rx} RX × 4 B = {} B exceed the 16,384 B ADC buffer",
                    n * rx * 4
                ),
            );
        }
        let adc_end_us = c.adc_start_time_us.value() + n as f64 / f64::from(rate_ksps.max(1)) * 1e3;
        if c.adc_start_time_us.value() < 0.0 || adc_end_us > c.ramp_end_time_us.value() + 1e-6 {
            at(
                r,
                format!(
                    "the ADC window {} µs + {n} samples / {rate_ksps} ksps ends at {adc_end_us:.3} µs, after the ramp ends at {} µs",
                    c.adc_start_time_us, c.ramp_end_time_us
                ),
            );
        }
        if c.idle_time_us.value() < 0.0 || c.ramp_end_time_us.value() <= 0.0 {
            at(r, "idle and ramp end times must be positive".into());
        }
    }
}

fn check_chirps(m: &Model<'_>, r: &mut Report) {
    let enabled_tx = m.channel.as_ref().map(|c| c.value.tx_mask.value());
    for ch in &m.chirps {
        let (line, c) = (ch.line_no, ch.value);
        if c.start_idx.value() > c.end_idx.value() || c.end_idx.value() > MAX_CHIRP_IDX {
            r.at(
                line,
                "chirpCfg",
                format!(
                    "chirp indices {}..={} are outside chirp RAM 0..=511 or reversed",
                    c.start_idx, c.end_idx
                ),
            );
        }
        if m.profile(c.profile_id.value()).is_none() {
            r.at(
                line,
                "chirpCfg",
                format!("refers to profile {}, which no profileCfg defines", c.profile_id),
            );
        }
        let mask = c.tx_enable_mask.value();
        if mask == 0 || mask > 7 {
            r.at(
                line,
                "chirpCfg",
                format!("TX mask {mask} must name one or more of TX1..TX3 (1..=7)"),
            );
        } else if let Some(enabled) = enabled_tx
            && mask & !enabled != 0
        {
            r.at(
                line,
                "chirpCfg",
                format!(
                    "TX mask {mask} uses a TX that channelCfg's TX mask {enabled} does not enable"
                ),
            );
        }
    }
}

fn check_frame(m: &Model<'_>, firmware: Firmware, r: &mut Report) {
    let Some(frame) = &m.frame else { return };
    let (line, f) = (frame.line_no, frame.value);
    let (start, end) = (f.chirp_start_idx.value(), f.chirp_end_idx.value());
    if start > end || end > MAX_CHIRP_IDX {
        r.at(
            line,
            "frameCfg",
            format!("chirps {start}..={end} are outside chirp RAM 0..=511 or reversed"),
        );
        return;
    }
    for idx in start..=end {
        if m.chirp_at(idx).is_none() {
            r.at(
                line,
                "frameCfg",
                format!("chirp {idx} is in the frame but no chirpCfg defines it"),
            );
        }
    }
    if firmware == Firmware::StudioCli && end - start + 1 > 32 {
        r.at(
            line,
            "frameCfg",
            format!("{} chirps per loop: studio_cli handles at most 32", end - start + 1),
        );
    }
    if !LOOPS.contains(&f.num_loops.value()) {
        r.at(line, "frameCfg", format!("{} loops is outside 1..=255", f.num_loops));
    }
    if f.num_frames.value() > u32::from(u16::MAX) {
        r.at(line, "frameCfg", format!("{} frames is over 65535 (0 = infinite)", f.num_frames));
    }
    let period_ms = f.frame_period_ms.value();
    if !(period_ms > 0.0 && period_ms <= MAX_FRAME_PERIOD_MS) {
        r.at(
            line,
            "frameCfg",
            format!("frame period {period_ms} ms is outside 0 < period ≤ 1342 ms"),
        );
    }
    if let Some(loop_s) = m.loop_time_s() {
        let active_s = loop_s * f64::from(f.num_loops.value());
        if active_s + INTER_FRAME_S > period_ms * 1e-3 {
            r.at(line, "frameCfg", format!(
                "the chirps take {:.3} ms ({} loops × {:.1} µs) + 0.3 ms between frames, more than the {period_ms} ms frame period",
                active_s * 1e3, f.num_loops, loop_s * 1e6
            ));
        }
    }
    if !matches!(f.trigger_select.value(), 1 | 2) {
        r.at(
            line,
            "frameCfg",
            format!("trigger {} is neither 1 (software) nor 2 (hardware)", f.trigger_select),
        );
    }
}

fn check_lvds(m: &Model<'_>, firmware: Firmware, r: &mut Report) {
    let Some(lvds) = &m.lvds else { return };
    let (line, l) = (lvds.line_no, lvds.value);
    if l.data_fmt.value() != 1 {
        r.at(
            line,
            "lvdsStreamCfg",
            format!("data format {}: raw capture needs 1 (ADC data)", l.data_fmt),
        );
    }
    if firmware == Firmware::StudioCli && (l.enable_header.value() != 0 || l.enable_sw.value() != 0)
    {
        r.at(
            line,
            "lvdsStreamCfg",
            "studio_cli refuses an HSI header or a software session (Error -55): use -1 0 1 0",
        );
    }
    let rx = m.rx_count();
    for idx in m.frame_chirp_indices() {
        let Some(chirp) = m.chirp_at(idx) else { continue };
        let Some(p) = m.profile(chirp.value.profile_id.value()) else { continue };
        let mut bytes = usize::from(p.value.num_adc_samples.value()) * rx * 4;
        if l.enable_header.value() != 0 {
            bytes = (bytes + 52).div_ceil(256) * 256;
        }
        let chirp_s = (p.value.idle_time_us.value() + p.value.ramp_end_time_us.value()) * 1e-6;
        let budget = chirp_s * 2.0 * LVDS_LANE_BPS / 8.0;
        if bytes as f64 > budget {
            r.at(line, "lvdsStreamCfg", format!(
                "chirp {idx} carries {bytes} B, more than two LVDS lanes move in its {:.2} µs ({budget:.0} B)",
                chirp_s * 1e6
            ));
            break;
        }
    }
}
