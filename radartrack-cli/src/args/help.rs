//! Long help shared by the commands that write estimates: each output's axes, units and time base.
//! README.md's "Outputs: axes, units and time base" says the same at more length.

/// Appended to `estimate`, `demo` and `run --help`.
pub(crate) const OUTPUTS: &str = "\
Outputs (the --out file's extension decides: .csv, .jsonl, .mcap; --format only for standard output):
  Speeds are m/s, σ one standard deviation in m/s. Every speed is the platform's speed (≥ 0).
  heading_deg: direction of travel from the Doppler fit, degrees from the radar's boresight,
    positive to the right (kept from the last moving frame while the platform stands still).
  timestamp_s: Unix time in seconds of the frame as the host received it (a capture directory's
    frames.csv; a simulated capture is stamped with the time it was made); raw files and pcaps
    without a capture directory count from 0 at their first frame.
  .jsonl velocity_mps and velocity_covariance: the Doppler fit in the radar frame, [right, forward]
    (TI's x right, y forward), m/s and m²/s², row-major 2×2.
  .mcap: geometry_msgs/TwistWithCovarianceStamped in REP-103 axes (x forward, y left), frame_id
    \"radar\", stamped with timestamp_s; topics /radartrack/phase/twist (along the heading) and
    /radartrack/doppler/twist.
  complete=false: some of the frame's bytes were lost and zero-filled. Such a frame gets no Doppler
    speed (a zero chirp smears every Doppler bin); the phase speed is estimated from the frame's
    longest run of whole chirp loops when that run holds at least half the loops. estimate
    --allow-incomplete rebuilds the lost loops from their neighbours first, so both methods run.";
