//! The performance constants of the particle filters, in one place. None of them changes a
//! result except [`CHUNK`], which fixes the order of every sum over the particles (and so
//! the bits of a run: changing it changes the numbers, on every thread count alike). Each
//! says what it trades.

/// Particle count from which a prediction pass goes to the thread pool. Below, rayon's
/// dispatch (a fork-join of a few microseconds) costs more than predicting the particles on
/// the calling thread.
pub(crate) const PARALLEL_MIN_PREDICT: usize = 512;

/// Particle count from which an update pass (and normalisation, resampling, the segment's
/// moments) goes to the thread pool. Lower than the prediction's: an update does more work
/// per particle, so the dispatch pays for itself sooner.
pub(crate) const PARALLEL_MIN_UPDATE: usize = 256;

/// Particle count from which the update prefetches each particle's map path ahead of use.
/// Trades a few wasted loads for hidden memory latency: from here the webmap's maps (about
/// 3 KiB a particle before sharing) no longer fit a 2 MiB L2. Measured, two loops: no change
/// at 100 and 600 particles, faster at 1000 and more.
pub(crate) const PREFETCH_MIN_PARTICLES: usize = 1000;

/// Particles per task of a parallel pass over the particles. Smaller tasks balance the
/// threads better but cost more in claiming (one lock per task).
pub(crate) const MIN_TASK: usize = 128;

/// Particles per chunk of a reduction: sums run over these fixed chunks and are combined in
/// chunk order, so a reduction gives the same bits on any number of threads. Larger chunks
/// leave fewer tasks to balance; smaller ones cost more partial sums. Changing it changes
/// the rounding of every estimate.
pub(crate) const CHUNK: usize = 256;

/// Particles advanced side by side in FastSLAM 1.0's prediction, as structure of arrays:
/// eight doubles fill one AVX-512 register, two AVX2 or four SSE2 ones, and the chains of
/// arithmetic of one vector overlap those of the others. More lanes overlap more but need
/// more registers live at once. No result depends on it.
pub(crate) const LANES: usize = 8;

/// Most control steps FastSLAM 1.0 predicts in one pass between updates. Longer segments
/// save forks but keep one set of moments per step alive for the whole pass.
pub(crate) const MAX_SEGMENT: usize = 64;
