//! Where estimates go: CSV and JSON lines, written so that a file never looks complete when it is not.

use std::{
    fs,
    io::{self, BufWriter, Write},
    path::{Path, PathBuf},
};

use anyhow::Context as _;
use radartrack_core::SpeedEstimate;

use crate::args::Format;

/// The CSV header, in the order DESIGN.md fixes.
pub(crate) const CSV_HEADER: &str = "frame,timestamp_s,phase_speed_mps,doppler_speed_mps,heading_deg,phase_sigma_mps,doppler_sigma_mps,static_points,dynamic_points,complete,phase_reason,doppler_reason,yaw_rate_rad_per_s,yaw_rate_sigma_rad_per_s";

/// Writes estimates one frame at a time.
pub(crate) struct EstimateWriter {
    format: Format,
    out: Box<dyn Write + Send>,
    /// When writing a file: its temporary name and final name, renamed on [`finish`](Self::finish).
    rename: Option<(PathBuf, PathBuf)>,
    flush_each: bool,
}

impl EstimateWriter {
    /// Writes to standard output.
    pub(crate) fn stdout(format: Format) -> anyhow::Result<Self> {
        Self::start(format, Box::new(io::stdout()), None, true)
    }

    /// Writes to `path` through a temporary `<path>.partial`, renamed when the run finishes; an interrupted
    /// run leaves only the `.partial` file, which no one mistakes for a complete result.
    pub(crate) fn file(format: Format, path: &Path) -> anyhow::Result<Self> {
        let partial = partial_name(path);
        let file = fs::File::create(&partial)
            .with_context(|| format!("cannot create {}", partial.display()))?;
        Self::start(
            format,
            Box::new(BufWriter::new(file)),
            Some((partial, path.to_path_buf())),
            false,
        )
    }

    /// Writes to `path` directly and flushes every frame, for live runs whose file is read while it grows.
    pub(crate) fn live_file(format: Format, path: &Path) -> anyhow::Result<Self> {
        let file =
            fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        Self::start(format, Box::new(BufWriter::new(file)), None, true)
    }

    fn start(
        format: Format,
        mut out: Box<dyn Write + Send>,
        rename: Option<(PathBuf, PathBuf)>,
        flush_each: bool,
    ) -> anyhow::Result<Self> {
        if format == Format::Csv {
            writeln!(out, "{CSV_HEADER}")?;
        }
        Ok(Self { format, out, rename, flush_each })
    }

    /// Writes one estimate.
    pub(crate) fn write(&mut self, e: &SpeedEstimate) -> anyhow::Result<()> {
        match self.format {
            Format::Csv => writeln!(self.out, "{}", csv_line(e))?,
            Format::Jsonl => {
                serde_json::to_writer(&mut self.out, &json_record(e))?;
                self.out.write_all(b"\n")?;
            }
        }
        if self.flush_each {
            self.out.flush()?;
        }
        Ok(())
    }

    /// Flushes, and gives a file its final name.
    pub(crate) fn finish(mut self) -> anyhow::Result<()> {
        self.out.flush()?;
        drop(self.out);
        if let Some((partial, path)) = self.rename.take() {
            fs::rename(&partial, &path).with_context(|| {
                format!("cannot rename {} to {}", partial.display(), path.display())
            })?;
        }
        Ok(())
    }
}

fn partial_name(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".partial");
    path.with_file_name(name)
}

fn opt(value: Option<f64>, decimals: usize) -> String {
    value.map(|v| format!("{v:.decimals$}")).unwrap_or_default()
}

/// One CSV line (no newline); an absent value is an empty field.
pub(crate) fn csv_line(e: &SpeedEstimate) -> String {
    format!(
        "{},{:.6},{},{},{},{},{},{},{},{},{},{},{},{}",
        e.frame,
        e.timestamp_s,
        opt(e.phase_speed_mps, 6),
        opt(e.doppler_speed_mps, 6),
        opt(e.heading_deg(), 3),
        opt(e.phase_sigma_mps, 6),
        opt(e.doppler_sigma_mps, 6),
        e.static_points,
        e.dynamic_points,
        e.complete,
        e.phase_reason.map_or("", |r| r.as_str()),
        e.doppler_reason.map_or("", |r| r.as_str()),
        opt(e.yaw_rate_rad_per_s, 6),
        opt(e.yaw_rate_sigma_rad_per_s, 6),
    )
}

/// The JSON-lines record: the CSV fields plus reasons, velocity and covariance.
pub(crate) fn json_record(e: &SpeedEstimate) -> serde_json::Value {
    serde_json::json!({
        "frame": e.frame,
        "timestamp_s": e.timestamp_s,
        "phase_speed_mps": e.phase_speed_mps,
        "doppler_speed_mps": e.doppler_speed_mps,
        "heading_deg": e.heading_deg(),
        "phase_sigma_mps": e.phase_sigma_mps,
        "doppler_sigma_mps": e.doppler_sigma_mps,
        "static_points": e.static_points,
        "dynamic_points": e.dynamic_points,
        "complete": e.complete,
        "phase_reason": e.phase_reason,
        "doppler_reason": e.doppler_reason,
        "stationary": e.stationary,
        "reflectors_used": e.reflectors_used,
        "velocity_mps": e.velocity_mps,
        "velocity_covariance": e.velocity_covariance,
        "phase_velocity_mps": e.phase_velocity_mps,
        "phase_velocity_covariance": e.phase_velocity_covariance,
        "yaw_rate_rad_per_s": e.yaw_rate_rad_per_s,
        "yaw_rate_sigma_rad_per_s": e.yaw_rate_sigma_rad_per_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> SpeedEstimate {
        SpeedEstimate {
            frame: 3,
            timestamp_s: 0.3,
            phase_speed_mps: Some(0.012_345_6),
            doppler_speed_mps: None,
            doppler_reason: Some(radartrack_core::Reason::TooFewPoints),
            static_points: 12,
            dynamic_points: 2,
            complete: true,
            ..SpeedEstimate::default()
        }
    }

    #[test]
    fn csv_has_the_design_columns_and_empty_absent_fields() {
        assert_eq!(CSV_HEADER.split(',').count(), 14);
        assert_eq!(csv_line(&sample()), "3,0.300000,0.012346,,,,,12,2,true,,too_few_points,,");
    }

    #[test]
    fn json_carries_the_reason_and_nulls() {
        let v = json_record(&sample());
        assert_eq!(v["doppler_reason"], "too_few_points");
        assert!(v["phase_reason"].is_null());
        assert!(v["doppler_speed_mps"].is_null());
        assert_eq!(v["static_points"], 12);
    }

    #[test]
    fn a_file_gets_its_name_only_when_finished() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("est.csv");
        let mut w = EstimateWriter::file(Format::Csv, &path).unwrap();
        w.write(&sample()).unwrap();
        assert!(!path.exists());
        assert!(dir.path().join("est.csv.partial").exists());
        w.finish().unwrap();
        assert!(path.exists() && !dir.path().join("est.csv.partial").exists());
        assert_eq!(fs::read_to_string(&path).unwrap().lines().count(), 2);
    }
}
