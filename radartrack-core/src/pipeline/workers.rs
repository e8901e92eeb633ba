//! Frames estimated several at a time: their DSP on worker threads, everything that carries state
//! from frame to frame (the IQ correction, the priors, the phase tracking) on the caller's, in order.

use std::collections::VecDeque;
use std::sync::mpsc;

use radar_hal::{AdcFrame, FrameMeta, RadarConfig};

use crate::{DspError, DspOutput, DspParams, DspPlan, Pipeline, SpeedEstimate};

/// A worker thread stopped before it returned a frame (it panicked).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a DSP worker thread stopped before it returned its frame")]
pub struct WorkerStopped;

/// One frame's DSP job, and its result on the way back.
type Job = (AdcFrame, FrameMeta, DspOutput);

#[derive(Debug)]
struct Worker {
    jobs: Option<mpsc::Sender<Job>>,
    done: mpsc::Receiver<Job>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// DSP on worker threads, one whole frame each, for a [`Pipeline`] that estimates the frames in
/// order on the calling thread: while the caller estimates frame `n`, the workers transform frames
/// `n + 1` … `n + workers`. The estimates are those of [`Pipeline::process`] to the bit: the DSP of a
/// frame depends on that frame alone (and on nothing of the threads it runs on), and the caller still
/// sees every frame in its order, the IQ correction ([`Pipeline::prepare`]) before the DSP and the
/// estimation ([`Pipeline::process_dsp`]) after it.
///
/// Frame-level overlap rather than sharing each frame's stages among threads
/// ([`DspParams::threads`]): a frame's stages wait for each other, frames do not, so no thread waits
/// for a block another thread was preempted in. The price is memory: every frame in flight has its
/// samples and its DSP output (about 7 MB for the RadarTrack profile), and latency: a frame's
/// estimate comes when the workers have reached it. Made for recordings (`radartrack estimate`); a
/// live radar wants each frame's estimate as soon as it can be had, which [`Pipeline::process`] with
/// [`DspParams::threads`] gives.
///
/// # Examples
///
/// ```
/// use radar_hal::{FrameSource, RadarConfig, sim::{Scene, SimRadar}};
/// use radartrack_core::{DspWorkers, Pipeline};
///
/// let config = RadarConfig::radartrack();
/// let mut sim = SimRadar::new(config.clone(), Scene::builtin("corridor").unwrap(), 1)?.with_frame_limit(3);
/// let mut pipeline = Pipeline::new(&config).expect("a valid configuration");
/// let mut workers = DspWorkers::new(&config, pipeline.dsp_params(), 2).expect("a valid plan");
/// let mut estimates = Vec::new();
/// workers.run(
///     &mut pipeline,
///     || {
///         let mut frame = radar_hal::AdcFrame::new(config.layout());
///         match sim.read_frame(&mut frame) {
///             Ok(meta) => Ok(Some((frame, meta))),
///             Err(e) if e.kind() == radar_hal::ErrorKind::EndOfStream => Ok(None),
///             Err(e) => Err(e.into()),
///         }
///     },
///     |_, estimate, _frame, _meta| {
///         estimates.push(estimate.clone());
///         Ok::<_, Box<dyn std::error::Error>>(true)
///     },
/// )?;
/// assert_eq!(estimates.len(), 3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct DspWorkers {
    workers: Vec<Worker>,
    /// The worker of each frame in flight, oldest first.
    in_flight: VecDeque<usize>,
    /// The worker the next frame goes to.
    next: usize,
    /// Outputs to lend to the next jobs.
    spare: Vec<DspOutput>,
}

impl DspWorkers {
    /// `workers` threads (at least 1), each with a [`DspPlan`] of `config` and `params` (whose
    /// [`threads`](DspParams::threads) is set to 1: the overlap is between frames). Room for
    /// `workers + 1` frames in flight, so that a worker has its next frame while the caller estimates.
    ///
    /// # Errors
    ///
    /// When the DSP cannot be planned for `config`.
    pub fn new(config: &RadarConfig, params: &DspParams, workers: usize) -> Result<Self, DspError> {
        let params = DspParams { threads: 1, ..*params };
        let workers = workers.max(1);
        let mut spare = Vec::with_capacity(workers + 1);
        let mut started = Vec::with_capacity(workers);
        for k in 0..workers {
            let mut plan = DspPlan::with_params(config, params)?;
            if k == 0 {
                for _ in 0..=workers {
                    spare.push(DspOutput::new(&plan));
                }
            }
            let (jobs, job_rx) = mpsc::channel::<Job>();
            let (done_tx, done) = mpsc::channel::<Job>();
            let thread = std::thread::Builder::new()
                .name(format!("radartrack-frame-dsp-{}", k + 1))
                .spawn(move || {
                    while let Ok((frame, meta, mut out)) = job_rx.recv() {
                        plan.process(&frame, &mut out);
                        if done_tx.send((frame, meta, out)).is_err() {
                            return;
                        }
                    }
                });
            // A thread that cannot be started is left out; with none, `run` estimates every frame
            // on the calling thread.
            let Ok(thread) = thread else { break };
            started.push(Worker { jobs: Some(jobs), done, thread: Some(thread) });
        }
        Ok(Self { workers: started, in_flight: VecDeque::new(), next: 0, spare })
    }

    /// Frames it holds at most: 0 when no worker thread could be started.
    pub fn capacity(&self) -> usize {
        if self.workers.is_empty() { 0 } else { self.workers.len() + 1 }
    }

    /// Worker threads running.
    pub fn workers(&self) -> usize {
        self.workers.len()
    }

    /// Frames handed in whose estimates have not been taken yet.
    pub fn in_flight(&self) -> usize {
        self.in_flight.len()
    }

    /// Hands in the next frame, already [`prepare`](Pipeline::prepare)d by the pipeline that will
    /// [`finish`](Self::finish) it.
    ///
    /// # Errors
    ///
    /// [`WorkerStopped`] when the worker is gone; the frame is lost with it.
    ///
    /// # Panics
    ///
    /// With [`capacity`](Self::capacity) frames in flight already (never hand in more).
    pub fn submit(&mut self, frame: AdcFrame, meta: FrameMeta) -> Result<(), WorkerStopped> {
        assert!(self.in_flight.len() < self.capacity(), "DspWorkers is full or has no worker");
        let out = self.spare.pop().ok_or(WorkerStopped)?;
        let k = self.next;
        self.next = (k + 1) % self.workers.len();
        let jobs = self.workers[k].jobs.as_ref().ok_or(WorkerStopped)?;
        jobs.send((frame, meta, out)).map_err(|_| WorkerStopped)?;
        self.in_flight.push_back(k);
        Ok(())
    }

    /// The estimate of the oldest frame in flight, by `pipeline` ([`Pipeline::process_dsp`]), once its
    /// worker is done, with the frame and its meta (to reuse the frame's buffer); `None` with no frame
    /// in flight. `pipeline` then holds that frame's points and labels.
    ///
    /// # Errors
    ///
    /// [`WorkerStopped`] when the worker died with the frame.
    pub fn finish(
        &mut self,
        pipeline: &mut Pipeline,
    ) -> Result<Option<(SpeedEstimate, AdcFrame, FrameMeta)>, WorkerStopped> {
        let Some(k) = self.in_flight.pop_front() else { return Ok(None) };
        let (frame, meta, mut out) = self.workers[k].done.recv().map_err(|_| WorkerStopped)?;
        let estimate = pipeline.process_dsp(&meta, &mut out);
        self.spare.push(out);
        Ok(Some((estimate, frame, meta)))
    }

    /// Runs `pipeline` over the frames `next` gives (`None` at the end), calling `each` with every
    /// estimate in frame order, the pipeline then holding that frame's points, and the frame's buffer
    /// for reuse; `each` returns whether to go on. A frame that cannot be estimated apart
    /// ([`Pipeline::can_process_apart`]: an incomplete frame, another layout) is estimated by
    /// [`Pipeline::process`] on the calling thread once the frames before it are done.
    ///
    /// # Errors
    ///
    /// The first error of `next` or `each`, or [`WorkerStopped`].
    pub fn run<X, N, E>(
        &mut self,
        pipeline: &mut Pipeline,
        mut next: N,
        mut each: E,
    ) -> Result<(), X>
    where
        X: From<WorkerStopped>,
        N: FnMut() -> Result<Option<(AdcFrame, FrameMeta)>, X>,
        E: FnMut(&Pipeline, &SpeedEstimate, AdcFrame, &FrameMeta) -> Result<bool, X>,
    {
        if self.workers.is_empty() {
            return pipeline.process_each(next, each);
        }
        let mut ended = false;
        loop {
            while !ended && self.in_flight() < self.capacity() {
                let Some((mut frame, meta)) = next()? else {
                    ended = true;
                    break;
                };
                if pipeline.can_process_apart(&frame, &meta) {
                    pipeline.prepare(&mut frame, &meta);
                    self.submit(frame, meta)?;
                    continue;
                }
                while let Some((estimate, done, done_meta)) = self.finish(pipeline)? {
                    if !each(pipeline, &estimate, done, &done_meta)? {
                        return Ok(());
                    }
                }
                let estimate = pipeline.process(&frame, &meta);
                if !each(pipeline, &estimate, frame, &meta)? {
                    return Ok(());
                }
            }
            let Some((estimate, frame, meta)) = self.finish(pipeline)? else { return Ok(()) };
            if !each(pipeline, &estimate, frame, &meta)? {
                return Ok(());
            }
        }
    }
}

impl Pipeline {
    /// Every frame `next` gives (`None` at the end) through [`process`](Self::process) on the calling
    /// thread, in order, calling `each` as [`DspWorkers::run`] does; `each` returns whether to go on.
    ///
    /// # Errors
    ///
    /// The first error of `next` or `each`.
    pub fn process_each<X, N, E>(&mut self, mut next: N, mut each: E) -> Result<(), X>
    where
        N: FnMut() -> Result<Option<(AdcFrame, FrameMeta)>, X>,
        E: FnMut(&Pipeline, &SpeedEstimate, AdcFrame, &FrameMeta) -> Result<bool, X>,
    {
        while let Some((frame, meta)) = next()? {
            let estimate = self.process(&frame, &meta);
            if !each(self, &estimate, frame, &meta)? {
                break;
            }
        }
        Ok(())
    }
}

impl Drop for DspWorkers {
    fn drop(&mut self) {
        // Closing the job channels ends the workers once their current frame is done.
        for w in &mut self.workers {
            w.jobs = None;
        }
        for w in &mut self.workers {
            if let Some(t) = w.thread.take() {
                let _ = t.join();
            }
        }
    }
}
