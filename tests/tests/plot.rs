//! `radartrack plot`: the SVG of an estimates file, read back and checked series by series, and the
//! PNG, decoded and checked pixel by pixel.

use std::{fs, path::Path};

use crate::util::{assert_one_line_error, run, stderr};

/// The series colours `radartrack plot` documents (the dashboard's).
const PHASE: &str = "#1F6FD1";
const DOPPLER: &str = "#E07B00";
const TRUTH: &str = "#3A3A3A";
const STATIC: &str = "#4D7EA8";
const DYNAMIC: &str = "#D62F2F";

/// Every `<polyline>` of `svg` drawn in `stroke`, as its points.
fn polylines(svg: &str, stroke: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polyline")
        .skip(1)
        .filter_map(|rest| {
            let tag = &rest[..rest.find('>').unwrap()];
            if !tag.contains(&format!("stroke=\"{stroke}\"")) {
                return None;
            }
            let points = tag.split("points=\"").nth(1)?.split('"').next()?;
            Some(
                points
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect(),
            )
        })
        .collect()
}

/// The longest polyline in `stroke` (the series; the legend's sample has two points).
fn series(svg: &str, stroke: &str) -> Vec<(f64, f64)> {
    polylines(svg, stroke).into_iter().max_by_key(Vec::len).unwrap_or_default()
}

fn estimates(dir: &Path, frames: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let sim = dir.join("sim");
    let res =
        run(&["simulate", "--scene", "crawl", "--out", sim.to_str().unwrap(), "--frames", frames]);
    assert!(res.status.success(), "{}", stderr(&res));
    let est = dir.join("est.csv");
    let res = run(&["estimate", sim.to_str().unwrap(), "--out", est.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    (sim, est)
}

/// `radartrack plot EST --out OUT --truth TRUTH`, which must succeed.
fn plot_with_truth(est: &Path, out: &Path, truth: &Path) {
    let res = run(&[
        "plot",
        est.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
}

#[test]
fn plot_draws_both_speeds_the_truth_and_the_point_counts_as_svg() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, est) = estimates(dir.path(), "12");
    let svg_path = dir.path().join("speeds.svg");
    plot_with_truth(&est, &svg_path, &sim);
    let svg = fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "a whole SVG");
    let csv = fs::read_to_string(&est).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 12);
    let phase_n = rows.iter().filter(|r| !r[2].is_empty()).count();
    let doppler_n = rows.iter().filter(|r| !r[3].is_empty()).count();
    assert!(phase_n >= 10 && doppler_n >= 10, "{csv}");

    let phase = series(&svg, PHASE);
    let doppler = series(&svg, DOPPLER);
    assert_eq!(phase.len(), phase_n, "one phase point per phase estimate");
    assert_eq!(doppler.len(), doppler_n, "one Doppler point per Doppler estimate");
    // The crawl speeds up (5 to 40 mm/s): both lines climb, i.e. the SVG y falls, left to right.
    for line in [&phase, &doppler] {
        assert!(line.windows(2).all(|w| w[1].0 > w[0].0), "time runs left to right");
        assert!(line.last().unwrap().1 < line[0].1, "speed rises: {line:?}");
    }
    // The truth is drawn (dashed: many short polylines), and both point counts below the speeds.
    assert!(polylines(&svg, TRUTH).len() > 2, "the truth is drawn");
    let stat = series(&svg, STATIC);
    let dynamic = series(&svg, DYNAMIC);
    assert_eq!((stat.len(), dynamic.len()), (12, 12));
    assert!(
        stat[0].1 > phase.iter().map(|p| p.1).fold(0.0, f64::max),
        "the counts are the lower panel"
    );
    // The σ bands are filled polygons in the series' colours.
    assert!(svg.contains("<polygon") && svg.contains(&format!("fill=\"{PHASE}\"")), "phase band");
    assert!(svg.contains(&format!("fill=\"{DOPPLER}\"")), "Doppler band");
    for label in [
        "phase (RadarTrack) ± σ",
        "Doppler ± σ",
        "ground truth",
        "static points",
        "dynamic points",
        "time (s)",
        "speed (m/s)",
    ] {
        assert!(svg.contains(label), "legend or axis '{label}' missing");
    }
}

#[test]
fn plot_reads_json_lines_and_refuses_other_formats_and_an_existing_output() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, _) = estimates(dir.path(), "6");
    let res = run(&["estimate", sim.to_str().unwrap(), "--format", "jsonl"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let jsonl = dir.path().join("est.jsonl");
    fs::write(&jsonl, &res.stdout).unwrap();
    let svg_path = dir.path().join("j.svg");
    let res = run(&["plot", jsonl.to_str().unwrap(), "--out", svg_path.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let svg = fs::read_to_string(&svg_path).unwrap();
    assert_eq!(series(&svg, STATIC).len(), 6);
    assert!(series(&svg, PHASE).len() >= 5);
    assert!(polylines(&svg, TRUTH).is_empty(), "no truth without --truth");

    let again = run(&["plot", jsonl.to_str().unwrap(), "--out", svg_path.to_str().unwrap()]);
    assert_one_line_error(&again, 2, "--force");
    let gif = dir.path().join("x.gif");
    let res = run(&["plot", jsonl.to_str().unwrap(), "--out", gif.to_str().unwrap()]);
    assert_one_line_error(&res, 2, ".svg or .png");
    assert!(!gif.exists());
    let bad = dir.path().join("bad.csv");
    fs::write(&bad, "a,b\n1,2\n").unwrap();
    let res =
        run(&["plot", bad.to_str().unwrap(), "--out", dir.path().join("b.svg").to_str().unwrap()]);
    assert_one_line_error(&res, 2, "timestamp_s");
}

/// A decoded 8-bit RGB PNG.
struct Image {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn decode(path: &Path) -> Self {
        let decoder = png::Decoder::new(std::io::BufReader::new(fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!(
            (info.color_type, info.bit_depth),
            (png::ColorType::Rgb, png::BitDepth::Eight),
            "8-bit RGB as documented"
        );
        rgb.truncate(info.buffer_size());
        Self { width: info.width as usize, height: info.height as usize, rgb }
    }

    fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let i = (y * self.width + x) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The (x, y) of every pixel of exactly `color` within x in `xs`, y in `ys`.
    fn find(
        &self,
        color: [u8; 3],
        xs: std::ops::Range<usize>,
        ys: std::ops::Range<usize>,
    ) -> Vec<(usize, usize)> {
        ys.flat_map(|y| xs.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| self.pixel(x, y) == color)
            .collect()
    }
}

fn rgb(hex: &str) -> [u8; 3] {
    let v = u32::from_str_radix(hex.trim_start_matches('#'), 16).unwrap();
    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
}

/// How many distinct columns hold a pixel, and the median row.
fn columns_and_median_row(pixels: &[(usize, usize)]) -> (usize, usize) {
    let mut xs: Vec<usize> = pixels.iter().map(|p| p.0).collect();
    xs.sort_unstable();
    xs.dedup();
    let mut ys: Vec<usize> = pixels.iter().map(|p| p.1).collect();
    ys.sort_unstable();
    (xs.len(), ys.get(ys.len() / 2).copied().unwrap_or(0))
}

#[test]
fn plot_draws_both_speeds_the_truth_and_the_point_counts_as_png() {
    let dir = tempfile::tempdir().unwrap();
    // Three levels far apart, so that no series hides another: phase ~1 m/s, truth 1.5, Doppler 2
    // (one frame without a Doppler estimate); 10 static and 3 dynamic points.
    let mut csv = String::from(
        "frame,timestamp_s,phase_speed_mps,doppler_speed_mps,phase_sigma_mps,doppler_sigma_mps,static_points,dynamic_points\n",
    );
    let mut truth = String::from("frame,timestamp_s,speed_mps\n");
    for i in 0..20 {
        let t = f64::from(i) * 0.1;
        let doppler = if i == 7 { String::new() } else { "2.0".into() };
        csv += &format!("{i},{t},{},{doppler},0.05,0.1,10,3\n", 1.0 + 0.01 * f64::from(i));
        truth += &format!("{i},{t},1.5\n");
    }
    let est = dir.path().join("est.csv");
    fs::write(&est, csv).unwrap();
    let truth_path = dir.path().join("truth.csv");
    fs::write(&truth_path, truth).unwrap();
    let png_path = dir.path().join("speeds.png");
    plot_with_truth(&est, &png_path, &truth_path);
    let img = Image::decode(&png_path);
    assert_eq!((img.width, img.height), (1200, 800), "the documented default --size");

    // The speeds panel is the top 62 %; its right 60 % is clear of the legend (upper left).
    let split = img.height * 62 / 100;
    let (xs, top) = (img.width * 2 / 5..img.width, 0..split);
    let phase = img.find(rgb(PHASE), xs.clone(), top.clone());
    let doppler = img.find(rgb(DOPPLER), xs.clone(), top.clone());
    let truth = img.find(rgb(TRUTH), xs.clone(), top.clone());
    let (phase_cols, phase_row) = columns_and_median_row(&phase);
    let (doppler_cols, doppler_row) = columns_and_median_row(&doppler);
    let (truth_cols, truth_row) = columns_and_median_row(&truth);
    // The series span most of the columns (the truth is dashed, and Doppler has one gap).
    let span = xs.len();
    assert!(phase_cols > span * 8 / 10, "phase line drawn: {phase_cols} of {span} columns");
    assert!(doppler_cols > span * 7 / 10, "Doppler line drawn: {doppler_cols} of {span} columns");
    assert!(truth_cols > span * 4 / 10, "truth drawn dashed: {truth_cols} of {span} columns");
    // Faster is higher in the picture: Doppler (2) above the truth (1.5) above phase (1).
    assert!(
        doppler_row < truth_row && truth_row < phase_row,
        "{doppler_row} {truth_row} {phase_row}"
    );
    // The σ bands: the series' colour at 18 % over white, beside each line.
    let tint = |c: [u8; 3]| c.map(|v| (255.0 * 0.82 + f64::from(v) * 0.18).round() as i32);
    for (name, color, row) in [("phase", PHASE, phase_row), ("Doppler", DOPPLER, doppler_row)] {
        let want = tint(rgb(color));
        let band = (row.saturating_sub(40)..(row + 40).min(split))
            .filter(|&y| {
                let p = img.pixel(img.width * 3 / 4, y);
                p.iter().zip(want).all(|(&v, w)| (i32::from(v) - w).abs() <= 2)
            })
            .count();
        assert!(band >= 3, "{name} σ band beside its line: {band} rows");
    }
    // The point counts below: static (10) above dynamic (3), both across the panel.
    let bottom = split..img.height;
    let (static_cols, static_row) =
        columns_and_median_row(&img.find(rgb(STATIC), xs.clone(), bottom.clone()));
    let (dynamic_cols, dynamic_row) =
        columns_and_median_row(&img.find(rgb(DYNAMIC), xs.clone(), bottom));
    assert!(static_cols > span * 8 / 10 && dynamic_cols > span * 8 / 10, "both counts drawn");
    assert!(static_row < dynamic_row, "more static points: higher");
    // Text is drawn with the embedded font: the caption, centred above the speeds, is not blank.
    let caption = (0..30)
        .flat_map(|y| (img.width / 3..img.width * 2 / 3).map(move |x| (x, y)))
        .filter(|&(x, y)| img.pixel(x, y).iter().all(|&v| v < 128))
        .count();
    assert!(caption > 100, "caption text drawn: {caption} dark pixels");

    // --size sets the picture's size.
    let small = dir.path().join("small.png");
    let res = run(&[
        "plot",
        est.to_str().unwrap(),
        "--out",
        small.to_str().unwrap(),
        "--size",
        "640x480",
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let img = Image::decode(&small);
    assert_eq!((img.width, img.height), (640, 480));
    assert!(!img.find(rgb(PHASE), 0..640, 0..480 * 62 / 100).is_empty());
    // Without --truth no truth line (an anti-aliased glyph may hit its grey in a pixel or two).
    let grey = columns_and_median_row(&img.find(rgb(TRUTH), 320..640, 0..480 * 62 / 100)).0;
    assert!(grey < 5, "no truth without --truth: {grey} columns");
}

#[test]
fn plot_draws_a_simulated_capture_as_png() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, est) = estimates(dir.path(), "8");
    let png_path = dir.path().join("speeds.PNG");
    plot_with_truth(&est, &png_path, &sim);
    let img = Image::decode(&png_path);
    assert_eq!((img.width, img.height), (1200, 800));
    let split = img.height * 62 / 100;
    for (name, color) in [("phase", PHASE), ("truth", TRUTH)] {
        let found = img.find(rgb(color), img.width * 2 / 5..img.width, 0..split);
        assert!(columns_and_median_row(&found).0 > 100, "{name} drawn");
    }
    assert!(!img.find(rgb(STATIC), 0..img.width, split..img.height).is_empty(), "counts drawn");
}
