//! The fixed-arity commands, with the SDK 3.5 xWR18xx demo's argument order and units
//! (`dca1000-iwr1843-protocols.md` §C.3) and the studio_cli-only ones (`raw-capture-firmware.md` §1.3).

use std::fmt;

use super::{
    CalibMonCfg, CompRangeBiasAndRxChanPhase, RfMonitor, RfMonitorKind, SensorStart, commands,
    truncate,
};
use crate::{
    ParseError,
    num::{Arg, ArgKind, Num},
};

commands! {
    /// Stops the sensor.
    SensorStop = "sensorStop" {}
    /// Clears the accumulated configuration.
    FlushCfg = "flushCfg" {}
    /// Selects legacy frames (1), continuous mode (2) or advanced frames (3).
    DfeDataOutputMode = "dfeDataOutputMode" {
        mode: u8 = "1 frame, 2 continuous, 3 advanced frame.",
    }
    /// Enables RX and TX channels.
    ChannelCfg = "channelCfg" {
        rx_mask: u8 = "Enabled RX channels, bit r = RX r+1 (15 = all four).",
        tx_mask: u8 = "Enabled TX channels, bit t = TX t+1 (7 = all three).",
        cascading: u8 = "0 for a single chip.",
    }
    /// ADC resolution and output format.
    AdcCfg = "adcCfg" {
        num_adc_bits: u8 = "0/1/2 = 12/14/16 bits.",
        adc_output_fmt: u8 = "0 real, 1 complex 1x, 2 complex 2x.",
    }
    /// ADC buffer layout.
    AdcbufCfg = "adcbufCfg" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        adc_output_fmt: u8 = "0 complex, 1 real.",
        sample_swap: u8 = "1 = Q in LSB, I in MSB (Q first on the wire); 0 = I first.",
        chan_interleave: u8 = "1 = non-interleaved.",
        chirp_threshold: u8 = "Chirps per ADC-buffer ping-pong; must be 1.",
    }
    /// One chirp profile.
    ProfileCfg = "profileCfg" {
        profile_id: u8 = "Profile index 0..=3.",
        start_freq_ghz: f64 = "Ramp start frequency, GHz.",
        idle_time_us: f64 = "Idle time before the ramp, µs.",
        adc_start_time_us: f64 = "ADC start time from the ramp start, µs.",
        ramp_end_time_us: f64 = "Ramp end time, µs.",
        tx_out_power: u32 = "TX output power back-off code.",
        tx_phase_shifter: u32 = "TX phase shifter code.",
        freq_slope_mhz_per_us: f64 = "Frequency slope, MHz/µs.",
        tx_start_time_us: f64 = "TX start time, µs.",
        num_adc_samples: u16 = "Complex ADC samples per chirp.",
        dig_out_sample_rate_ksps: u32 = "ADC output sample rate, ksps.",
        hpf1_corner: u8 = "HPF1 corner code (0:175 kHz … 3:700 kHz).",
        hpf2_corner: u8 = "HPF2 corner code (0:350 kHz … 3:2.8 MHz).",
        rx_gain_db: u8 = "RX gain, dB (upper bits are RF gain-target flags).",
    }
    /// A range of chirp RAM entries.
    ChirpCfg = "chirpCfg" {
        start_idx: u16 = "First chirp RAM index.",
        end_idx: u16 = "Last chirp RAM index.",
        profile_id: u8 = "Profile these chirps use.",
        start_freq_var_hz: f64 = "Start frequency variation, Hz.",
        freq_slope_var_khz_per_us: f64 = "Slope variation, kHz/µs.",
        idle_time_var_us: f64 = "Idle time variation, µs.",
        adc_start_time_var_us: f64 = "ADC start time variation, µs.",
        tx_enable_mask: u8 = "TX antennas of this chirp, bit t = TX t+1.",
    }
    /// The legacy frame.
    FrameCfg = "frameCfg" {
        chirp_start_idx: u16 = "First chirp of a loop.",
        chirp_end_idx: u16 = "Last chirp of a loop.",
        num_loops: u16 = "Loops per frame (chirps per TX).",
        num_frames: u32 = "Frames to send, 0 = infinite.",
        frame_period_ms: f64 = "Frame periodicity, ms.",
        trigger_select: u8 = "1 = software trigger, 2 = hardware.",
        trigger_delay_ms: f64 = "Frame trigger delay, ms.",
    }
    /// The advanced frame.
    AdvFrameCfg = "advFrameCfg" {
        num_sub_frames: u8 = "Sub-frames 1..=4.",
        force_profile: u8 = "Reserved, 0.",
        num_frames: u32 = "Frames to send, 0 = infinite.",
        trigger_select: u8 = "1 = software trigger.",
        frame_trig_delay_ms: f64 = "Frame trigger delay, ms.",
    }
    /// One sub-frame of an advanced frame.
    SubFrameCfg = "subFrameCfg" {
        sub_frame_num: u8 = "Sub-frame index.",
        force_profile_idx: u8 = "Reserved, 0.",
        chirp_start_idx: u16 = "First chirp.",
        num_of_chirps: u16 = "Chirps per burst.",
        num_loops: u16 = "Loops per burst.",
        burst_periodicity_ms: f64 = "Burst period, ms.",
        chirp_start_idx_offset: u16 = "Chirp index offset between bursts.",
        num_of_burst: u16 = "Bursts.",
        num_of_burst_loops: u16 = "Burst loops.",
        sub_frame_periodicity_ms: f64 = "Sub-frame period, ms.",
    }
    /// Low-power ADC mode.
    LowPower = "lowPower" {
        reserved: u8 = "Reserved, 0.",
        lp_adc_mode: u8 = "0 regular ADC, 1 low-power ADC.",
    }
    /// Continuous (non-chirped) mode.
    ContModeCfg = "contModeCfg" {
        start_freq_ghz: f64 = "Carrier frequency, GHz.",
        tx_out_power: u32 = "TX output power back-off code.",
        tx_phase_shifter: u32 = "TX phase shifter code.",
        dig_out_sample_rate_ksps: u32 = "ADC output sample rate, ksps.",
        hpf1_corner: u8 = "HPF1 corner code.",
        hpf2_corner: u8 = "HPF2 corner code.",
        rx_gain_db: u8 = "RX gain, dB.",
        reserved: u32 = "Reserved, 0.",
        num_samples: u16 = "Samples per transfer.",
    }
    /// Which results the demo sends on its data port.
    GuiMonitor = "guiMonitor" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        detected_objects: u8 = "Point cloud (0 off, 1 on, 2 without side info).",
        log_mag_range: u8 = "Range profile.",
        noise_profile: u8 = "Noise profile.",
        range_azimuth_heat_map: u8 = "Range-azimuth heat map (costs L3 memory).",
        range_doppler_heat_map: u8 = "Range-Doppler heat map.",
        stats_info: u8 = "Statistics.",
    }
    /// CFAR detection along range (0) or Doppler (1).
    CfarCfg = "cfarCfg" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        proc_direction: u8 = "0 range, 1 Doppler.",
        average_mode: u8 = "0 CFAR-CA, 1 CAGO, 2 CASO.",
        win_len: u8 = "Noise window length, samples.",
        guard_len: u8 = "Guard length, samples.",
        noise_div: u8 = "Noise sum divisor shift.",
        cyclic_mode: u8 = "0 non-cyclic, 1 cyclic.",
        threshold_db: f64 = "Detection threshold, dB.",
        peak_grouping: u8 = "0 off, 1 on.",
    }
    /// Multi-object beam forming.
    MultiObjBeamForming = "multiObjBeamForming" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        enabled: u8 = "0 off, 1 on.",
        threshold: f64 = "Second-peak threshold, 0..1.",
    }
    /// DC range-signature calibration.
    CalibDcRangeSig = "calibDcRangeSig" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        enabled: u8 = "0 off, 1 on.",
        negative_bin_idx: i16 = "First range bin (negative).",
        positive_bin_idx: i16 = "Last range bin.",
        num_avg_chirps: u16 = "Chirps to average (power of two).",
    }
    /// Static clutter removal.
    ClutterRemoval = "clutterRemoval" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        enabled: u8 = "0 off, 1 on.",
    }
    /// Velocity disambiguation.
    ExtendedMaxVelocity = "extendedMaxVelocity" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        enabled: u8 = "0 off, 1 on.",
    }
    /// Binary phase modulation.
    BpmCfg = "bpmCfg" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        enabled: u8 = "0 off, 1 on.",
        chirp0_idx: u16 = "First BPM chirp.",
        chirp1_idx: u16 = "Second BPM chirp.",
    }
    /// What goes out on LVDS.
    LvdsStreamCfg = "lvdsStreamCfg" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        enable_header: u8 = "1 = HSI header on.",
        data_fmt: u8 = "0 off, 1 ADC, 4 CP+ADC+CQ.",
        enable_sw: u8 = "1 = software (point-cloud) session.",
    }
    /// Range bias and RX phase measurement.
    MeasureRangeBiasAndRxChanPhase = "measureRangeBiasAndRxChanPhase" {
        enabled: u8 = "0 off, 1 on.",
        target_distance_m: f64 = "Calibration target distance, m.",
        search_win_m: f64 = "Search window, m.",
    }
    /// RX saturation chirp-quality monitor.
    CqRxSatMonitor = "CQRxSatMonitor" {
        profile_id: u8 = "Profile monitored.",
        sat_mon_sel: u8 = "Monitor selection.",
        primary_slice_duration: u16 = "Primary slice duration, 0.16 µs units.",
        num_slices: u16 = "Slices.",
        rx_channel_mask: u8 = "RX channels masked out.",
    }
    /// Signal-and-image band chirp-quality monitor.
    CqSigImgMonitor = "CQSigImgMonitor" {
        profile_id: u8 = "Profile monitored.",
        num_slices: u16 = "Slices.",
        num_samples_per_slice: u16 = "Samples per slice.",
    }
    /// Analogue monitors.
    AnalogMonitor = "analogMonitor" {
        rx_saturation: u8 = "0 off, 1 on.",
        sig_img_band: u8 = "0 off, 1 on.",
    }
    /// Angle field of view.
    AoaFovCfg = "aoaFovCfg" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        min_azimuth_deg: f64 = "Minimum azimuth, degrees.",
        max_azimuth_deg: f64 = "Maximum azimuth, degrees.",
        min_elevation_deg: f64 = "Minimum elevation, degrees.",
        max_elevation_deg: f64 = "Maximum elevation, degrees.",
    }
    /// Range (0, m) or Doppler (1, m/s) field of view of CFAR.
    CfarFovCfg = "cfarFovCfg" {
        subframe_idx: i8 = "Sub-frame, -1 = all.",
        proc_direction: u8 = "0 range (m), 1 Doppler (m/s).",
        min_value: f64 = "Lower limit, m or m/s.",
        max_value: f64 = "Upper limit, m or m/s.",
    }
    /// Saving and restoring RF calibration data in flash.
    CalibData = "calibData" {
        save_enable: u8 = "1 = save.",
        restore_enable: u8 = "1 = restore.",
        flash_offset: u32 = "Flash offset.",
    }
    /// Data-port baud rate.
    ConfigDataPort = "configDataPort" {
        baud_rate: u32 = "Baud rate of the data port.",
        ack_ping: u8 = "1 = send an acknowledgement ping.",
    }
    /// Asks the demo for its state.
    QueryDemoStatus = "queryDemoStatus" {}
    /// Prints the firmware versions.
    Version = "version" {}
    /// Lists the commands.
    Help = "help" {}
    /// LDO bypass (studio_cli only).
    LdoBypass = "ldoBypass" {
        rf_ldo_bypass: u8 = "RF LDO bypass.",
        pa_ldo_disable: u8 = "PA LDO disable.",
        supply_ir_drop: u8 = "Supply IR drop code.",
    }
    /// Boot calibration selection (studio_cli only).
    CalibConfig = "calibConfig" {
        enable_custom: u8 = "1 = use the custom mask.",
        calib_mask: u32 = "Calibration mask (default 0x1FF0).",
    }
    /// HSI clock (studio_cli only).
    HsiClkCfg = "hsiClkCfg" {
        hsi_clk_code: u8 = "HSI clock code (0 → 9, 600 MHz DDR).",
    }
    /// Monitor and calibration report mode (studio_cli only).
    MonCalibReportCfg = "monCalibReportCfg" {
        calib_report: u8 = "Calibration reports.",
        mon_report_mode: u32 = "0 quiet, 1 every event, N every N frames.",
        reserved: u8 = "Reserved, 0.",
    }
}
