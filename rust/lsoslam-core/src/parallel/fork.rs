//! Fork-join over fixed chunks, and workers that poll for work for the length of a run.
//!
//! Why not rayon's own splitting: a filter update is a handful of passes over the particles,
//! each a fork-join of tens to hundreds of microseconds at 1,000 particles. Rayon's idle
//! workers sleep after 32 rounds without work, and a joining thread sleeps while it waits for
//! a stolen half; on a virtual machine each sleep costs a wake-up of an idle virtual CPU that
//! can take longer than the pass (one to two sleeps per update per thread were measured).
//! Here a pass is a list of chunks that threads claim one at a time, and the forking thread
//! waits for the last chunk by polling rather than sleeping. During [`ParticleFilter::run`]
//! ([`Polling`]) the other workers poll too, so a pass starts without a wake-up.
//!
//! Invariant: a chunk's result depends only on the chunk, never on the thread that claims it
//! or the order of claims; results come back in chunk order. So every pass gives the same bits
//! on any number of threads.
//!
//! [`ParticleFilter::run`]: crate::fastslam::ParticleFilter::run

use std::cell::Cell;
use std::collections::VecDeque;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use std::time::{Duration, Instant};

/// `f(c, item c)` for every item of `items` (typically disjoint chunks of the particle set),
/// results in item order, on the current rayon pool (callers install into the filter's pool
/// first). The calling thread always takes part. It returns only after `f` has returned for
/// every item; if one panics, it re-raises the panic once every claimer has stopped
/// (`parallel::clone_drawn`'s `unsafe` relies on both).
///
/// With `T` claimers (the pool's threads, at most one per core) the items are split into `T`
/// contiguous runs, claimer `k` taking its own run from the front and, once that is empty,
/// the others' from the back. The calling thread is always claimer 0 and, in a two-thread
/// pool, the other worker claimer 1, so a particle's chunk is claimed by the same core from
/// pass to pass unless timing makes the other steal it (the passes after the update read what
/// it wrote; handed to the other core at random, they cost twice their one-thread time).
pub(crate) fn map_chunks<I, T, F>(items: I, f: F) -> Vec<T>
where
    I: ExactSizeIterator + Send,
    I::Item: Send,
    T: Send,
    F: Fn(usize, I::Item) -> T + Sync,
{
    let n = items.len();
    let claimers = rayon::current_num_threads().min(cores()).min(n);
    if claimers <= 1 {
        return items.enumerate().map(|(c, item)| f(c, item)).collect();
    }
    let mut runs: Vec<Run<I::Item>> = (0..claimers)
        .map(|k| VecDeque::with_capacity(run_start(k + 1, n, claimers) - run_start(k, n, claimers)))
        .collect();
    let mut k = 0;
    for (c, item) in items.enumerate() {
        while c >= run_start(k + 1, n, claimers) {
            k += 1;
        }
        runs[k].push_back((c, item));
    }
    let runs: Vec<Mutex<Run<I::Item>>> = runs.into_iter().map(Mutex::new).collect();
    let results: Mutex<Vec<(usize, T)>> = Mutex::new(Vec::with_capacity(n));
    let finished = AtomicUsize::new(0);
    let take = |k: usize, own: bool| {
        let mut run = runs[k].lock().unwrap_or_else(PoisonError::into_inner);
        if own {
            run.pop_front()
        } else {
            run.pop_back()
        }
    };
    let claim = |me: usize| {
        // Counts this claimer as finished even if `f` panics, so the wait below ends and the
        // scope re-raises the panic.
        let _done = Finished(&finished);
        let mut mine = Vec::new();
        let order = std::iter::once(me).chain((1..claimers).map(|d| (me + d) % claimers));
        for k in order {
            while let Some((c, item)) = take(k, k == me) {
                mine.push((c, f(c, item)));
            }
        }
        results
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .append(&mut mine);
    };
    let claim = &claim;
    // While forking, this thread takes no polling job (it would hold the thread for a run).
    let _busy = Busy::enter();
    rayon::in_place_scope(|scope| {
        for me in 1..claimers {
            scope.spawn(move |_| claim(me));
        }
        claim(0);
        // On a worker, claimers still queued are run by this thread (they find no chunk and
        // return). Elsewhere the scope's end blocks until the pool has run them.
        if rayon::current_thread_index().is_some() {
            while finished.load(Ordering::Acquire) < claimers {
                idle();
            }
        }
    });
    let mut results = results.into_inner().unwrap_or_else(PoisonError::into_inner);
    results.sort_unstable_by_key(|(c, _)| *c);
    debug_assert_eq!(results.len(), n);
    results.into_iter().map(|(_, t)| t).collect()
}

/// The machine's cores as the standard library counts them (read once: on Linux it reads the
/// cgroup's files).
fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// One claimer's items with their indices, claimed from the front by their owner and from the
/// back by the others.
type Run<Item> = VecDeque<(usize, Item)>;

/// First item of claimer `k`'s run when `n` items are split into `claimers` runs.
fn run_start(k: usize, n: usize, claimers: usize) -> usize {
    k * n / claimers
}

/// Marks one claimer as finished when dropped.
struct Finished<'a>(&'a AtomicUsize);

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        self.0.fetch_add(1, Ordering::Release);
    }
}

/// One round of waiting: run a pending job of the pool if there is one, else give the core
/// to any other runnable thread.
fn idle() -> bool {
    match rayon::yield_now() {
        Some(rayon::Yield::Executed) => true,
        _ => {
            std::thread::yield_now();
            false
        }
    }
}

/// How long a polling worker goes without finding work before it returns to rayon's sleep
/// for the rest of the run (the broadcast is not repeated). Long enough to bridge the serial
/// stretches of a run (at 2 ms the pollers of a two-loop FastSLAM 2.0 run at 1,000 particles
/// gave up mid-run in 4 of 5 runs), short enough that a long serial stretch, or an installing
/// thread taken by a long foreign job, does not keep a core spinning.
const MAX_IDLE: Duration = Duration::from_millis(20);

thread_local! {
    /// This thread is running a [`Polling`] run's body, forking a pass, or polling: a polling
    /// job that reaches it (from a wait) returns at once instead of holding it.
    static BUSY: Cell<bool> = const { Cell::new(false) };
}

/// Sets this thread's `BUSY` while alive and restores the previous value when dropped. Not
/// `Send`: it belongs to the thread whose flag it set.
struct Busy {
    was: bool,
    _thread_bound: PhantomData<*const ()>,
}

impl Busy {
    fn enter() -> Self {
        Self {
            was: BUSY.replace(true),
            _thread_bound: PhantomData,
        }
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        BUSY.set(self.was);
    }
}

/// While alive, keeps `min(threads, cores) - 1` of the pool's other workers polling for work
/// instead of sleeping. Start it on the thread that runs the run's body inside the pool;
/// dropping it lets the pollers return.
///
/// Filters cloned from one another share a pool; a thread of it that waits outside any pass
/// (at a join of some other rayon work) can still pick up a run's polling job and poll for
/// that run until the run ends or idles.
pub(crate) struct Polling {
    stop: Arc<AtomicBool>,
    /// Dropped after `stop` is set (fields drop after `Drop::drop`).
    _busy: Busy,
}

impl Polling {
    pub(crate) fn start(pool: &rayon::ThreadPool) -> Self {
        let busy = Busy::enter();
        let stop = Arc::new(AtomicBool::new(false));
        let active = Arc::new(AtomicUsize::new(0));
        let wanted = pool.current_num_threads().min(cores()).saturating_sub(1);
        if wanted > 0 {
            // The count of workers polling now, shared by the pollers only.
            let (flag, count) = (Arc::clone(&stop), active);
            pool.spawn_broadcast(move |_| poll(&flag, &count, wanted));
        }
        Self { stop, _busy: busy }
    }
}

impl Drop for Polling {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
    }
}

/// A worker's polling loop: runs the pool's jobs as they appear until `stop`, or until it has
/// found none for [`MAX_IDLE`]. At most `wanted` workers poll at once.
fn poll(stop: &AtomicBool, active: &AtomicUsize, wanted: usize) {
    if BUSY.get() || stop.load(Ordering::Acquire) {
        return;
    }
    if active.fetch_add(1, Ordering::AcqRel) >= wanted {
        active.fetch_sub(1, Ordering::AcqRel);
        return;
    }
    let _busy = Busy::enter();
    let mut idle_since: Option<Instant> = None;
    while !stop.load(Ordering::Acquire) {
        if idle() {
            idle_since = None;
        } else if idle_since.get_or_insert_with(Instant::now).elapsed() > MAX_IDLE {
            break;
        }
    }
    active.fetch_sub(1, Ordering::AcqRel);
}

#[cfg(test)]
mod tests {
    use super::*;

    type Outcome = Result<(), rayon::ThreadPoolBuildError>;

    fn pool(threads: usize) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build()
    }

    /// Keeps this thread busy for `time`; returns its index in the pool.
    fn busy(time: Duration) -> Option<usize> {
        let t = Instant::now();
        while t.elapsed() < time {
            std::hint::spin_loop();
        }
        rayon::current_thread_index()
    }

    /// Results come back in chunk order, each chunk seen once, on any number of threads, with
    /// and without pollers.
    #[test]
    fn every_chunk_once_in_order() -> Outcome {
        for threads in [1, 2, 3, 8] {
            let pool = pool(threads)?;
            for n in [0, 1, 2, 7, 64] {
                let mut data: Vec<u64> = (0..n).collect();
                let expected: Vec<u64> = data.chunks(3).map(|c| c.iter().sum::<u64>()).collect();
                let out = pool.install(|| {
                    let _polling = (threads > 1).then(|| Polling::start(&pool));
                    map_chunks(data.chunks_mut(3), |c, chunk| {
                        chunk.iter_mut().for_each(|v| *v += 1);
                        assert_eq!(chunk[0], 3 * c as u64 + 1);
                        chunk.iter().map(|v| v - 1).sum::<u64>()
                    })
                });
                assert_eq!(out, expected, "{threads} threads, {n} items");
                assert_eq!(data, (1..=n).collect::<Vec<_>>());
            }
        }
        Ok(())
    }

    /// Chunks do run on more than one thread when the pool and the machine have them.
    #[test]
    fn chunks_spread_over_threads() -> Outcome {
        if cores() < 2 {
            return Ok(());
        }
        let pool = pool(2)?;
        let threads = pool.install(|| {
            let _polling = Polling::start(&pool);
            let ids = map_chunks(0..64usize, |_, _| busy(Duration::from_millis(2)));
            let mut ids: Vec<_> = ids.into_iter().flatten().collect();
            ids.sort_unstable();
            ids.dedup();
            ids.len()
        });
        assert_eq!(threads, 2);
        Ok(())
    }

    /// The runs split the items into contiguous, covering pieces in claimer order.
    #[test]
    fn runs_cover_the_items() {
        for claimers in 1..6 {
            for n in claimers..40 {
                let starts: Vec<usize> =
                    (0..=claimers).map(|k| run_start(k, n, claimers)).collect();
                assert_eq!((starts[0], starts[claimers]), (0, n));
                assert!(starts.windows(2).all(|w| w[0] < w[1]), "{starts:?}");
            }
        }
    }

    /// On two threads the calling thread starts at the first chunk and the other worker at
    /// the first chunk of the second half, so a chunk index stays on one thread from pass to
    /// pass (each chunk here takes 10 ms, far longer than the other worker needs to start).
    #[test]
    fn each_thread_starts_on_its_own_half() -> Outcome {
        if cores() < 2 {
            return Ok(());
        }
        let pool = pool(2)?;
        let (me, threads) = pool.install(|| {
            let _polling = Polling::start(&pool);
            let threads = map_chunks(0..8usize, |_, _| busy(Duration::from_millis(10)));
            (rayon::current_thread_index(), threads)
        });
        assert_eq!(threads[0], me);
        assert_ne!(threads[4], me);
        Ok(())
    }

    /// A panic in a chunk reaches the caller instead of leaving it waiting.
    #[test]
    fn a_panicking_chunk_propagates() -> Outcome {
        let pool = pool(2)?;
        let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| {
                map_chunks(0..8usize, |c, _| {
                    if c == 5 {
                        std::panic::panic_any("chunk five");
                    }
                    c
                })
            })
        }));
        let payload = caught.err().and_then(|p| p.downcast::<&str>().ok());
        assert_eq!(payload.as_deref(), Some(&"chunk five"));
        Ok(())
    }

    /// The installing thread is marked busy while the guard lives (so a polling job reaching
    /// it returns at once) and unmarked when the guard is dropped; passes run in between.
    #[test]
    fn polling_marks_the_installing_thread_busy() -> Outcome {
        let pool = pool(2)?;
        pool.install(|| {
            let polling = Polling::start(&pool);
            assert!(BUSY.get());
            assert_eq!(map_chunks(0..4usize, |c, i| c + i), vec![0, 2, 4, 6]);
            assert!(BUSY.get());
            drop(polling);
            assert!(!BUSY.get());
        });
        Ok(())
    }
}
