//! A seeded fault injector around any [`FrameSource`] (after smoltcp's `FaultInjector`).

use super::rng::Rng;
use crate::{AdcFrame, Error, ErrorKind, FrameLayout, FrameMeta, FrameSource};

/// Probabilities, per frame read, of each fault.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultPlan {
    /// The frame is lost: it is read from the inner source and thrown away, so the next delivered frame's
    /// index jumps.
    pub drop_prob: f64,
    /// The frame's tail is lost: a random tail is zero-filled and reported in
    /// [`FrameMeta::zero_filled`].
    pub truncate_prob: f64,
    /// Some samples are overwritten with random values, undetectably (as a flipped bit on a link would be).
    pub corrupt_prob: f64,
    /// The read fails with [`ErrorKind::Timeout`] before anything is consumed.
    pub timeout_prob: f64,
}

/// What a [`Faulty`] source has injected so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultCounts {
    /// Frames dropped.
    pub dropped: u64,
    /// Frames truncated.
    pub truncated: u64,
    /// Frames corrupted.
    pub corrupted: u64,
    /// Timeouts returned.
    pub timeouts: u64,
}

/// Wraps a source and injects the faults of a [`FaultPlan`] on a seeded schedule.
#[derive(Debug)]
pub struct Faulty<S> {
    inner: S,
    plan: FaultPlan,
    rng: Rng,
    counts: FaultCounts,
}

impl<S: FrameSource> Faulty<S> {
    /// Wraps `inner`.
    pub fn new(inner: S, plan: FaultPlan, seed: u64) -> Self {
        Self { inner, plan, rng: Rng::new(seed), counts: FaultCounts::default() }
    }

    /// What was injected so far.
    pub fn counts(&self) -> FaultCounts {
        self.counts
    }

    /// The wrapped source.
    pub fn inner(&self) -> &S {
        &self.inner
    }
}

impl<S: FrameSource> FrameSource for Faulty<S> {
    fn layout(&self) -> FrameLayout {
        self.inner.layout()
    }

    fn read_frame(&mut self, frame: &mut AdcFrame) -> Result<FrameMeta, Error> {
        if self.rng.uniform() < self.plan.timeout_prob {
            self.counts.timeouts += 1;
            return Err(Error::new(ErrorKind::Timeout, "injected timeout"));
        }
        let mut meta = self.inner.read_frame(frame)?;
        while self.rng.uniform() < self.plan.drop_prob {
            self.counts.dropped += 1;
            meta = self.inner.read_frame(frame)?;
        }
        let samples = frame.samples_mut();
        if self.rng.uniform() < self.plan.truncate_prob && !samples.is_empty() {
            self.counts.truncated += 1;
            let keep = (self.rng.uniform() * samples.len() as f64) as usize;
            samples[keep..].fill(crate::Complex::new(0, 0));
            meta.zero_filled.push(keep * 4..samples.len() * 4);
        }
        if self.rng.uniform() < self.plan.corrupt_prob && !samples.is_empty() {
            self.counts.corrupted += 1;
            for _ in 0..16 {
                let i = (self.rng.uniform() * samples.len() as f64) as usize;
                let bits = self.rng.next_u64();
                samples[i] = crate::Complex::new(bits as i16, (bits >> 16) as i16);
            }
        }
        Ok(meta)
    }
}
