//! `radartrack plot`: a picture of an estimates file: phase and Doppler speed against time with their
//! ±σ bands (and the ground truth of a simulated capture), above the static and dynamic point counts.
//!
//! Drawn with plotters, as SVG or PNG (by `--out`'s extension), the same picture in both. In the SVG
//! each series is one `<polyline>` (one per unbroken run: a frame without an estimate breaks the
//! line) in its own colour, each band one `<polygon>`; the legend names them. The PNG is an 8-bit RGB
//! image of `--size` pixels drawn by plotters' bitmap backend; its text is set in DejaVu Sans, a
//! subset embedded in the binary (`fonts/`), so no system font is needed at run time.

use std::{
    fs,
    path::{Path, PathBuf},
};

use anyhow::Context as _;
use clap::Args;
use plotters::{
    coord::Shift,
    prelude::{
        BLACK, BitMapBackend, ChartBuilder, Color as _, DashedLineSeries, DrawingArea,
        DrawingAreaErrorKind, DrawingBackend, FontStyle, IntoDrawingArea as _, LineSeries,
        PathElement, Polygon, RGBColor, SVGBackend, SeriesLabelPosition, WHITE,
    },
};

use crate::exit::usage;

/// Arguments of `radartrack plot`.
#[derive(Debug, Args)]
pub(crate) struct PlotArgs {
    /// Estimates from `radartrack estimate`, `run` or `demo` (.csv or .jsonl).
    #[arg(value_name = "ESTIMATES")]
    pub(crate) input: PathBuf,
    /// The picture to write: .svg (vector) or .png (8-bit RGB, --size pixels, text in an embedded font).
    #[arg(long, value_name = "FILE")]
    pub(crate) out: PathBuf,
    /// Ground truth to draw: a simulated capture directory or its truth.csv.
    #[arg(long, value_name = "PATH")]
    pub(crate) truth: Option<PathBuf>,
    /// Picture width and height in pixels.
    #[arg(long, default_value = "1200x800", value_name = "WxH", value_parser = parse_size)]
    pub(crate) size: (u32, u32),
    /// Overwrite --out if it exists.
    #[arg(long)]
    pub(crate) force: bool,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let parsed = s
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if (200..=8000).contains(&w) && (200..=8000).contains(&h) => Ok((w, h)),
        _ => Err(format!("expected WIDTHxHEIGHT in pixels, each 200 to 8000, got '{s}'")),
    }
}

/// The colours of the series (the dashboard's).
pub(crate) const PHASE: RGBColor = RGBColor(0x1f, 0x6f, 0xd1);
pub(crate) const DOPPLER: RGBColor = RGBColor(0xe0, 0x7b, 0x00);
pub(crate) const TRUTH: RGBColor = RGBColor(0x3a, 0x3a, 0x3a);
pub(crate) const STATIC: RGBColor = RGBColor(0x4d, 0x7e, 0xa8);
pub(crate) const DYNAMIC: RGBColor = RGBColor(0xd6, 0x2f, 0x2f);

/// One row of an estimates file.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Row {
    pub(crate) frame: u64,
    pub(crate) timestamp_s: f64,
    pub(crate) phase_mps: Option<f64>,
    pub(crate) doppler_mps: Option<f64>,
    pub(crate) phase_sigma_mps: Option<f64>,
    pub(crate) doppler_sigma_mps: Option<f64>,
    pub(crate) static_points: f64,
    pub(crate) dynamic_points: f64,
}

pub(crate) fn run(args: &PlotArgs) -> anyhow::Result<()> {
    let png =
        match args.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref()
        {
            Some("svg") => false,
            Some("png") => true,
            _ => {
                return Err(usage(format!(
                    "--out {}: expected a .svg or .png file name",
                    args.out.display()
                )));
            }
        };
    if args.out.is_dir() {
        return Err(usage(format!("--out {} is a directory, expected a file", args.out.display())));
    }
    if args.out.exists() && !args.force {
        return Err(usage(format!(
            "{} exists: refusing to overwrite it without --force",
            args.out.display()
        )));
    }
    let rows = read_estimates(&args.input)?;
    if rows.is_empty() {
        return Err(usage(format!("{}: no estimates to plot", args.input.display())));
    }
    let truth = match &args.truth {
        Some(path) => Some(read_truth(path)?),
        None => None,
    };
    let title =
        args.input.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let picture = if png {
        render_png(&rows, truth.as_deref(), &title, args.size)?
    } else {
        render_svg(&rows, truth.as_deref(), &title, args.size)?.into_bytes()
    };
    let mut partial = args.out.as_os_str().to_owned();
    partial.push(".partial");
    let partial = PathBuf::from(partial);
    fs::write(&partial, picture).with_context(|| format!("cannot write {}", partial.display()))?;
    fs::rename(&partial, &args.out).with_context(|| {
        format!("cannot rename {} to {}", partial.display(), args.out.display())
    })?;
    tracing::info!("{} frames plotted into {}", rows.len(), args.out.display());
    Ok(())
}

/// Reads a CSV (by its header's column names) or JSON-lines estimates file.
pub(crate) fn read_estimates(path: &Path) -> anyhow::Result<Vec<Row>> {
    let text = fs::read_to_string(path)
        .map_err(|e| usage(format!("cannot read estimates {}: {e}", path.display())))?;
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or_default();
    if first.trim_start().starts_with('{') {
        read_jsonl(path, &text)
    } else {
        read_csv(path, &text)
    }
}

fn read_csv(path: &Path, text: &str) -> anyhow::Result<Vec<Row>> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else { return Ok(Vec::new()) };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| names.iter().position(|n| *n == name);
    let (Some(frame), Some(time)) = (col("frame"), col("timestamp_s")) else {
        return Err(usage(format!(
            "{}: not an estimates CSV: the header needs frame and timestamp_s (radartrack estimate writes them)",
            path.display()
        )));
    };
    let [phase, doppler, phase_sigma, doppler_sigma, stat, dynamic] = [
        "phase_speed_mps",
        "doppler_speed_mps",
        "phase_sigma_mps",
        "doppler_sigma_mps",
        "static_points",
        "dynamic_points",
    ]
    .map(col);
    let mut rows = Vec::new();
    for (idx, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let bad = |what: &str| usage(format!("{} line {}: {what}", path.display(), idx + 1));
        let num = |c: Option<usize>| -> Result<Option<f64>, anyhow::Error> {
            match c.and_then(|c| fields.get(c)) {
                None | Some(&"") => Ok(None),
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(Some)
                    .ok_or_else(|| bad(&format!("'{v}' is not a number"))),
            }
        };
        let frame = fields
            .get(frame)
            .and_then(|v| v.parse::<u64>().ok())
            .ok_or_else(|| bad("the frame is not a whole number"))?;
        let timestamp_s = num(Some(time))?.ok_or_else(|| bad("no timestamp_s"))?;
        rows.push(Row {
            frame,
            timestamp_s,
            phase_mps: num(phase)?,
            doppler_mps: num(doppler)?,
            phase_sigma_mps: num(phase_sigma)?,
            doppler_sigma_mps: num(doppler_sigma)?,
            static_points: num(stat)?.unwrap_or(0.0),
            dynamic_points: num(dynamic)?.unwrap_or(0.0),
        });
    }
    Ok(rows)
}

fn read_jsonl(path: &Path, text: &str) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (idx, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let v: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| usage(format!("{} line {}: {e}", path.display(), idx + 1)))?;
        let f = |k: &str| v.get(k).and_then(serde_json::Value::as_f64).filter(|x| x.is_finite());
        let frame = v.get("frame").and_then(serde_json::Value::as_u64).ok_or_else(|| {
            usage(format!("{} line {}: no frame number", path.display(), idx + 1))
        })?;
        rows.push(Row {
            frame,
            timestamp_s: f("timestamp_s").ok_or_else(|| {
                usage(format!("{} line {}: no timestamp_s", path.display(), idx + 1))
            })?,
            phase_mps: f("phase_speed_mps"),
            doppler_mps: f("doppler_speed_mps"),
            phase_sigma_mps: f("phase_sigma_mps"),
            doppler_sigma_mps: f("doppler_sigma_mps"),
            static_points: f("static_points").unwrap_or(0.0),
            dynamic_points: f("dynamic_points").unwrap_or(0.0),
        });
    }
    Ok(rows)
}

/// Reads `truth.csv` (`frame,timestamp_s,speed_mps,…`), or the one in a capture directory: (frame, speed).
pub(crate) fn read_truth(path: &Path) -> anyhow::Result<Vec<(u64, f64)>> {
    let file = if path.is_dir() { path.join("truth.csv") } else { path.to_path_buf() };
    let text = fs::read_to_string(&file)
        .map_err(|e| usage(format!("cannot read ground truth {}: {e}", file.display())))?;
    let mut lines = text.lines().enumerate();
    let header = lines.next().map(|(_, h)| h).unwrap_or_default();
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let (Some(frame), Some(speed)) =
        (names.iter().position(|n| *n == "frame"), names.iter().position(|n| *n == "speed_mps"))
    else {
        return Err(usage(format!(
            "{}: not a truth.csv: the header needs frame and speed_mps",
            file.display()
        )));
    };
    let mut truth = Vec::new();
    for (idx, line) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split(',').collect();
        let parsed = fields
            .get(frame)
            .and_then(|f| f.trim().parse::<u64>().ok())
            .zip(fields.get(speed).and_then(|s| s.trim().parse::<f64>().ok()));
        let Some(pair) = parsed else {
            return Err(usage(format!(
                "{} line {}: expected frame and speed",
                file.display(),
                idx + 1
            )));
        };
        truth.push(pair);
    }
    Ok(truth)
}

/// A speed of a row (`None`: no estimate).
type Value<'a> = dyn Fn(&Row) -> Option<f64> + 'a;

/// Runs of consecutive points where `value` is present.
fn runs(rows: &[Row], value: impl Fn(&Row) -> Option<f64>) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current = Vec::new();
    for r in rows {
        match value(r) {
            Some(v) => current.push((r.timestamp_s, v)),
            None if !current.is_empty() => out.push(std::mem::take(&mut current)),
            None => {}
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The ±σ band around a series: one closed outline per run.
fn bands(
    rows: &[Row],
    value: impl Fn(&Row) -> Option<f64>,
    sigma: impl Fn(&Row) -> Option<f64>,
) -> Vec<Vec<(f64, f64)>> {
    let both = |r: &Row| value(r).zip(sigma(r));
    let mut out = Vec::new();
    for run in runs(rows, |r| both(r).map(|(v, s)| v + s)) {
        let first = run[0].0;
        let lower: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.timestamp_s >= first && r.timestamp_s <= run[run.len() - 1].0)
            .filter_map(|r| both(r).map(|(v, s)| (r.timestamp_s, v - s)))
            .rev()
            .collect();
        let mut outline = run;
        outline.extend(lower);
        out.push(outline);
    }
    out
}

fn draw_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow::anyhow!("cannot draw the plot: {e}")
}

/// DejaVu Sans (Bitstream Vera licence, `fonts/LICENSE-DejaVu.txt`), cut to Latin-1, Greek and
/// the punctuation and maths signs the labels use; `fonts/README.md` has the command.
static FONT: &[u8] = include_bytes!("../../fonts/DejaVuSans-subset.ttf");

/// Registers the embedded font as plotters' "sans-serif" (once): both backends lay text out with it.
fn register_font() -> anyhow::Result<()> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    anyhow::ensure!(ok, "cannot draw the plot: the embedded font does not parse");
    Ok(())
}

/// Draws the whole picture (speeds above, point counts below) on `root`.
fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[Row],
    truth: Option<&[(u64, f64)]>,
    title: &str,
    size: (u32, u32),
) -> anyhow::Result<()> {
    register_font()?;
    root.fill(&WHITE).map_err(draw_err)?;
    let (top, bottom) = root.split_vertically(size.1 * 62 / 100);
    draw_speeds(&top, rows, truth, title)?;
    draw_points(&bottom, rows)?;
    root.present().map_err(draw_err)
}

/// The SVG text of the picture.
pub(crate) fn render_svg(
    rows: &[Row],
    truth: Option<&[(u64, f64)]>,
    title: &str,
    size: (u32, u32),
) -> anyhow::Result<String> {
    let mut svg = String::new();
    render(&SVGBackend::with_string(&mut svg, size).into_drawing_area(), rows, truth, title, size)?;
    Ok(svg)
}

/// The PNG file of the picture: 8-bit RGB, `size` pixels.
pub(crate) fn render_png(
    rows: &[Row],
    truth: Option<&[(u64, f64)]>,
    title: &str,
    size: (u32, u32),
) -> anyhow::Result<Vec<u8>> {
    let (w, h) = size;
    let mut rgb = vec![0_u8; w as usize * h as usize * 3];
    render(
        &BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(),
        rows,
        truth,
        title,
        size,
    )?;
    let mut file = Vec::new();
    let mut encoder = png::Encoder::new(&mut file, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let encode = |e: png::EncodingError| anyhow::anyhow!("cannot encode the PNG: {e}");
    let mut writer = encoder.write_header().map_err(encode)?;
    writer.write_image_data(&rgb).map_err(encode)?;
    writer.finish().map_err(encode)?;
    Ok(file)
}

fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    (lo - pad, hi + pad)
}

fn draw_speeds<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rows: &[Row],
    truth: Option<&[(u64, f64)]>,
    title: &str,
) -> anyhow::Result<()> {
    let by_frame: std::collections::HashMap<u64, f64> =
        truth.unwrap_or_default().iter().copied().collect();
    let truth_of = |r: &Row| by_frame.get(&r.frame).copied();
    let (t0, t1) = span(rows.iter().map(|r| r.timestamp_s));
    let values = rows.iter().flat_map(|r| {
        [
            r.phase_mps.map(|v| v + r.phase_sigma_mps.unwrap_or(0.0)),
            r.phase_mps.map(|v| v - r.phase_sigma_mps.unwrap_or(0.0)),
            r.doppler_mps.map(|v| v + r.doppler_sigma_mps.unwrap_or(0.0)),
            r.doppler_mps.map(|v| v - r.doppler_sigma_mps.unwrap_or(0.0)),
            truth_of(r),
        ]
        .into_iter()
        .flatten()
    });
    let (v0, v1) = span(values);
    let mut chart = ChartBuilder::on(area)
        .caption(format!("speed against time: {title}"), ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, v0..v1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("speed (m/s)")
        .light_line_style(WHITE)
        .draw()
        .map_err(draw_err)?;
    for (color, value, sigma) in [
        (
            PHASE,
            (|r: &Row| r.phase_mps) as fn(&Row) -> Option<f64>,
            (|r: &Row| r.phase_sigma_mps) as fn(&Row) -> Option<f64>,
        ),
        (DOPPLER, |r: &Row| r.doppler_mps, |r: &Row| r.doppler_sigma_mps),
    ] {
        for outline in bands(rows, value, sigma) {
            chart
                .draw_series(std::iter::once(Polygon::new(outline, color.mix(0.18).filled())))
                .map_err(draw_err)?;
        }
    }
    let series: [(&str, RGBColor, Box<Value<'_>>); 3] = [
        ("Doppler ± σ", DOPPLER, Box::new(|r: &Row| r.doppler_mps)),
        ("phase (RadarTrack) ± σ", PHASE, Box::new(|r: &Row| r.phase_mps)),
        ("ground truth", TRUTH, Box::new(truth_of)),
    ];
    for (label, color, value) in series {
        let mut labelled = false;
        for run in runs(rows, &value) {
            // The truth dashed on top, so that a method that follows it stays visible beneath.
            let drawn = if color == TRUTH {
                chart.draw_series(DashedLineSeries::new(run, 8, 5, color.stroke_width(2)))
            } else {
                chart.draw_series(LineSeries::new(run, color.stroke_width(2)))
            }
            .map_err(draw_err)?;
            if !labelled {
                drawn.label(label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
                });
                labelled = true;
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

fn draw_points<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rows: &[Row],
) -> anyhow::Result<()> {
    let (t0, t1) = span(rows.iter().map(|r| r.timestamp_s));
    let top = rows.iter().map(|r| r.static_points.max(r.dynamic_points)).fold(1.0, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption("reflectors per frame", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, 0.0..top * 1.1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("points")
        .light_line_style(WHITE)
        .draw()
        .map_err(draw_err)?;
    for (label, color, value) in [
        ("static points", STATIC, (|r: &Row| r.static_points) as fn(&Row) -> f64),
        ("dynamic points", DYNAMIC, |r: &Row| r.dynamic_points),
    ] {
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r.timestamp_s, value(r))),
                color.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_csv_by_column_name_with_empty_fields_as_absent() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.csv");
        fs::write(&p, "frame,timestamp_s,phase_speed_mps,doppler_speed_mps,heading_deg,phase_sigma_mps,doppler_sigma_mps,static_points,dynamic_points,complete\n0,0.000000,0.010000,,,0.001,,12,1,true\n").unwrap();
        let rows = read_estimates(&p).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].phase_mps, Some(0.01));
        assert_eq!(rows[0].doppler_mps, None);
        assert!((rows[0].static_points - 12.0).abs() < 1e-12);
    }

    #[test]
    fn a_missing_estimate_breaks_the_line() {
        let row =
            |frame, v| Row { frame, timestamp_s: frame as f64, phase_mps: v, ..Row::default() };
        let rows = [row(0, Some(1.0)), row(1, None), row(2, Some(2.0)), row(3, Some(3.0))];
        let r = runs(&rows, |r| r.phase_mps);
        assert_eq!(r, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
