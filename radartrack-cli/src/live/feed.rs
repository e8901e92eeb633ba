//! The dashboard's side of the live loop: what the page shows of a frame, and the thread that
//! turns it into an event and publishes it.
//!
//! # Design
//!
//! The loop copies a frame's figures into a [`DashboardFrame`] (the estimate, the point cloud, the
//! range profile: a few kilobytes, into buffers reused from frame to frame) and hands it to
//! [`DashboardFeed::offer`], which takes a lock held only for a swap and never waits for the
//! dashboard. The feed's own thread serialises the event (a few hundred microseconds per frame,
//! most of it the cloud and the profile as JSON) and publishes it. So neither the serialisation nor
//! the dashboard's locks are on the pipeline thread between a frame and the next one's estimate
//! (issue 15).
//!
//! At most [`MAX_PENDING`] frames wait (3.2 s at 10 frames/s): a busy machine that holds the feed's
//! thread back for a frame or two (seen under a full test run) delays the page, not the estimate, and
//! the page still gets every frame, which it plots and records. Beyond that the oldest waiting frame
//! is dropped, counted, and never published: the queue is bounded, and a page that cannot keep up
//! gets the newest frames rather than ever later ones.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use anyhow::Context as _;
use radartrack_core::{Point, PointClass, SpeedEstimate};

use crate::{dashboard::Dashboard, sink::json_record};

/// Where the feed's events go: the dashboard, or a test's recorder.
pub(crate) trait Publish: Send + 'static {
    /// Publishes one event, a JSON object.
    fn publish(&mut self, event: &str);
}

impl Publish for Dashboard {
    fn publish(&mut self, event: &str) {
        Dashboard::publish(self, event);
    }
}

/// What the page shows of one frame; see the event fields in [`crate::dashboard`].
#[derive(Debug, Default, Clone)]
pub(crate) struct DashboardFrame {
    pub(crate) estimate: SpeedEstimate,
    pub(crate) points: Vec<Point>,
    /// The class of each point, in the order of `points` (missing ones count as gated).
    pub(crate) labels: Vec<PointClass>,
    /// Power per range bin, linear.
    pub(crate) range_profile: Vec<f32>,
    pub(crate) range_bin_m: f64,
    pub(crate) truth_speed_mps: Option<f64>,
    /// Latency of this frame's estimate, ms; `None` is sent as `null`.
    pub(crate) latency_ms: Option<f64>,
    /// Frames and incomplete frames so far.
    pub(crate) frames: u64,
    pub(crate) incomplete_frames: u64,
    /// Gaps in the card's byte stream and frames the capture dropped, so far.
    pub(crate) packets_lost: u64,
    pub(crate) frames_dropped: u64,
    /// Frames this feed dropped unpublished so far (set by the feed's thread as it publishes), so
    /// the page can tell a frame the program reported dropping from one lost on the way to it.
    pub(crate) updates_dropped: u64,
    /// Overrides the estimate's timestamp: the page plots against time since the run started.
    pub(crate) timestamp_s: Option<f64>,
    /// The configuration's Doppler bin, shown beside the speeds.
    pub(crate) doppler_bin_mps: Option<f64>,
    /// The scene being played and what to look for (demo only).
    pub(crate) scene: Option<(String, String)>,
}

impl DashboardFrame {
    /// Copies the pipeline's cloud, labels and range profile of the frame just processed,
    /// reusing this frame's buffers.
    pub(crate) fn copy_pipeline(&mut self, pipeline: &radartrack_core::Pipeline) {
        copy_into(&mut self.points, pipeline.points());
        copy_into(&mut self.labels, pipeline.labels());
        copy_into(&mut self.range_profile, pipeline.range_profile());
        self.range_bin_m = pipeline.range_bin_m();
    }

    /// Sets the scene, reusing the strings' buffers.
    pub(crate) fn set_scene(&mut self, scene: Option<(&str, &str)>) {
        match (scene, &mut self.scene) {
            (Some((name, note)), Some((n, d))) => {
                name.clone_into(n);
                note.clone_into(d);
            }
            (Some((name, note)), None) => self.scene = Some((name.to_owned(), note.to_owned())),
            (None, _) => self.scene = None,
        }
    }

    /// The event: the JSON-lines fields plus what the page draws.
    pub(crate) fn event(&self) -> serde_json::Value {
        let mut v = json_record(&self.estimate);
        let profile_db: Vec<f64> = self
            .range_profile
            .iter()
            .map(|&p| (10.0 * f64::from(p.max(1e-12)).log10() * 10.0).round() / 10.0)
            .collect();
        let points: Vec<serde_json::Value> = self
            .points
            .iter()
            .zip(self.labels.iter().chain(std::iter::repeat(&PointClass::Gated)))
            .map(|(p, class)| {
                serde_json::json!({
                    "x_m": p.x_m(),
                    "y_m": p.y_m(),
                    "v_mps": p.radial_velocity_mps,
                    "static": *class == PointClass::Static,
                })
            })
            .collect();
        v["truth_speed_mps"] = self.truth_speed_mps.map_or(serde_json::Value::Null, Into::into);
        v["latency_ms"] = self.latency_ms.map_or(serde_json::Value::Null, Into::into);
        v["range_profile_db"] = profile_db.into();
        v["range_bin_m"] = self.range_bin_m.into();
        v["points"] = points.into();
        v["stats"] = serde_json::json!({
            "frames": self.frames,
            "incomplete_frames": self.incomplete_frames,
            "packets_lost": self.packets_lost,
            "frames_dropped": self.frames_dropped,
            "updates_dropped": self.updates_dropped,
        });
        if let Some(t) = self.timestamp_s {
            v["timestamp_s"] = t.into();
        }
        if let Some(bin) = self.doppler_bin_mps {
            v["doppler_bin_mps"] = bin.into();
        }
        if let Some((name, note)) = &self.scene {
            v["scene"] = name.as_str().into();
            v["scene_note"] = note.as_str().into();
        }
        v
    }
}

/// Replaces `dst`'s contents with `src`'s, keeping its buffer.
fn copy_into<T: Copy>(dst: &mut Vec<T>, src: &[T]) {
    dst.clear();
    dst.extend_from_slice(src);
}

/// The most frames that wait for the feed's thread; see the [module docs](self).
pub(crate) const MAX_PENDING: usize = 32;

/// What the feed did, for the closing log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct FeedStats {
    /// Frames published.
    pub(crate) published: u64,
    /// Frames dropped unpublished, the oldest waiting when [`MAX_PENDING`] were.
    pub(crate) dropped: u64,
}

#[derive(Default)]
struct Slot {
    /// Frames not yet taken by the feed's thread, oldest first, at most [`MAX_PENDING`].
    pending: VecDeque<DashboardFrame>,
    /// Published or dropped frames whose buffers the loop fills next.
    spare: Vec<DashboardFrame>,
    closed: bool,
    stats: FeedStats,
}

#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    ready: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // Every mutation is one assignment: the slot is consistent even after a panic.
        self.slot.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Publishes frames on a thread of its own; see the [module docs](self).
pub(crate) struct DashboardFeed<P: Publish> {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<P>>,
}

impl<P: Publish> DashboardFeed<P> {
    /// Starts the feed's thread, which publishes to `publisher`.
    ///
    /// # Errors
    ///
    /// When the thread cannot be started.
    pub(crate) fn start(publisher: P) -> anyhow::Result<Self> {
        let shared = Arc::new(Shared::default());
        let thread = {
            let shared = Arc::clone(&shared);
            std::thread::Builder::new()
                .name("dashboard-feed".into())
                .spawn(move || feed(&shared, publisher))
                .context("cannot start the dashboard's feed thread")?
        };
        Ok(Self { shared, thread: Some(thread) })
    }

    /// A frame to fill: the buffers of an earlier one when there is one.
    pub(crate) fn frame(&self) -> DashboardFrame {
        self.shared.lock().spare.pop().unwrap_or_default()
    }

    /// Hands `frame` to the feed's thread and returns at once. With [`MAX_PENDING`] frames waiting
    /// already, the oldest is dropped (and counted).
    pub(crate) fn offer(&self, frame: DashboardFrame) {
        let mut slot = self.shared.lock();
        slot.pending.push_back(frame);
        if slot.pending.len() > MAX_PENDING
            && let Some(old) = slot.pending.pop_front()
        {
            slot.stats.dropped += 1;
            slot.spare.push(old);
        }
        drop(slot);
        self.shared.ready.notify_one();
    }

    /// Publishes the frames still waiting, stops the thread and gives the publisher back.
    pub(crate) fn finish(mut self) -> (Option<P>, FeedStats) {
        let publisher = self.stop();
        (publisher, self.shared.lock().stats)
    }

    fn stop(&mut self) -> Option<P> {
        self.shared.lock().closed = true;
        self.shared.ready.notify_one();
        // A panic on the feed's thread has been reported by the panic hook already.
        self.thread.take().and_then(|t| t.join().ok())
    }
}

impl<P: Publish> Drop for DashboardFeed<P> {
    fn drop(&mut self) {
        drop(self.stop());
    }
}

/// The feed's thread: takes the oldest waiting frame, publishes it, until closed with nothing waiting.
fn feed<P: Publish>(shared: &Shared, mut publisher: P) -> P {
    loop {
        let frame = {
            let mut slot = shared.lock();
            loop {
                if let Some(mut frame) = slot.pending.pop_front() {
                    frame.updates_dropped = slot.stats.dropped;
                    break Some(frame);
                }
                if slot.closed {
                    break None;
                }
                slot = shared.ready.wait(slot).unwrap_or_else(PoisonError::into_inner);
            }
        };
        let Some(frame) = frame else { return publisher };
        publisher.publish(&frame.event().to_string());
        let mut slot = shared.lock();
        slot.stats.published += 1;
        if slot.spare.len() <= MAX_PENDING {
            slot.spare.push(frame);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::mpsc::{self, Receiver, Sender};

    use super::*;

    /// Records the frame numbers it publishes; with a gate, each publish first waits for a go.
    struct Recorder {
        published: Vec<u64>,
        /// Each published event's `stats.updates_dropped`.
        updates_dropped: Vec<u64>,
        entered: Option<Sender<u64>>,
        gate: Option<Receiver<()>>,
    }

    impl Recorder {
        fn new() -> Self {
            Self { published: Vec::new(), updates_dropped: Vec::new(), entered: None, gate: None }
        }
    }

    impl Publish for Recorder {
        fn publish(&mut self, event: &str) {
            let v: serde_json::Value = serde_json::from_str(event).expect("the event is JSON");
            let frame = v["frame"].as_u64().expect("the event has its frame");
            if let Some(entered) = &self.entered {
                let _ = entered.send(frame);
            }
            if let Some(gate) = &self.gate {
                let _ = gate.recv();
            }
            self.published.push(frame);
            self.updates_dropped.push(v["stats"]["updates_dropped"].as_u64().expect("a count"));
        }
    }

    fn frame_no(feed: &DashboardFeed<Recorder>, n: u64) -> DashboardFrame {
        let mut f = feed.frame();
        f.estimate.frame = n;
        f
    }

    #[test]
    fn issue_15_a_stalled_publisher_never_holds_up_offer_and_at_most_max_pending_frames_wait() {
        let (entered_tx, entered) = mpsc::channel();
        let (go, gate) = mpsc::channel();
        let recorder = Recorder { entered: Some(entered_tx), gate: Some(gate), ..Recorder::new() };
        let feed = DashboardFeed::start(recorder).unwrap();
        feed.offer(frame_no(&feed, 0));
        // The feed's thread is now inside publish, stalled until `go`.
        assert_eq!(entered.recv().unwrap(), 0);
        // Were `offer` waiting for the publisher, this loop would never end (nothing sends `go` yet).
        for n in 1..=100 {
            feed.offer(frame_no(&feed, n));
        }
        // Let every publish through; closing publishes the frames still waiting.
        drop(entered);
        for _ in 0..=MAX_PENDING {
            go.send(()).unwrap();
        }
        let (recorder, stats) = feed.finish();
        let newest = (101 - MAX_PENDING as u64..=100).collect::<Vec<_>>();
        let recorder = recorder.unwrap();
        let published = recorder.published;
        assert_eq!(published[0], 0);
        assert_eq!(published[1..], newest[..], "the oldest waiting frames are dropped");
        let dropped = 100 - MAX_PENDING as u64;
        assert_eq!(stats, FeedStats { published: 1 + MAX_PENDING as u64, dropped });
        // Each event says how many were dropped before it: the page accounts for the gap.
        assert_eq!(recorder.updates_dropped[0], 0);
        assert!(
            recorder.updates_dropped[1..].iter().all(|&d| d == dropped),
            "{:?}",
            recorder.updates_dropped
        );
    }

    #[test]
    fn every_frame_is_published_in_order_when_the_publisher_keeps_up() {
        let (entered_tx, entered) = mpsc::channel();
        let recorder = Recorder { entered: Some(entered_tx), ..Recorder::new() };
        let feed = DashboardFeed::start(recorder).unwrap();
        for n in 0..20 {
            feed.offer(frame_no(&feed, n));
            // The next frame is offered once this one is being published.
            assert_eq!(entered.recv().unwrap(), n);
        }
        let (recorder, stats) = feed.finish();
        assert_eq!(recorder.unwrap().published, (0..20).collect::<Vec<_>>());
        assert_eq!(stats.dropped, 0);
    }

    #[test]
    fn the_event_carries_the_cloud_profile_stats_and_overrides() {
        let mut f = DashboardFrame {
            points: vec![
                Point { range_m: 2.0, radial_velocity_mps: -0.25, ..Point::default() },
                Point { range_m: 3.0, ..Point::default() },
            ],
            labels: vec![PointClass::Static],
            range_profile: vec![1.0, 100.0, 0.0],
            range_bin_m: 0.05,
            latency_ms: Some(6.5),
            frames: 12,
            packets_lost: 3,
            timestamp_s: Some(1.1),
            doppler_bin_mps: Some(0.01),
            ..DashboardFrame::default()
        };
        f.estimate.frame = 11;
        f.estimate.timestamp_s = 1e9;
        f.set_scene(Some(("walk", "two people nearby")));
        let v = f.event();
        assert_eq!(v["frame"], 11);
        assert_eq!(v["timestamp_s"], 1.1);
        assert_eq!(v["latency_ms"], 6.5);
        assert!(v["truth_speed_mps"].is_null());
        // 10·log10 of 1, 100 and the floor 1e-12, to 0.1 dB.
        assert_eq!(v["range_profile_db"], serde_json::json!([0.0, 20.0, -120.0]));
        assert_eq!(v["range_bin_m"], 0.05);
        assert_eq!(v["points"][0]["v_mps"], -0.25);
        assert_eq!(v["points"][0]["static"], true);
        assert_eq!(v["points"][1]["static"], false, "a point without a label is gated");
        assert_eq!(v["stats"]["frames"], 12);
        assert_eq!(v["stats"]["packets_lost"], 3);
        assert_eq!(v["doppler_bin_mps"], 0.01);
        assert_eq!(v["scene"], "walk");
        assert_eq!(v["scene_note"], "two people nearby");
        f.set_scene(None);
        assert!(f.event().get("scene").is_none());
    }
}
