//! The DSP plan's long-lived worker threads for the range–Doppler stage.
//!
//! Each worker is started once with the plan and joined when the plan is dropped. Per frame the
//! calling thread hands every worker at home a [`DopplerJob`] through the worker's slot (a mutex and
//! a condition variable), then takes blocks of range bins from a shared counter itself, as the workers
//! do. The calling thread never waits for a worker during the frame: once the counter has run out it
//! copies the blocks the workers have finished and computes itself every block a worker has taken but
//! not finished (the same code on the same data, so the same bits whoever computes it). A worker that
//! the operating system has stopped in the middle of a block therefore costs the frame one block, not
//! the rest of the worker's time slice. A job not yet picked up is taken back from its slot.
//!
//! Each block's results go to a slot of its own ([`BlockOut`], behind a mutex that its computing
//! thread holds while it writes them, stamped with the frame's number), not to the worker's buffers:
//! that is how the calling thread knows which blocks are finished without waiting for a worker to
//! return its job. It only ever *tries* to lock a block's slot: a slot held means a worker is on the
//! block, so the calling thread computes it instead. A worker likewise skips a block whose slot the
//! calling thread holds or has already stamped with the frame (taken over).
//!
//! A worker still on a block when its frame ends is left to finish: its late results carry its
//! frame's number, so they are never copied into another frame, and it takes no block of a later
//! frame (the counter holds the frame's number too). It gets no new job until it has returned the old
//! one; frames until then run with fewer workers.
//!
//! The range cube reaches the workers as an `Arc` clone of the output's cube (no copy). A worker that
//! is late still holds its clone; [`Pool::reclaim`], at the start of the next frame into the same
//! output, waits for such workers before the cube is written (only then, and rarely: the worker has
//! had the rest of its frame to finish). No `unsafe`.

use std::{
    sync::{
        Arc, Condvar, Mutex, MutexGuard, PoisonError, TryLockError,
        atomic::{AtomicU64, Ordering},
    },
    thread::JoinHandle,
};

use num_complex::Complex;

use super::{DOPPLER_BLOCK, Scratch, Transforms};

/// One frame's range–Doppler work for one worker, with the worker's scratch (made once).
pub(super) struct DopplerJob {
    /// The frame's range cube; `None` outside a frame.
    cube: Option<Arc<Vec<Complex<f32>>>>,
    /// The number of the job's frame.
    frame: u32,
    scratch: Scratch,
}

/// The results of one block of range bins, as the thread that computed it left them.
struct BlockOut {
    /// The number of the frame that last claimed the block here.
    frame: u32,
    /// Whether `power` and `profile` hold the block's results for `frame` (`false`: the calling
    /// thread took the block over for `frame` and computed it into the output itself).
    done: bool,
    /// The block's power rows (`DOPPLER_BLOCK × doppler_bins`, the last block's cut short).
    power: Vec<f32>,
    /// The block's range-profile entries.
    profile: [f32; DOPPLER_BLOCK],
}

/// What the pool's threads share over all frames.
struct Frames {
    /// The number of the frame (high 32 bits) and the next of its blocks to take (low 32 bits).
    next: AtomicU64,
    /// One result slot per block of range bins.
    blocks: Box<[Mutex<BlockOut>]>,
    /// The test hook that holds a worker in the middle of a block.
    #[cfg(test)]
    stall: Arc<Stall>,
}

impl Frames {
    /// Takes the next block of frame `frame`, or `None` when every block is taken or another frame
    /// has begun.
    fn take(&self, frame: u32) -> Option<usize> {
        let mut now = self.next.load(Ordering::Relaxed);
        loop {
            let block = usize::try_from(now & u64::from(u32::MAX)).ok()?;
            if now >> 32 != u64::from(frame) || block >= self.blocks.len() {
                return None;
            }
            match self.next.compare_exchange_weak(
                now,
                now + 1,
                Ordering::Relaxed,
                Ordering::Relaxed,
            ) {
                Ok(_) => return Some(block),
                Err(changed) => now = changed,
            }
        }
    }

    /// Starts frame `frame`: its blocks are taken from the first.
    fn start(&self, frame: u32) {
        self.next.store(u64::from(frame) << 32, Ordering::Relaxed);
    }
}

/// Tries to lock a block's slot without waiting. A slot poisoned by a worker that panicked on it is
/// still valid: the panic left it without its frame's stamp.
fn try_lock(slot: &Mutex<BlockOut>) -> Option<MutexGuard<'_, BlockOut>> {
    match slot.try_lock() {
        Ok(guard) => Some(guard),
        Err(TryLockError::Poisoned(poisoned)) => Some(poisoned.into_inner()),
        Err(TryLockError::WouldBlock) => None,
    }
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
    /// `None` once the worker has failed (or could not be started).
    handle: Option<JoinHandle<()>>,
    /// The worker's job while the worker is at home; `None` while it is out on a job.
    job: Option<DopplerJob>,
}

/// `threads − 1` workers for the range–Doppler stage of a plan.
pub(super) struct Pool {
    transforms: Arc<Transforms>,
    workers: Vec<Worker>,
    frames: Arc<Frames>,
    /// The number of the last frame.
    frame: u32,
    /// The blocks of the current frame already in the output.
    handled: Vec<bool>,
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

fn worker_loop(shared: &Shared, frames: &Frames, transforms: &Transforms) {
    loop {
        let mut job = {
            let mut slot = shared.lock();
            loop {
                match std::mem::replace(&mut *slot, Slot::Running) {
                    Slot::Ready(job) => break job,
                    Slot::Quit => {
                        *slot = Slot::Quit;
                        return;
                    }
                    other => {
                        *slot = other;
                        slot = shared.wait(slot);
                    }
                }
            }
        };
        let guard = FailGuard(shared);
        if let Some(cube) = job.cube.take() {
            while let Some(block) = frames.take(job.frame) {
                #[cfg(test)]
                frames.stall.pause(StallAt::Taken, block);
                // Held by the calling thread: it is taking the block over.
                let Some(mut out) = try_lock(&frames.blocks[block]) else { continue };
                if out.frame == job.frame {
                    // Taken over by the calling thread already.
                    continue;
                }
                #[cfg(test)]
                frames.stall.pause(StallAt::Computing, block);
                let (power, profile) = transforms.block_out(block, &mut out);
                transforms.doppler_block(&cube, block, power, profile, &mut job.scratch);
                out.frame = job.frame;
                out.done = true;
            }
        }
        drop(guard);
        let mut slot = shared.lock();
        // A plan dropped meanwhile has left `Quit`, which stays.
        if !matches!(*slot, Slot::Quit) {
            *slot = Slot::Done(job);
        }
        drop(slot);
        shared.wake.notify_all();
    }
}

impl Transforms {
    /// The first and one-past-the-last range bins of block `block`.
    fn block_bins(&self, block: usize) -> (usize, usize) {
        let first = block * DOPPLER_BLOCK;
        (first, (first + DOPPLER_BLOCK).min(self.layout.samples))
    }

    /// The power rows and range-profile entries of block `block` in its result slot.
    fn block_out<'a>(&self, block: usize, out: &'a mut BlockOut) -> (&'a mut [f32], &'a mut [f32]) {
        let (first, last) = self.block_bins(block);
        let rows = last - first;
        (&mut out.power[..rows * self.doppler_fft.len()], &mut out.profile[..rows])
    }
}

impl Pool {
    /// `workers` threads for plans with these transforms (none for 0).
    pub(super) fn new(transforms: Arc<Transforms>, workers: usize) -> Self {
        let n = transforms.layout.samples;
        let m = transforms.doppler_fft.len();
        let blocks = n.div_ceil(DOPPLER_BLOCK);
        let scratch = Scratch::new(&transforms);
        let frames = Arc::new(Frames {
            next: AtomicU64::new(0),
            blocks: (0..blocks)
                .map(|_| {
                    Mutex::new(BlockOut {
                        frame: 0,
                        done: false,
                        power: vec![0.0; DOPPLER_BLOCK * m],
                        profile: [0.0; DOPPLER_BLOCK],
                    })
                })
                .collect(),
            #[cfg(test)]
            stall: Arc::default(),
        });
        let workers = (0..workers)
            .map(|i| {
                let shared =
                    Arc::new(Shared { slot: Mutex::new(Slot::Idle), wake: Condvar::new() });
                let (s, f, t) = (Arc::clone(&shared), Arc::clone(&frames), Arc::clone(&transforms));
                let handle = std::thread::Builder::new()
                    .name(format!("radartrack-dsp-{}", i + 1))
                    .spawn(move || worker_loop(&s, &f, &t))
                    .ok();
                // A worker that cannot be started gets no job: the calling thread does its share.
                let job = handle.is_some().then(|| DopplerJob {
                    cube: None,
                    frame: 0,
                    scratch: scratch.clone(),
                });
                Worker { shared, handle, job }
            })
            .collect();
        Self { transforms, workers, frames, frame: 0, handled: vec![false; blocks] }
    }

    /// Workers started.
    pub(super) fn workers(&self) -> usize {
        self.workers.len()
    }

    /// Brings home the jobs of workers out on an earlier frame, those finished or not picked up (all
    /// of them if `wait`, waiting for the ones still running).
    fn collect(&mut self, wait: bool) {
        for worker in &mut self.workers {
            if worker.handle.is_none() || worker.job.is_some() {
                continue;
            }
            let mut slot = worker.shared.lock();
            loop {
                match std::mem::replace(&mut *slot, Slot::Idle) {
                    Slot::Ready(mut job) | Slot::Done(mut job) => {
                        job.cube = None;
                        worker.job = Some(job);
                    }
                    Slot::Running => {
                        *slot = Slot::Running;
                        if wait {
                            slot = worker.shared.wait(slot);
                            continue;
                        }
                    }
                    Slot::Quit => *slot = Slot::Quit,
                    // The worker panicked (its blocks were done by the calling thread): it gets no
                    // more jobs.
                    Slot::Failed | Slot::Idle => worker.handle = None,
                }
                break;
            }
        }
    }

    /// Makes `cube` writable for the next frame: waits for any worker of an earlier frame still
    /// reading it (one that the operating system stopped before it finished its last block and has
    /// not run since). A cube shared otherwise (an output cloned) is copied.
    pub(super) fn reclaim<'a>(
        &mut self,
        cube: &'a mut Arc<Vec<Complex<f32>>>,
    ) -> &'a mut Vec<Complex<f32>> {
        self.collect(false);
        if Arc::get_mut(cube).is_none() {
            self.collect(true);
        }
        Arc::make_mut(cube)
    }

    /// The range–Doppler stage of one frame: `power_map` and `range_profile` overwritten from `cube`
    /// (the range cube, shared with the workers for the call), the calling thread working beside the
    /// workers with `scratch`.
    pub(super) fn doppler(
        &mut self,
        cube: &Arc<Vec<Complex<f32>>>,
        power_map: &mut [f32],
        range_profile: &mut [f32],
        scratch: &mut Scratch,
    ) {
        let transforms = &*self.transforms;
        let m = transforms.doppler_fft.len();
        self.frame = self.frame.wrapping_add(1);
        let frame = self.frame;
        let frames = &*self.frames;
        frames.start(frame);
        for worker in &mut self.workers {
            // Workers still out on an earlier frame get no job.
            if let Some(mut job) = worker.job.take() {
                job.cube = Some(Arc::clone(cube));
                job.frame = frame;
                *worker.shared.lock() = Slot::Ready(job);
                worker.shared.wake.notify_all();
            }
        }
        #[cfg(test)]
        frames.stall.wait_until_stalled();
        let handled = &mut self.handled;
        handled.fill(false);
        let compute =
            |block: usize, power_map: &mut [f32], range_profile: &mut [f32], s: &mut Scratch| {
                let (first, last) = transforms.block_bins(block);
                transforms.doppler_block(
                    cube,
                    block,
                    &mut power_map[first * m..last * m],
                    &mut range_profile[first..last],
                    s,
                );
            };
        while let Some(block) = frames.take(frame) {
            compute(block, power_map, range_profile, scratch);
            handled[block] = true;
        }
        // The workers' blocks. First those not being computed (a worker holds the slot of the block it
        // is computing): copied if finished, else taken over. Then the others: copied if finished
        // meanwhile, else computed here too.
        for last_try in [false, true] {
            for (block, slot) in frames.blocks.iter().enumerate() {
                if handled[block] {
                    continue;
                }
                match try_lock(slot) {
                    Some(mut out) => {
                        if out.frame == frame && out.done {
                            let (first, last) = transforms.block_bins(block);
                            let (power, profile) = transforms.block_out(block, &mut out);
                            power_map[first * m..last * m].copy_from_slice(power);
                            range_profile[first..last].copy_from_slice(profile);
                        } else {
                            // Not begun (or its worker failed): taken over, so that its worker
                            // skips it.
                            out.frame = frame;
                            out.done = false;
                            drop(out);
                            compute(block, power_map, range_profile, scratch);
                        }
                    }
                    None if last_try => compute(block, power_map, range_profile, scratch),
                    None => continue,
                }
                handled[block] = true;
            }
        }
        self.collect(false);
    }

    /// Holds the first worker that reaches `at` in the next frame there until the returned hook is
    /// released; that frame's calling thread starts only once the worker is held.
    #[cfg(test)]
    pub(super) fn stall_next(&self, at: StallAt) -> Arc<Stall> {
        self.frames.stall.arm(at);
        Arc::clone(&self.frames.stall)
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

/// Where a stalled worker is held.
#[cfg(test)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum StallAt {
    /// Just after taking a block from the counter, before locking its slot.
    Taken,
    /// In the middle of the block: its slot locked, nothing computed yet.
    Computing,
}

/// A test hook that holds one worker at a chosen point of a block until released.
#[cfg(test)]
#[derive(Default)]
pub(super) struct Stall {
    state: Mutex<StallState>,
    changed: Condvar,
}

#[cfg(test)]
#[derive(Default)]
struct StallState {
    /// Where the next worker is to be held (`None`: nowhere).
    armed: Option<StallAt>,
    /// The block of the worker held last.
    block: Option<usize>,
    /// Workers held so far, and released so far (the `k`-th held waits for the `k`-th release).
    held: u32,
    released: u32,
    /// Whether a held worker gave up waiting for its release (a test that never releases it).
    timed_out: bool,
}

#[cfg(test)]
impl Stall {
    /// Long enough never to end a correct test; short enough that a hung one ends by itself.
    const PATIENCE: std::time::Duration = std::time::Duration::from_secs(120);

    fn lock(&self) -> MutexGuard<'_, StallState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn arm(&self, at: StallAt) {
        let mut state = self.lock();
        state.armed = Some(at);
        state.block = None;
    }

    /// Called by a worker at `at` in block `block`: held there if the hook is armed for `at`.
    fn pause(&self, at: StallAt, block: usize) {
        let mut state = self.lock();
        if state.armed != Some(at) {
            return;
        }
        state.armed = None;
        state.block = Some(block);
        state.held += 1;
        let me = state.held;
        self.changed.notify_all();
        let (mut state, wait) = self
            .changed
            .wait_timeout_while(state, Self::PATIENCE, |s| s.released < me)
            .unwrap_or_else(PoisonError::into_inner);
        state.timed_out |= wait.timed_out();
    }

    /// Called by the calling thread once the jobs are handed out: waits until a worker is held, if
    /// the hook is armed.
    fn wait_until_stalled(&self) {
        let state = self.lock();
        let (mut state, wait) = self
            .changed
            .wait_timeout_while(state, Self::PATIENCE, |s| s.armed.is_some())
            .unwrap_or_else(PoisonError::into_inner);
        state.timed_out |= wait.timed_out();
    }

    /// The block of the worker held last.
    pub(super) fn block(&self) -> Option<usize> {
        self.lock().block
    }

    /// Lets the worker held longest go on.
    pub(super) fn release(&self) {
        self.lock().released += 1;
        self.changed.notify_all();
    }

    /// Whether a held worker gave up waiting for its release, or no worker came to be held.
    pub(super) fn timed_out(&self) -> bool {
        self.lock().timed_out
    }
}
