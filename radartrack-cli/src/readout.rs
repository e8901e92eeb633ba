//! The live one-line readout of `demo` and `run`: on a terminal, one line on standard error rewritten
//! in place with the latest phase and Doppler speeds, their σ and the frame rate; nothing when standard
//! error is not a terminal (a pipe or a file gets no control characters).

use std::{
    io::{IsTerminal as _, Write as _},
    time::Instant,
};

use radartrack_core::SpeedEstimate;

/// Redraws at most this often, s (a 30 frames/s radar would otherwise flicker).
const REDRAW_S: f64 = 0.1;

/// The readout line, when standard error is a terminal.
pub(crate) struct Readout {
    started: Instant,
    last_drawn: Option<Instant>,
    frames: u64,
    drawn: bool,
}

impl Readout {
    /// A readout if standard error is a terminal, else `None`.
    pub(crate) fn on_terminal() -> Option<Self> {
        std::io::stderr().is_terminal().then(|| Self {
            started: Instant::now(),
            last_drawn: None,
            frames: 0,
            drawn: false,
        })
    }

    /// Shows `e` (and the frame rate so far).
    pub(crate) fn update(&mut self, e: &SpeedEstimate) {
        self.frames += 1;
        let now = Instant::now();
        if self.last_drawn.is_some_and(|t| now.duration_since(t).as_secs_f64() < REDRAW_S) {
            return;
        }
        self.last_drawn = Some(now);
        let elapsed_s = now.duration_since(self.started).as_secs_f64();
        let rate = if elapsed_s > 0.0 { self.frames as f64 / elapsed_s } else { 0.0 };
        let line = line(e, rate);
        // Erase the line, then draw: the terminal keeps one line however long the run.
        let mut err = std::io::stderr().lock();
        if write!(err, "\r\x1b[2K{line}").and_then(|()| err.flush()).is_ok() {
            self.drawn = true;
        }
    }

    /// Ends the line, so what follows starts on a fresh one.
    pub(crate) fn finish(self) {
        if self.drawn {
            let mut err = std::io::stderr().lock();
            let _ = writeln!(err);
        }
    }
}

/// One readout line (no control characters): speeds and σ in m/s with mm/s resolution.
pub(crate) fn line(e: &SpeedEstimate, frames_per_s: f64) -> String {
    let speed = |v: Option<f64>, sigma: Option<f64>| match (v, sigma) {
        (Some(v), Some(s)) => format!("{v:.3} ± {s:.3} m/s"),
        (Some(v), None) => format!("{v:.3} m/s"),
        _ => "—".to_owned(),
    };
    format!(
        "frame {}  phase {}  Doppler {}  {frames_per_s:.1} frames/s{}",
        e.frame,
        speed(e.phase_speed_mps, e.phase_sigma_mps),
        speed(e.doppler_speed_mps, e.doppler_sigma_mps),
        if e.complete { "" } else { "  (incomplete frame)" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_shows_both_speeds_with_their_sigma_in_mm_per_s() {
        let e = SpeedEstimate {
            frame: 7,
            phase_speed_mps: Some(0.300_42),
            phase_sigma_mps: Some(0.000_81),
            doppler_speed_mps: None,
            complete: true,
            ..SpeedEstimate::default()
        };
        assert_eq!(line(&e, 9.96), "frame 7  phase 0.300 ± 0.001 m/s  Doppler —  10.0 frames/s");
    }
}
