//! The DSP plan's long-lived worker threads for the range FFT and the range–Doppler stage.
//!
//! Each worker is started once with the plan and joined when the plan is dropped. Per stage of a frame
//! the calling thread hands every worker a [`Job`] through the worker's slot (a mutex and a condition
//! variable), then takes blocks from a shared counter itself, as the workers do: blocks of
//! [`RANGE_BLOCK`] chirps for the range FFT, blocks of range bins for the Doppler stage. A job a worker
//! has not picked up by the time the counter runs out is taken back from its slot, so a worker that the
//! operating system has not scheduled (another process on its core) never delays the frame; a worker
//! that has picked up its job is waited for, at most for the blocks it took.
//!
//! Nothing is copied to reach the workers: the frame's samples are lent to the range stage as an `Arc`
//! (the caller's [`AdcFrame`] is swapped into it and back, see [`Pool::range`]), and the range cube to
//! the Doppler stage (the output's buffer moved into it and back). Every worker writes its blocks into
//! its own buffers, which the calling thread copies into the range cube (the worker's chirps' spectra:
//! about half the 4.5 MB cube with one worker at full speed), the power map and the range profile
//! (about 200 kB per frame for the RadarTrack profile). No `unsafe`.

use std::{
    ops::Range,
    sync::{
        Arc, Condvar, Mutex, MutexGuard, PoisonError,
        atomic::{AtomicUsize, Ordering},
    },
    thread::JoinHandle,
};

use num_complex::Complex;
use radar_hal::{AdcFrame, FrameLayout};

use super::{DOPPLER_BLOCK, RANGE_BLOCK, Scratch, Transforms};

/// One stage of one frame for one worker, with the worker's buffers (made once).
pub(super) struct Job {
    /// The frame lent to the range stage; `None` outside it, so the caller gets its frame back.
    frame: Option<Arc<AdcFrame>>,
    /// The frame's range cube lent to the Doppler stage; `None` outside it, so the calling thread owns
    /// the cube again.
    cube: Option<Arc<Vec<Complex<f32>>>>,
    /// The next block to take, shared by all threads of the stage.
    next_block: Arc<AtomicUsize>,
    /// Range spectra of the chirp blocks taken, at their own chirps (the range cube's size).
    spectra: Vec<Complex<f32>>,
    /// Power rows of the blocks taken, at the blocks' own rows (`range_bins × doppler_bins`).
    power: Vec<f32>,
    /// Range-profile entries of the blocks taken, at their own range bins.
    profile: Vec<f32>,
    /// The blocks this worker took in this stage.
    blocks: Vec<usize>,
    scratch: Scratch,
}

/// What a worker's slot holds.
enum Slot {
    /// Nothing to do.
    Idle,
    /// A job not yet picked up (the calling thread may take it back).
    Ready(Job),
    /// The worker is on the job.
    Running,
    /// The job is finished and waits to be collected.
    Done(Job),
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
    job: Option<Job>,
}

/// `threads − 1` workers for the range FFT and the range–Doppler stage of a plan.
pub(super) struct Pool {
    transforms: Arc<Transforms>,
    workers: Vec<Worker>,
    next_block: Arc<AtomicUsize>,
    /// The frame while the range stage's workers may read it; an empty frame between stages.
    frame: Arc<AdcFrame>,
    /// The frame's range cube while the workers may read it; an empty vector between frames.
    cube: Arc<Vec<Complex<f32>>>,
    /// How many times each block of chirps was written into the range cube in the last range stage.
    #[cfg(test)]
    pub(super) chirp_block_writes: Vec<u32>,
    /// How many blocks of chirps the workers computed in the last range stage.
    #[cfg(test)]
    pub(super) worker_chirp_blocks: usize,
    /// What the tests do to the workers.
    #[cfg(test)]
    pub(super) stall: Arc<Stall>,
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

/// What the tests do to the workers: a worker the operating system does not schedule, or schedules
/// late, as the calling thread sees it.
#[cfg(test)]
#[derive(Default)]
pub(super) struct Stall {
    /// While held, no worker picks up a job (one it has picked up it finishes).
    pub(super) gate: Mutex<()>,
    /// A pause before each block a worker computes, µs.
    pub(super) block_delay_us: AtomicUsize,
}

#[cfg(test)]
impl Stall {
    fn new() -> Self {
        Self::default()
    }

    /// Whether the workers are held back from picking up jobs.
    fn held(&self) -> bool {
        self.gate.try_lock().is_err()
    }

    /// Waits until the workers are no longer held back.
    fn wait(&self) {
        drop(self.gate.lock());
    }

    /// The pause before a block.
    fn pause(&self) {
        let us = self.block_delay_us.load(Ordering::Relaxed);
        if us > 0 {
            std::thread::sleep(std::time::Duration::from_micros(us as u64));
        }
    }
}

/// Outside the tests the workers are never held back nor paused.
#[cfg(not(test))]
pub(super) struct Stall;

#[cfg(not(test))]
impl Stall {
    fn new() -> Self {
        Self
    }

    #[expect(clippy::unused_self, reason = "the tests' version reads its state")]
    fn held(&self) -> bool {
        false
    }

    #[expect(clippy::unused_self, reason = "the tests' version reads its state")]
    fn wait(&self) {}

    #[expect(clippy::unused_self, reason = "the tests' version reads its state")]
    fn pause(&self) {}
}

fn empty_frame() -> AdcFrame {
    AdcFrame::new(FrameLayout { loops: 0, slots: 0, rx: 0, samples: 0 })
}

fn worker_loop(shared: &Shared, transforms: &Transforms, stall: &Stall) {
    loop {
        let mut job = {
            let mut slot = shared.lock();
            loop {
                match std::mem::replace(&mut *slot, Slot::Running) {
                    Slot::Ready(job) if stall.held() => {
                        // Held back (tests only): the job stays offered, for the calling thread to
                        // take back, while this worker waits without holding its slot.
                        *slot = Slot::Ready(job);
                        drop(slot);
                        stall.wait();
                        slot = shared.lock();
                    }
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
        if let Some(frame) = job.frame.take() {
            while let Some((block, chirps)) = transforms.take_chirps(&job.next_block) {
                stall.pause();
                transforms.range_fft_chirps(
                    frame.samples(),
                    &mut job.spectra,
                    chirps,
                    &mut job.scratch.fft,
                );
                job.blocks.push(block);
            }
        } else if let Some(cube) = job.cube.take() {
            while let Some((block, rows, profile)) =
                transforms.take_block(&job.next_block, &mut job.power, &mut job.profile)
            {
                stall.pause();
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

    /// Takes the next block of chirps from `next`: its index and its chirps, or `None` when every
    /// block is taken.
    fn take_chirps(&self, next: &AtomicUsize) -> Option<(usize, Range<usize>)> {
        let block = next.fetch_add(1, Ordering::Relaxed);
        let chirps = self.chirp_blocks_range(block)?;
        Some((block, chirps))
    }

    /// The chirps of block `block`, or `None` past the last block.
    fn chirp_blocks_range(&self, block: usize) -> Option<Range<usize>> {
        let chirps = self.layout.loops * self.layout.slots * self.layout.rx;
        let first = block.checked_mul(RANGE_BLOCK).filter(|&c| c < chirps)?;
        Some(first..(first + RANGE_BLOCK).min(chirps))
    }

    /// The blocks of chirps of a frame.
    fn chirp_blocks(&self) -> usize {
        (self.layout.loops * self.layout.slots * self.layout.rx).div_ceil(RANGE_BLOCK)
    }

    /// The range FFT of `chirps` of the frame's `samples` into their places in `cube`.
    fn range_fft_chirps(
        &self,
        samples: &[Complex<i16>],
        cube: &mut [Complex<f32>],
        chirps: Range<usize>,
        fft_scratch: &mut [Complex<f32>],
    ) {
        let n = self.layout.samples;
        let (first, last) = (chirps.start * n, chirps.end * n);
        for (chirp_in, chirp_out) in
            samples[first..last].chunks_exact(n).zip(cube[first..last].chunks_exact_mut(n))
        {
            self.range_fft_chirp(chirp_in, chirp_out, fft_scratch);
        }
    }
}

impl Pool {
    /// `workers` threads for plans with these transforms (none for 0).
    pub(super) fn new(transforms: Arc<Transforms>, workers: usize) -> Self {
        let n = transforms.layout.samples;
        let m = transforms.doppler_fft.len();
        let scratch = Scratch::new(&transforms);
        let next_block = Arc::new(AtomicUsize::new(0));
        let stall = Arc::new(Stall::new());
        let blocks = n.div_ceil(DOPPLER_BLOCK).max(transforms.chirp_blocks());
        let workers = (0..workers)
            .map(|i| {
                let shared =
                    Arc::new(Shared { slot: Mutex::new(Slot::Idle), wake: Condvar::new() });
                let (s, t) = (Arc::clone(&shared), Arc::clone(&transforms));
                let st = Arc::clone(&stall);
                let handle = std::thread::Builder::new()
                    .name(format!("radartrack-dsp-{}", i + 1))
                    .spawn(move || worker_loop(&s, &t, &st))
                    .ok();
                // A worker that cannot be started gets no job: the calling thread does its share.
                let job = handle.is_some().then(|| Job {
                    frame: None,
                    cube: None,
                    next_block: Arc::clone(&next_block),
                    spectra: vec![Complex::default(); transforms.layout.sample_count()],
                    power: vec![0.0; n * m],
                    profile: vec![0.0; n],
                    blocks: Vec::with_capacity(blocks),
                    scratch: scratch.clone(),
                });
                Worker { shared, handle, job }
            })
            .collect();
        Self {
            #[cfg(test)]
            chirp_block_writes: vec![0; transforms.chirp_blocks()],
            #[cfg(test)]
            worker_chirp_blocks: 0,
            #[cfg(test)]
            stall,
            transforms,
            workers,
            next_block,
            frame: Arc::new(empty_frame()),
            cube: Arc::new(Vec::new()),
        }
    }

    /// Workers started.
    pub(super) fn workers(&self) -> usize {
        self.workers.len()
    }

    /// Offers every worker its job for the next stage, `lend` giving it the stage's input.
    fn offer(&mut self, lend: impl Fn(&mut Job)) {
        self.next_block.store(0, Ordering::Relaxed);
        for worker in &mut self.workers {
            if let Some(mut job) = worker.job.take() {
                lend(&mut job);
                job.blocks.clear();
                *worker.shared.lock() = Slot::Ready(job);
                worker.shared.wake.notify_all();
            }
        }
    }

    /// Collects every worker's job once the stage's blocks are all taken: a job not picked up is taken
    /// back, a running one waited for. `merge` gets each finished job (its input returned); the result
    /// is whether a worker failed (its blocks may be missing, and it gets no more jobs).
    fn collect(&mut self, mut merge: impl FnMut(&Job)) -> bool {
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
                    Slot::Failed | Slot::Quit | Slot::Idle => break None,
                }
            };
            drop(slot);
            if let Some(mut job) = job {
                job.frame = None;
                job.cube = None;
                merge(&job);
                worker.job = Some(job);
            } else {
                worker.handle = None;
                failed = true;
            }
        }
        failed
    }

    /// The range FFT of one frame into `cube`, the calling thread working beside the workers with
    /// `fft_scratch`.
    ///
    /// `frame` is lent to the workers for the call by swapping it with the pool's own (empty) frame,
    /// and swapped back before the call returns: unchanged, and never copied.
    pub(super) fn range(
        &mut self,
        frame: &mut AdcFrame,
        cube: &mut [Complex<f32>],
        fft_scratch: &mut [Complex<f32>],
    ) {
        // Between stages no job holds the pool's frame, so it is unique; if it were not (a worker
        // that panicked still dropping its job), a new one is made.
        if Arc::get_mut(&mut self.frame).is_none() {
            self.frame = Arc::new(empty_frame());
        }
        if let Some(own) = Arc::get_mut(&mut self.frame) {
            std::mem::swap(own, frame);
        }
        let lent = Arc::clone(&self.frame);
        self.offer(|job| job.frame = Some(Arc::clone(&lent)));
        drop(lent);
        #[cfg(test)]
        self.chirp_block_writes.fill(0);
        let transforms = Arc::clone(&self.transforms);
        let n = transforms.layout.samples;
        while let Some((_block, chirps)) = transforms.take_chirps(&self.next_block) {
            transforms.range_fft_chirps(self.frame.samples(), cube, chirps, fft_scratch);
            #[cfg(test)]
            {
                self.chirp_block_writes[_block] += 1;
            }
        }
        #[cfg(test)]
        let (mut writes, mut by_workers) = (std::mem::take(&mut self.chirp_block_writes), 0);
        let failed = self.collect(|job| {
            for &block in &job.blocks {
                if let Some(chirps) = transforms.chirp_blocks_range(block) {
                    let (first, last) = (chirps.start * n, chirps.end * n);
                    // Chirp by chirp: copies of one spectrum (2 kB for 256 samples) run as vector
                    // loads and stores, a whole block's (32 kB) as `rep movsb` on x86, which
                    // callgrind counts byte by byte.
                    for (to, from) in cube[first..last]
                        .chunks_exact_mut(n)
                        .zip(job.spectra[first..last].chunks_exact(n))
                    {
                        to.copy_from_slice(from);
                    }
                    #[cfg(test)]
                    {
                        writes[block] += 1;
                        by_workers += 1;
                    }
                }
            }
        });
        #[cfg(test)]
        {
            self.chirp_block_writes = writes;
            self.worker_chirp_blocks = by_workers;
        }
        if failed {
            // A worker panicked: this frame's range FFT is redone here.
            self.next_block.store(0, Ordering::Relaxed);
            while let Some((_, chirps)) = transforms.take_chirps(&self.next_block) {
                transforms.range_fft_chirps(self.frame.samples(), cube, chirps, fft_scratch);
            }
        }
        if let Some(own) = Arc::get_mut(&mut self.frame) {
            std::mem::swap(own, frame);
        } else {
            // Still shared (a failed worker's job not yet dropped): the caller gets a copy.
            frame.clone_from(&self.frame);
            self.frame = Arc::new(empty_frame());
        }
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
        let lent = Arc::clone(&self.cube);
        self.offer(|job| job.cube = Some(Arc::clone(&lent)));
        drop(lent);
        let transforms = Arc::clone(&self.transforms);
        while let Some((block, rows, profile)) =
            transforms.take_block(&self.next_block, power_map, range_profile)
        {
            transforms.doppler_block(&self.cube, block, rows, profile, scratch);
        }
        let m = transforms.doppler_fft.len();
        let n = transforms.layout.samples;
        let failed = self.collect(|job| {
            for &block in &job.blocks {
                let first = block * DOPPLER_BLOCK;
                let last = (first + DOPPLER_BLOCK).min(n);
                power_map[first * m..last * m].copy_from_slice(&job.power[first * m..last * m]);
                range_profile[first..last].copy_from_slice(&job.profile[first..last]);
            }
        });
        if failed {
            // A worker panicked (its blocks may be missing): this frame's stage is redone here.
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
