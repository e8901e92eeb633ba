//! Where a command's estimates go, decided once and checked before any work starts: the file name's
//! extension decides the format (`.csv`, `.jsonl`, `.mcap`), `--format` applies to standard output only,
//! and an existing file is replaced only with `--force`.

use std::path::{Path, PathBuf};

use radartrack_core::SpeedEstimate;

use crate::{args::Format, exit::usage, mcap_sink::McapWriter, sink::EstimateWriter};

/// The kind of an estimate file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Comma-separated values with a header line.
    Csv,
    /// One JSON object per line.
    Jsonl,
    /// MCAP with ROS 2 twists, for Foxglove.
    Mcap,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Self::Csv => "csv",
            Self::Jsonl => "jsonl",
            Self::Mcap => "mcap",
        }
    }
}

/// Where estimates go: a checked file of a known kind, or standard output in a text format.
#[derive(Debug, Clone)]
pub(crate) enum Plan {
    /// A file, by its extension.
    File {
        /// The file's final name.
        path: PathBuf,
        /// Its format.
        kind: Kind,
    },
    /// Standard output.
    Stdout(Format),
}

impl Plan {
    /// Decides where estimates go and checks it can be done, before any work: `out`'s extension decides
    /// its format; `format` (when given) applies to standard output only and must agree with `out`.
    ///
    /// # Errors
    ///
    /// A usage error for an unknown extension, a contradicting `--format`, an output that is a
    /// directory, an existing file without `force`, or a parent directory that does not exist.
    pub(crate) fn new(
        out: Option<&Path>,
        format: Option<Format>,
        force: bool,
    ) -> anyhow::Result<Self> {
        let Some(path) = out else {
            return Ok(Self::Stdout(format.unwrap_or(Format::Csv)));
        };
        if path.is_dir() {
            return Err(usage(format!("{} is a directory; expected a file name", path.display())));
        }
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let kind = match ext.as_deref() {
            Some("csv") => Kind::Csv,
            Some("jsonl") => Kind::Jsonl,
            Some("mcap") => Kind::Mcap,
            _ => {
                return Err(usage(format!(
                    "{}: the output's extension decides its format: expected .csv, .jsonl or .mcap",
                    path.display()
                )));
            }
        };
        if let Some(f) = format {
            let asked = match f {
                Format::Csv => Kind::Csv,
                Format::Jsonl => Kind::Jsonl,
            };
            if asked != kind {
                return Err(usage(format!(
                    "--format {} contradicts --out {} (a .{} file); --format is for standard output only",
                    asked.name(),
                    path.display(),
                    kind.name()
                )));
            }
        }
        check_file(path, force)?;
        Ok(Self::File { path: path.to_path_buf(), kind })
    }

    /// Opens the output. A `live` file (read while it grows) is written in place and flushed every
    /// frame; otherwise it is written as `<name>.partial` and renamed when finished. MCAP files are
    /// always renamed when finished (a reader needs their end).
    ///
    /// # Errors
    ///
    /// When the file cannot be created.
    pub(crate) fn open(&self, live: bool) -> anyhow::Result<Sink> {
        Ok(match self {
            Self::Stdout(format) => Sink::Text(EstimateWriter::stdout(*format)?),
            Self::File { path, kind: Kind::Mcap } => {
                Sink::Mcap(Box::new(McapWriter::create(path)?))
            }
            Self::File { path, kind } => {
                let format = if *kind == Kind::Jsonl { Format::Jsonl } else { Format::Csv };
                Sink::Text(if live {
                    EstimateWriter::live_file(format, path)?
                } else {
                    EstimateWriter::file(format, path)?
                })
            }
        })
    }

    /// Whether this is a file (not standard output).
    pub(crate) fn is_file(&self) -> bool {
        matches!(self, Self::File { .. })
    }
}

/// Checks that `path` can be written as a new file: it is not a directory, its directory exists, and it
/// does not exist unless `force`.
///
/// # Errors
///
/// A usage error naming the path.
pub(crate) fn check_file(path: &Path, force: bool) -> anyhow::Result<()> {
    if path.is_dir() {
        return Err(usage(format!("{} is a directory; expected a file name", path.display())));
    }
    if path.exists() && !force {
        return Err(usage(format!("{} exists (use --force to replace it)", path.display())));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(usage(format!(
            "cannot write {}: directory {} does not exist",
            path.display(),
            parent.display()
        )));
    }
    Ok(())
}

/// An open estimate output.
pub(crate) enum Sink {
    /// CSV or JSON lines.
    Text(EstimateWriter),
    /// MCAP.
    Mcap(Box<McapWriter>),
}

impl Sink {
    /// Writes one estimate.
    pub(crate) fn write(&mut self, e: &SpeedEstimate) -> anyhow::Result<()> {
        match self {
            Self::Text(w) => w.write(e),
            Self::Mcap(w) => w.write(e),
        }
    }

    /// Writes the frame's point cloud where the format holds one (MCAP); `labels[i]` classifies
    /// `points[i]`.
    pub(crate) fn write_points(
        &mut self,
        stamp_s: f64,
        points: &[radartrack_core::Point],
        labels: &[radartrack_core::PointClass],
    ) -> anyhow::Result<()> {
        match self {
            Self::Text(_) => Ok(()),
            Self::Mcap(w) => w.write_points(stamp_s, points, labels),
        }
    }

    /// Flushes and gives a file its final name.
    pub(crate) fn finish(self) -> anyhow::Result<()> {
        match self {
            Self::Text(w) => w.finish(),
            Self::Mcap(w) => (*w).finish(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_extension_decides_and_format_must_agree() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.jsonl");
        assert!(matches!(
            Plan::new(Some(&p), None, false).unwrap(),
            Plan::File { kind: Kind::Jsonl, .. }
        ));
        assert!(Plan::new(Some(&p), Some(Format::Jsonl), false).is_ok());
        let err = Plan::new(Some(&p), Some(Format::Csv), false).unwrap_err().to_string();
        assert!(err.contains("contradicts"), "{err}");
        let err = Plan::new(Some(&dir.path().join("x.txt")), None, false).unwrap_err().to_string();
        assert!(err.contains(".csv, .jsonl or .mcap"), "{err}");
        assert!(matches!(Plan::new(None, None, false).unwrap(), Plan::Stdout(Format::Csv)));
    }

    #[test]
    fn an_existing_file_needs_force_and_a_directory_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.csv");
        std::fs::write(&p, "old").unwrap();
        assert!(check_file(&p, false).unwrap_err().to_string().contains("--force"));
        assert!(check_file(&p, true).is_ok());
        assert!(check_file(dir.path(), true).unwrap_err().to_string().contains("is a directory"));
        let missing = dir.path().join("no/such/x.csv");
        assert!(check_file(&missing, false).unwrap_err().to_string().contains("does not exist"));
    }
}
