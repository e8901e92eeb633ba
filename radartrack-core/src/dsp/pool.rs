//! The DSP plan's long-lived worker threads for the range–Doppler stage.
//!
//! Each worker is started once with the plan and joined when the plan is dropped. Per frame the
//! calling thread hands every worker a [`DopplerJob`] through the worker's slot (a mutex and a
//! condition variable), then takes blocks of range bins from a shared counter itself, as the workers
//! do. A job a worker has not picked up by the time the counter runs out is taken back from its slot,
//! so a worker that the operating system has not scheduled (another process on its core) never delays
//! the frame; a worker that has picked up its job is waited for, at most for the blocks it took.
//!
//! The range cube reaches the workers as an `Arc` (the output's buffer is moved into it and back, not
//! copied), and every worker writes its blocks into its own buffers, which the calling thread copies
//! into the power map and range profile: about 200 kB per frame for the RadarTrack profile. No `unsafe`.

use std::{
    sync::{
        Arc, Condvar, Mutex, MutexGuard, PoisonError,
        atomic::{AtomicUsize, Ordering},
    },
    thread::JoinHandle,
};

use num_complex::Complex;

use super::{DOPPLER_BLOCK, Scratch, Transforms};

/// One frame's range–Doppler work for one worker, with the worker's buffers (made once).
pub(super) struct DopplerJob {
    /// The frame's range cube; `None` outside a frame, so the calling thread owns the cube again.
    cube: Option<Arc<Vec<Complex<f32>>>>,
    /// The next block of range bins to take, shared by all threads of the frame.
    next_block: Arc<AtomicUsize>,
    /// Power rows of the blocks taken, at the blocks' own rows (`range_bins × doppler_bins`).
    power: Vec<f32>,
    /// Range-profile entries of the blocks taken, at their own range bins.
    profile: Vec<f32>,
    /// The blocks this worker took in this frame.
    blocks: Vec<usize>,
    scratch: Scratch,
}

/// What a worker's slot holds.
enum Slot {
    /// Nothing to do.
    Idle,
    /// A job not yet picked up (the calling thread may take it back).
    Ready(DopplerJob),
    /// The worker is on the job.
    Running,
    /// The job is finished and waits to be collected.
    Done(DopplerJob),
    /// The worker panicked on a job (the job and its buffers are gone).
    Failed,
    /// The plan is being dropped: the worker returns.
    Quit,
}

struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        // A poisoned lock only means a thread panicked while holding it; the slot is still valid.
        self.slot.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn wait<'a>(&self, guard: MutexGuard<'a, Slot>) -> MutexGuard<'a, Slot> {
        self.wake.wait(guard).unwrap_or_else(PoisonError::into_inner)
    }
}

struct Worker {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
    /// The worker's job between frames; `None` once the worker has failed.
    job: Option<DopplerJob>,
}

/// `threads − 1` workers for the range–Doppler stage of a plan.
pub(super) struct Pool {
    transforms: Arc<Transforms>,
    workers: Vec<Worker>,
    next_block: Arc<AtomicUsize>,
    /// The frame's range cube while the workers may read it; an empty vector between frames.
    cube: Arc<Vec<Complex<f32>>>,
}

/// Marks the slot [`Slot::Failed`] if the worker unwinds out of a job, so the calling thread does not
/// wait for it forever.
struct FailGuard<'a>(&'a Shared);

impl Drop for FailGuard<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            *self.0.lock() = Slot::Failed;
            self.0.wake.notify_all();
        }
    }
}

fn worker_loop(shared: &Shared, transforms: &Transforms) {
    loop {
        let mut job = {
            let mut slot = shared.lock();
            loop {
                match std::mem::replace(&mut *slot, Slot::Running) {
                    Slot::Ready(job) => break job,
                    Slot::Quit => return,
                    other => {
                        *slot = other;
                        slot = shared.wait(slot);
                    }
                }
            }
        };
        let guard = FailGuard(shared);
        if let Some(cube) = job.cube.take() {
            while let Some((block, rows, profile)) =
                transforms.take_block(&job.next_block, &mut job.power, &mut job.profile)
            {
                transforms.doppler_block(&cube, block, rows, profile, &mut job.scratch);
                job.blocks.push(block);
            }
        }
        drop(guard);
        *shared.lock() = Slot::Done(job);
        shared.wake.notify_all();
    }
}

impl Transforms {
    /// Takes the next block of range bins from `next`: its index and its rows of `power` and entries
    /// of `profile` (full-size buffers), or `None` when every block is taken.
    fn take_block<'a>(
        &self,
        next: &AtomicUsize,
        power: &'a mut [f32],
        profile: &'a mut [f32],
    ) -> Option<(usize, &'a mut [f32], &'a mut [f32])> {
        let n = self.layout.samples;
        let m = self.doppler_fft.len();
        let block = next.fetch_add(1, Ordering::Relaxed);
        let first = block.checked_mul(DOPPLER_BLOCK).filter(|&b| b < n)?;
        let last = (first + DOPPLER_BLOCK).min(n);
        Some((block, &mut power[first * m..last * m], &mut profile[first..last]))
    }
}

impl Pool {
    /// `workers` threads for plans with these transforms (none for 0).
    pub(super) fn new(transforms: Arc<Transforms>, workers: usize) -> Self {
        let n = transforms.layout.samples;
        let m = transforms.doppler_fft.len();
        let scratch = Scratch::new(&transforms);
        let next_block = Arc::new(AtomicUsize::new(0));
        let workers = (0..workers)
            .map(|i| {
                let shared =
                    Arc::new(Shared { slot: Mutex::new(Slot::Idle), wake: Condvar::new() });
                let (s, t) = (Arc::clone(&shared), Arc::clone(&transforms));
                let handle = std::thread::Builder::new()
                    .name(format!("radartrack-dsp-{}", i + 1))
                    .spawn(move || worker_loop(&s, &t))
                    .ok();
                // A worker that cannot be started gets no job: the calling thread does its share.
                let job = handle.is_some().then(|| DopplerJob {
                    cube: None,
                    next_block: Arc::clone(&next_block),
                    power: vec![0.0; n * m],
                    profile: vec![0.0; n],
                    blocks: Vec::with_capacity(n.div_ceil(DOPPLER_BLOCK)),
                    scratch: scratch.clone(),
                });
                Worker { shared, handle, job }
            })
            .collect();
        Self { transforms, workers, next_block, cube: Arc::new(Vec::new()) }
    }

    /// Workers started.
    pub(super) fn workers(&self) -> usize {
        self.workers.len()
    }

    /// The range–Doppler stage of one frame: `power_map` and `range_profile` overwritten from `cube`
    /// (the range cube, lent to the workers for the call and returned in place), the calling thread
    /// working beside the workers with `scratch`.
    pub(super) fn doppler(
        &mut self,
        cube: &mut Vec<Complex<f32>>,
        power_map: &mut [f32],
        range_profile: &mut [f32],
        scratch: &mut Scratch,
    ) {
        // Between frames no job holds the shared cube, so it is unique; if it were not, a new one is
        // made (an allocation, never a wrong result).
        if Arc::get_mut(&mut self.cube).is_none() {
            self.cube = Arc::new(Vec::new());
        }
        if let Some(shared) = Arc::get_mut(&mut self.cube) {
            std::mem::swap(shared, cube);
        }
        self.next_block.store(0, Ordering::Relaxed);
        for worker in &mut self.workers {
            if let Some(mut job) = worker.job.take() {
                job.cube = Some(Arc::clone(&self.cube));
                job.blocks.clear();
                *worker.shared.lock() = Slot::Ready(job);
                worker.shared.wake.notify_all();
            }
        }
        let transforms = &*self.transforms;
        while let Some((block, rows, profile)) =
            transforms.take_block(&self.next_block, power_map, range_profile)
        {
            transforms.doppler_block(&self.cube, block, rows, profile, scratch);
        }
        let mut failed = false;
        for worker in &mut self.workers {
            if worker.handle.is_none() {
                continue;
            }
            let mut slot = worker.shared.lock();
            let job = loop {
                match std::mem::replace(&mut *slot, Slot::Idle) {
                    // Not picked up: taken back, its blocks were all done here.
                    Slot::Ready(job) | Slot::Done(job) => break Some(job),
                    Slot::Running => {
                        *slot = Slot::Running;
                        slot = worker.shared.wait(slot);
                    }
                    Slot::Failed | Slot::Quit => break None,
                    Slot::Idle => break None,
                }
            };
            drop(slot);
            match job {
                Some(mut job) => {
                    job.cube = None;
                    let m = transforms.doppler_fft.len();
                    let n = transforms.layout.samples;
                    for &block in &job.blocks {
                        let first = block * DOPPLER_BLOCK;
                        let last = (first + DOPPLER_BLOCK).min(n);
                        power_map[first * m..last * m]
                            .copy_from_slice(&job.power[first * m..last * m]);
                        range_profile[first..last].copy_from_slice(&job.profile[first..last]);
                    }
                    worker.job = Some(job);
                }
                None => {
                    // The worker panicked (its blocks may be missing): it gets no more jobs, and this
                    // frame's stage is redone here.
                    worker.handle = None;
                    failed = true;
                }
            }
        }
        if failed {
            self.next_block.store(0, Ordering::Relaxed);
            while let Some((block, rows, profile)) =
                transforms.take_block(&self.next_block, power_map, range_profile)
            {
                transforms.doppler_block(&self.cube, block, rows, profile, scratch);
            }
        }
        if let Some(shared) = Arc::get_mut(&mut self.cube) {
            std::mem::swap(shared, cube);
        }
    }
}

impl Clone for Pool {
    /// A pool of the same size with workers of its own.
    fn clone(&self) -> Self {
        Self::new(Arc::clone(&self.transforms), self.workers.len())
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        for worker in &self.workers {
            *worker.shared.lock() = Slot::Quit;
            worker.shared.wake.notify_all();
        }
        for worker in &mut self.workers {
            if let Some(handle) = worker.handle.take() {
                // A worker that panicked has already reported it; nothing to add here.
                let _ = handle.join();
            }
        }
    }
}
