//! Persistent worker threads for stepping large batches on several cores.
//!
//! A [`Threads`] with `t > 1` threads owns `t - 1` workers that live as long as the batch. A
//! step cuts the batch into `t` contiguous ranges; the calling thread steps range 0 itself and
//! worker `k` steps range `k + 1`. Each env's arithmetic does not depend on the range it falls
//! in, so results are bit-identical for every thread count.
//!
//! Hand-off: the caller publishes the job by bumping a per-worker sequence number; a worker
//! that finished its last job spins on it for [`SPIN`], then polls it with `yield_now` until
//! [`LINGER`] before parking, so consecutive steps cost a cache-line transfer rather than a
//! wake-up, also with a policy's inference between them. Only the workers of the pool that
//! ran last linger; those of other batches of the process park at once. (A rayon pool was measured first: in the
//! reference VM its sleep/wake round trip cost about 40 µs per step, which capped two threads
//! at 1.3× one thread at 16384 envs.) Publishing and waiting allocate nothing.
//!
//! Whether threads pay off depends on the batch size: a step costs about 35 ns per env, a
//! hand-off about a microsecond when the worker is spinning and tens of microseconds when it
//! must be woken. [`PARALLEL_MIN_ENVS`] is the batch size from which two threads beat one on
//! the reference machine (`auv-gym perf`, `cargo bench --bench batch -- threads`); below it
//! the automatic setting runs on the calling thread.

use std::cell::UnsafeCell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::time::{Duration, Instant};

use crate::error::{AuvError, Result};
use sync::{thread, Arc, AtomicBool, AtomicU64, JobCell, JoinHandle, Mutex, Ordering, Thread};

/// The primitives of the hand-off: the standard library's, or `loom`'s in the model test
/// (`RUSTFLAGS="--cfg loom" cargo test --release -p auv_core --lib parallel::loom_model`),
/// which runs the same protocol under every interleaving loom can reach.
#[cfg(not(all(loom, test)))]
mod sync {
    pub(super) use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    pub(super) use std::sync::{Arc, Mutex};
    pub(super) use std::thread::{self, JoinHandle, Thread};

    /// The slot's job cell (see `Slot::job` for the protocol that makes access exclusive).
    pub(super) struct JobCell<T>(std::cell::UnsafeCell<T>);

    impl<T: Copy> JobCell<T> {
        pub(super) fn new(v: T) -> Self {
            JobCell(std::cell::UnsafeCell::new(v))
        }

        /// # Safety
        /// No write may happen concurrently.
        pub(super) unsafe fn get(&self) -> T {
            // SAFETY: the caller's contract.
            unsafe { *self.0.get() }
        }

        /// # Safety
        /// No other access may happen concurrently.
        pub(super) unsafe fn set(&self, v: T) {
            // SAFETY: the caller's contract.
            unsafe { *self.0.get() = v }
        }
    }

    /// Whether the waits use the timed spin-then-park policy (always, outside the model).
    pub(super) const TIMED: bool = true;

    /// Nothing: a `SeqCst` store followed by a `SeqCst` load already has the order the
    /// sleep/wake hand-shake needs (see the model's version).
    #[inline(always)]
    pub(super) fn store_load_fence() {}
}

#[cfg(all(loom, test))]
mod sync {
    pub(super) use loom::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    pub(super) use loom::sync::{Arc, Mutex};
    pub(super) use loom::thread::{self, JoinHandle, Thread};

    /// The slot's job cell; loom checks that accesses never overlap.
    pub(super) struct JobCell<T>(loom::cell::UnsafeCell<T>);

    impl<T: Copy> JobCell<T> {
        pub(super) fn new(v: T) -> Self {
            JobCell(loom::cell::UnsafeCell::new(v))
        }

        pub(super) unsafe fn get(&self) -> T {
            self.0.with(|p| unsafe { *p })
        }

        pub(super) unsafe fn set(&self, v: T) {
            self.0.with_mut(|p| unsafe { *p = v })
        }
    }

    /// The model has no clock: a wait parks at once (the spinning and lingering are timing
    /// optimisations in front of the same park protocol).
    pub(super) const TIMED: bool = false;

    /// loom treats `SeqCst` loads and stores as acquire/release (its README), which lets a
    /// store and a later load of another atomic reorder, a false deadlock in the sleep/wake
    /// hand-shake. A `SeqCst` fence between them, which loom models, restores what the
    /// `SeqCst` accesses of the real code guarantee (their single total order).
    pub(super) fn store_load_fence() {
        loom::sync::atomic::fence(Ordering::SeqCst);
    }
}

/// Smallest batch for which the automatic thread count ([`ThreadSetting::Auto`]) uses more
/// than one thread. Measured on the reference machine (2-core Xeon, Sapphire Rapids, VM)
/// through `TrackingVectorEnv.step` with 0, 300 and 1000 µs of other work between steps: two
/// threads against one gave 0.9-1.3× at 1024 envs and 1.4-2.4× from 2048 envs on.
pub const PARALLEL_MIN_ENVS: usize = 2048;

/// Most threads a batch accepts.
pub const MAX_THREADS: usize = 64;

/// How long an idle worker spins (busy) for the next job.
pub const SPIN: Duration = Duration::from_micros(50);

/// How long an idle worker then keeps polling with `yield_now` (other runnable threads get
/// the core) before parking. Waking a parked worker costs on the order of 100 µs on the
/// reference VM (a halted vCPU), so the worker stays awake across the policy's time between
/// two steps of a training loop.
pub const LINGER: Duration = Duration::from_millis(2);

/// How many threads a batch steps on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThreadSetting {
    /// One thread below [`PARALLEL_MIN_ENVS`] envs, all available cores from there on.
    Auto,
    /// Exactly this many threads (1 steps on the calling thread), whatever the batch size.
    Fixed(usize),
}

/// The number of cores the process may use (1 if unknown).
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A job: `f(k)` runs part `k`. Borrowed from the caller's stack; see [`Pool::run`].
type Job = *const (dyn Fn(usize) + Sync);

/// The pool that ran a job last. Only its workers linger after a job: the workers of every
/// other pool (another batch of the same process, idle now) park at once instead of competing
/// for the cores.
/// (Plain std atomics also in the model: they only choose between lingering and parking.)
static ACTIVE_POOL: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
static NEXT_POOL_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// The hand-off cell between the caller and one worker.
struct Slot {
    /// Bumped by the caller to post a job.
    seq: AtomicU64,
    /// Set by the worker to the `seq` it finished.
    done: AtomicU64,
    /// True while the worker is (about to be) parked.
    sleeping: AtomicBool,
    /// Set when the worker should exit.
    stop: AtomicBool,
    /// Set by the worker once its thread runs (see [`Pool::new`]).
    started: AtomicBool,
    /// The posted job; written before `seq` is bumped, read after it is observed.
    job: JobCell<Option<Job>>,
    /// A panic payload of the last job, handed back to the caller.
    panic: Mutex<Option<Box<dyn std::any::Any + Send>>>,
    /// The thread waiting for completion, to unpark it.
    waiter: Mutex<Option<Thread>>,
    /// The pool this slot belongs to (see [`ACTIVE_POOL`]).
    pool_id: u64,
}

// SAFETY: `job` is written only by the caller while the worker is idle (between `done == seq`
// and the next `seq` bump, with release/acquire ordering on `seq` and `done`), and read only
// by the worker after it acquired the new `seq`. The job itself is `Sync`.
unsafe impl Sync for Slot {}
// SAFETY: as above; the raw pointer is only dereferenced under that protocol.
unsafe impl Send for Slot {}

/// Worker threads with their hand-off slots.
struct Pool {
    id: u64,
    slots: Vec<Arc<Slot>>,
    handles: Vec<(JoinHandle<()>, Thread)>,
    /// Held for a whole `run`: clones of a batch share the pool, and the slots take one job at
    /// a time.
    busy: Mutex<()>,
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pool {{ workers: {} }}", self.slots.len())
    }
}

fn worker_loop(slot: &Slot, part: usize) {
    slot.started.store(true, Ordering::Release);
    let mut seen = 0u64;
    loop {
        // wait for a job: spin, then park
        let t0 = Instant::now();
        let mut spins = 0u32;
        let seq = loop {
            let s = slot.seq.load(Ordering::Acquire);
            if s != seen {
                break s;
            }
            if slot.stop.load(Ordering::Acquire) {
                return;
            }
            if sync::TIMED {
                spins = spins.wrapping_add(1);
                if !spins.is_multiple_of(64) {
                    std::hint::spin_loop();
                    continue;
                }
                let idle = t0.elapsed();
                let active = ACTIVE_POOL.load(std::sync::atomic::Ordering::Relaxed) == slot.pool_id;
                if active && idle < SPIN {
                    continue;
                }
                if active && idle < LINGER {
                    thread::yield_now();
                    continue;
                }
            }
            slot.sleeping.store(true, Ordering::SeqCst);
            sync::store_load_fence();
            if slot.seq.load(Ordering::SeqCst) == seen && !slot.stop.load(Ordering::SeqCst) {
                thread::park();
            }
            slot.sleeping.store(false, Ordering::SeqCst);
        };
        // SAFETY: the caller wrote `job` before publishing `seq` (release), we acquired it.
        let job = unsafe { slot.job.get() };
        if let Some(job) = job {
            // SAFETY: the caller keeps the job alive until it has seen `done == seq`.
            let result = catch_unwind(AssertUnwindSafe(|| unsafe { (*job)(part) }));
            if let Err(payload) = result {
                if let Ok(mut p) = slot.panic.lock() {
                    *p = Some(payload);
                }
            }
        }
        slot.done.store(seq, Ordering::SeqCst);
        if let Ok(w) = slot.waiter.lock() {
            if let Some(t) = w.as_ref() {
                t.unpark();
            }
        }
        seen = seq;
    }
}

/// Starts worker `k` (0-based) running `f`.
fn spawn_worker(k: usize, f: impl FnOnce() + Send + 'static) -> std::io::Result<JoinHandle<()>> {
    #[cfg(all(test, not(loom)))]
    if tests::FAIL_SPAWN_AT.with(|c| c.get()) == Some(k) {
        return Err(std::io::Error::other("injected spawn failure"));
    }
    thread::Builder::new().name(format!("auv-batch-{}", k + 1)).spawn(f)
}

/// Waits for every posted worker, even while unwinding (the job borrows the caller's stack).
struct WaitAll<'a> {
    slots: &'a [Arc<Slot>],
    seqs: [u64; MAX_THREADS],
    count: usize,
}

impl Drop for WaitAll<'_> {
    fn drop(&mut self) {
        for (slot, &seq) in self.slots.iter().zip(&self.seqs).take(self.count) {
            let t0 = Instant::now();
            while slot.done.load(Ordering::Acquire) != seq {
                if !sync::TIMED {
                    // the model checks that the worker's unpark alone always wakes this wait
                    thread::park();
                } else if t0.elapsed() < SPIN {
                    std::hint::spin_loop();
                } else {
                    // the worker unparks this thread when done; a timeout guards a lost race
                    #[cfg(not(all(loom, test)))]
                    thread::park_timeout(Duration::from_micros(200));
                }
            }
            // SAFETY: the worker is done with this job and waits for the next `seq`.
            unsafe { slot.job.set(None) };
        }
    }
}

impl Pool {
    fn new(workers: usize) -> Result<Self> {
        let id = NEXT_POOL_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        // built in place: on an error the pool drops, which stops and joins the workers
        // already started (none leaks)
        let mut pool =
            Pool { id, slots: Vec::with_capacity(workers), handles: Vec::with_capacity(workers), busy: Mutex::new(()) };
        for k in 0..workers {
            let slot = Arc::new(Slot {
                seq: AtomicU64::new(0),
                done: AtomicU64::new(0),
                sleeping: AtomicBool::new(false),
                stop: AtomicBool::new(false),
                started: AtomicBool::new(false),
                job: JobCell::new(None),
                panic: Mutex::new(None),
                waiter: Mutex::new(None),
                pool_id: id,
            });
            let s = Arc::clone(&slot);
            let h = spawn_worker(k, move || worker_loop(&s, k + 1))
                .map_err(|e| AuvError::invalid("num_threads", workers + 1, format!("cannot start the threads: {e}")))?;
            #[cfg(all(test, not(loom)))]
            tests::SPAWNED.with(|v| v.borrow_mut().push(Arc::downgrade(&slot)));
            let t = h.thread().clone();
            pool.slots.push(slot);
            pool.handles.push((h, t));
        }
        // wait until every worker runs: a thread's start-up (its OS name, its thread-locals)
        // then happens here, not during the first steps
        for slot in &pool.slots {
            while !slot.started.load(Ordering::Acquire) {
                thread::yield_now();
            }
        }
        Ok(pool)
    }

    /// Runs `f(0)` on the calling thread and `f(k)` on worker `k` for `k < parts`, and returns
    /// when all are done. A panic in a part is resumed here after every part finished.
    fn run(&self, parts: usize, f: &(dyn Fn(usize) + Sync)) {
        // a panic of an earlier run leaves the pool consistent (every part was waited for)
        let _busy = self.busy.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        ACTIVE_POOL.store(self.id, std::sync::atomic::Ordering::Relaxed);
        let workers = parts.saturating_sub(1).min(self.slots.len());
        let me = thread::current();
        // SAFETY: only the lifetime is erased. `WaitAll` (also on unwinding) does not return
        // before every worker has finished with `f`, so `f` outlives every use of the pointer.
        let job: Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), Job>(f) };
        let mut wait = WaitAll { slots: &self.slots, seqs: [0; MAX_THREADS], count: 0 };
        for (k, slot) in self.slots.iter().take(workers).enumerate() {
            if let Ok(mut w) = slot.waiter.lock() {
                *w = Some(me.clone());
            }
            // SAFETY: the worker is idle (its `done` equals its last `seq`, waited for by the
            // previous `WaitAll`), so nothing reads `job` concurrently.
            unsafe { slot.job.set(Some(job)) };
            let seq = slot.seq.load(Ordering::Relaxed) + 1;
            if let Some(s) = wait.seqs.get_mut(k) {
                *s = seq;
            }
            wait.count = k + 1;
            slot.seq.store(seq, Ordering::SeqCst);
            sync::store_load_fence();
            if slot.sleeping.load(Ordering::SeqCst) {
                if let Some((_, t)) = self.handles.get(k) {
                    t.unpark();
                }
            }
        }
        let mine = catch_unwind(AssertUnwindSafe(|| f(0)));
        drop(wait);
        // collect every worker's payload, also when part 0 panicked: one left in its slot
        // would be resumed by the next, successful run
        let mut first = mine.err();
        for slot in self.slots.iter().take(workers) {
            let payload = slot.panic.lock().ok().and_then(|mut p| p.take());
            if first.is_none() {
                first = payload;
            }
        }
        if let Some(payload) = first {
            resume_unwind(payload);
        }
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        for (slot, (_, t)) in self.slots.iter().zip(&self.handles) {
            slot.stop.store(true, Ordering::SeqCst);
            t.unpark();
        }
        for (h, _) in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

/// The threads of one batch: the calling thread alone, or with a pool of workers.
#[derive(Debug, Clone)]
pub struct Threads {
    setting: ThreadSetting,
    count: usize,
    pool: Option<Arc<Pool>>,
}

impl Threads {
    /// The threads for `setting` and a batch of `n` envs; starts the workers when more than one
    /// thread is used.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] (field `num_threads`) for 0 or more than [`MAX_THREADS`]
    /// threads, or when the operating system refuses to start them.
    pub fn new(setting: ThreadSetting, n: usize) -> Result<Self> {
        let count = match setting {
            ThreadSetting::Auto => {
                if n >= PARALLEL_MIN_ENVS {
                    available_threads().min(MAX_THREADS)
                } else {
                    1
                }
            }
            ThreadSetting::Fixed(t) => {
                if t == 0 || t > MAX_THREADS {
                    return Err(AuvError::invalid("num_threads", t, format!("must be in [1, {MAX_THREADS}]")));
                }
                t
            }
        };
        let pool = if count > 1 { Some(Arc::new(Pool::new(count - 1)?)) } else { None };
        Ok(Threads { setting, count, pool })
    }

    /// The setting this was built from.
    pub fn setting(&self) -> ThreadSetting {
        self.setting
    }

    /// Number of threads a step runs on.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Whether [`Threads::run`] with `parts` parts runs them all at the same time (part 0 on
    /// the calling thread, each other part on its own worker), so that part 0 may wait for the
    /// others; otherwise they run one after the other on the calling thread.
    pub(crate) fn runs_concurrently(&self, parts: usize) -> bool {
        self.pool.as_ref().is_some_and(|p| parts > 1 && parts - 1 <= p.slots.len())
    }

    /// Runs `f(k)` for `k < parts` (at most [`Threads::count`]), part 0 on the calling thread.
    pub(crate) fn run(&self, parts: usize, f: &(dyn Fn(usize) + Sync)) {
        match &self.pool {
            Some(pool) if parts > 1 => pool.run(parts, f),
            _ => {
                for k in 0..parts.max(1) {
                    f(k);
                }
            }
        }
    }
}

/// A cell handed to exactly one part of a [`Threads::run`]: part `k` takes slot `k`.
pub(crate) struct PartSlot<T>(UnsafeCell<Option<T>>);

// SAFETY: each slot is taken by one part only (the callers index slots by their part number),
// so no two threads access the same slot.
unsafe impl<T: Send> Sync for PartSlot<T> {}

impl<T> PartSlot<T> {
    pub(crate) fn new(v: Option<T>) -> Self {
        PartSlot(UnsafeCell::new(v))
    }

    /// Takes the value.
    ///
    /// # Safety
    /// No other thread may access this slot at the same time.
    pub(crate) unsafe fn take(&self) -> Option<T> {
        // SAFETY: exclusive access is the caller's contract.
        unsafe { (*self.0.get()).take() }
    }
}

#[cfg(all(test, not(loom)))]
mod tests {
    use super::*;
    use std::cell::{Cell, RefCell};
    use std::sync::atomic::AtomicUsize;
    use std::sync::Weak;

    thread_local! {
        /// `Pool::new` on this thread fails to start worker `k` (0-based).
        pub(super) static FAIL_SPAWN_AT: Cell<Option<usize>> = const { Cell::new(None) };
        /// The slots of the workers `Pool::new` started on this thread.
        pub(super) static SPAWNED: RefCell<Vec<Weak<Slot>>> = const { RefCell::new(Vec::new()) };
    }

    #[test]
    fn a_failed_start_joins_the_workers_already_started() {
        SPAWNED.with(|v| v.borrow_mut().clear());
        FAIL_SPAWN_AT.with(|c| c.set(Some(2)));
        let r = Threads::new(ThreadSetting::Fixed(5), 0);
        FAIL_SPAWN_AT.with(|c| c.set(None));
        let e = r.unwrap_err();
        assert!(e.to_string().contains("injected spawn failure"), "{e}");
        let spawned = SPAWNED.with(|v| v.borrow().clone());
        assert_eq!(spawned.len(), 2);
        // each worker holds its slot until its thread ends; `Pool`'s drop joined them
        assert!(spawned.iter().all(|w| w.upgrade().is_none()));
        // without the fault the same setting starts
        assert_eq!(Threads::new(ThreadSetting::Fixed(5), 0).unwrap().count(), 5);
    }

    #[test]
    fn auto_uses_one_thread_for_small_batches_and_fixed_is_checked() {
        assert_eq!(Threads::new(ThreadSetting::Auto, 10).unwrap().count(), 1);
        assert_eq!(Threads::new(ThreadSetting::Fixed(3), 10).unwrap().count(), 3);
        assert!(Threads::new(ThreadSetting::Fixed(0), 10).is_err());
        assert!(Threads::new(ThreadSetting::Fixed(MAX_THREADS + 1), 10).is_err());
        let big = Threads::new(ThreadSetting::Auto, PARALLEL_MIN_ENVS).unwrap();
        assert_eq!(big.count(), available_threads().min(MAX_THREADS));
    }

    #[test]
    fn every_part_runs_exactly_once_per_call_including_after_parking() {
        let t = Threads::new(ThreadSetting::Fixed(4), 0).unwrap();
        let hits: Vec<AtomicUsize> = (0..4).map(|_| AtomicUsize::new(0)).collect();
        for round in 0..200 {
            if round % 50 == 0 {
                std::thread::sleep(SPIN * 4); // let the workers park
            }
            t.run(4, &|k| {
                hits[k].fetch_add(1, Ordering::Relaxed);
            });
        }
        assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 200));
        t.run(2, &|k| assert!(k < 2));
    }

    #[test]
    fn clones_sharing_the_pool_can_run_from_two_threads() {
        let t = Threads::new(ThreadSetting::Fixed(2), 0).unwrap();
        let u = t.clone();
        let total = AtomicUsize::new(0);
        std::thread::scope(|s| {
            for threads in [&t, &u] {
                let total = &total;
                s.spawn(move || {
                    for _ in 0..500 {
                        threads.run(2, &|_| {
                            total.fetch_add(1, Ordering::Relaxed);
                        });
                    }
                });
            }
        });
        assert_eq!(total.load(Ordering::Relaxed), 2000);
    }

    #[test]
    fn a_panicking_part_is_resumed_on_the_caller_after_all_parts_finished() {
        let t = Threads::new(ThreadSetting::Fixed(2), 0).unwrap();
        let finished = AtomicUsize::new(0);
        let r = catch_unwind(AssertUnwindSafe(|| {
            t.run(2, &|k| {
                if k == 1 {
                    panic!("part 1 fails");
                }
                std::thread::sleep(Duration::from_millis(5));
                finished.fetch_add(1, Ordering::SeqCst);
            })
        }));
        assert!(r.is_err());
        assert_eq!(finished.load(Ordering::SeqCst), 1);
        // both parts panicking: neither payload outlives the run
        let r = catch_unwind(AssertUnwindSafe(|| t.run(2, &|k| panic!("part {k} fails"))));
        assert!(r.is_err());
        assert!(catch_unwind(AssertUnwindSafe(|| t.run(2, &|_| {}))).is_ok());
        // the pool still works
        let n = AtomicUsize::new(0);
        t.run(2, &|_| {
            n.fetch_add(1, Ordering::SeqCst);
        });
        assert_eq!(n.load(Ordering::SeqCst), 2);
    }
}

/// The `loom` model of the hand-off (run with `RUSTFLAGS="--cfg loom" cargo test --release -p
/// auv_core --lib parallel::loom_model`; `tests/run_all.sh` does). The pool's own code runs,
/// on loom's atomics, mutexes, park/unpark and cell (which reports overlapping accesses to
/// the job slot); only the timed spinning in front of the park protocol is left out (loom
/// has no clock), and `WaitAll` waits on park alone, without the 200 µs timeout, so a lost
/// wake-up would show up as a deadlock.
#[cfg(all(test, loom))]
mod loom_model {
    use super::*;
    use loom::sync::atomic::AtomicUsize;

    /// The explorer, bounded to 3 preemptions per execution (loom's advice for CI; bugs
    /// need few), which keeps each test to seconds in release.
    fn model() -> loom::model::Builder {
        let mut b = loom::model::Builder::new();
        b.preemption_bound = Some(3);
        b
    }

    /// One worker, two consecutive jobs: each part runs exactly once per job, the caller
    /// returns only after the worker finished, and the second post races the worker going to
    /// park after the first.
    #[test]
    fn two_jobs_on_one_worker() {
        model().check(|| {
            let pool = Pool::new(1).unwrap();
            let hits = [AtomicUsize::new(0), AtomicUsize::new(0)];
            for round in 1..=2 {
                pool.run(2, &|k| {
                    hits[k].fetch_add(1, Ordering::Relaxed);
                });
                assert_eq!(hits[0].load(Ordering::Relaxed), round);
                assert_eq!(hits[1].load(Ordering::Relaxed), round);
            }
        });
    }

    /// Two workers, one job each, then the pool is dropped: every part runs once and the drop
    /// (stop, unpark, join) never hangs, whether a worker is parked or about to park.
    #[test]
    fn one_job_on_two_workers_then_shutdown() {
        model().check(|| {
            let pool = Pool::new(2).unwrap();
            let total = AtomicUsize::new(0);
            pool.run(3, &|_| {
                total.fetch_add(1, Ordering::Relaxed);
            });
            assert_eq!(total.load(Ordering::Relaxed), 3);
            drop(pool);
        });
    }

    /// A pool dropped without any job: the workers, parked or not yet, stop.
    #[test]
    fn an_idle_pool_shuts_down() {
        model().check(|| {
            drop(Pool::new(2).unwrap());
        });
    }
}
