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
  complete=false: some of the frame's bytes were lost and zero-filled (estimate, run and demo alike).
    Such a frame is still estimated from its complete part, with no flag needed, when at most 40 % of
    its chirp loops lost bytes and no more than 4 consecutive loops were lost: the lost loops are
    rebuilt on the cubic through their whole neighbours and both methods run; the row keeps
    complete=false and each σ is widened by √(loops / whole loops). A frame that lost more gets no
    Doppler speed and reason frame_incomplete, and a phase speed only from a run of whole loops holding
    at least half the frame. At 1 % packet loss (some 15 of a frame's 1536 packets) every frame at
    0.5 m/s still gets both speeds within their σ; faster platforms get fewer (a quarter of the walk
    scene's frames at 0.2 to 1.5 m/s get none, three quarters of the fast scene's at 1 to 4 m/s:
    BENCHMARKS.md, \"Packet loss\").";
