//! Parallel passes over the particle set: fork-join over fixed chunks ([`fork`]) and the
//! chunked helpers the filters call, each with a serial path for small sets.
//!
//! Invariant (the determinism promise): an item's result depends only on the item and its
//! index, and a reduction sums fixed chunks of [`CHUNK`] items combined in chunk order. So
//! for one seed every pass gives the same bits whether it runs serially or on any number of
//! threads.

pub(crate) mod fork;
pub(crate) mod tuning;

pub(crate) use tuning::{
    CHUNK, LANES, MAX_SEGMENT, MIN_TASK, PARALLEL_MIN_PREDICT, PARALLEL_MIN_UPDATE,
    PREFETCH_MIN_PARTICLES,
};

/// `work` inside `pool`; without one, on the calling thread (the passes in it then fork on
/// rayon's global pool).
pub(crate) fn in_pool<R: Send>(
    pool: Option<&rayon::ThreadPool>,
    work: impl FnOnce() -> R + Send,
) -> R {
    match pool {
        Some(pool) => pool.install(work),
        None => work(),
    }
}

/// `f` over the chunks `0..CHUNK, CHUNK..2 CHUNK, ...` of `0..n`, in order; on the pool when
/// `parallel` and there is more than one chunk.
pub(crate) fn chunk_results<T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    n: usize,
    f: F,
) -> Vec<T>
where
    T: Send,
    F: Fn(std::ops::Range<usize>) -> T + Send + Sync,
{
    let ranges: Vec<std::ops::Range<usize>> = (0..n)
        .step_by(CHUNK)
        .map(|s| s..(s + CHUNK).min(n))
        .collect();
    if !parallel || ranges.len() < 2 {
        return ranges.into_iter().map(f).collect();
    }
    let work = || fork::map_chunks(ranges.into_iter(), |_, r| f(r));
    in_pool(pool, work)
}

/// `f(chunk index, a chunk, b chunk)` over the matching `CHUNK`-long chunks of `a` and `b`,
/// results in chunk order; on the pool when `parallel`.
pub(crate) fn map_chunk_pairs<A, B, T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    a: &mut [A],
    b: &mut [B],
    f: F,
) -> Vec<T>
where
    A: Send,
    B: Send,
    T: Send,
    F: Fn(usize, &mut [A], &mut [B]) -> T + Send + Sync,
{
    if !parallel {
        return a
            .chunks_mut(CHUNK)
            .zip(b.chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (x, y))| f(c, x, y))
            .collect();
    }
    let work = || {
        fork::map_chunks(a.chunks_mut(CHUNK).zip(b.chunks_mut(CHUNK)), |c, (x, y)| {
            f(c, x, y)
        })
    };
    in_pool(pool, work)
}

/// `f(i, particle, extra)` for every particle and its entry of `extra` (a log weight, a
/// heading's trigonometry), on the pool when `parallel`.
pub(crate) fn for_each_particle<P, T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &mut [P],
    log_weights: &mut [T],
    f: F,
) where
    P: Send + Sync,
    T: Send,
    F: Fn(usize, &mut P, &mut T) + Send + Sync,
{
    // Groups of one, and `()` results (the vector holds no memory).
    let each = |i: usize, ps: &mut [P], ws: &mut [T], _: &mut Vec<()>| {
        if let (Some(p), Some(w)) = (ps.first_mut(), ws.first_mut()) {
            f(i, p, w);
        }
    };
    map_particle_groups_ahead(pool, parallel, particles, log_weights, 1, |_, _| {}, each);
}

/// `f(index of the group's first particle, the group, its entries of `log_weights`, out)` over
/// consecutive groups of at most `group` particles inside each task chunk of [`MIN_TASK`], for
/// kernels that work across particles; `f` pushes one result per particle, and the results
/// come in particle order. On the pool when `parallel`.
/// `ahead(particle, 0)` is called for the particles of the group after next and
/// `ahead(particle, 1)` for those of the next group before each group.
pub(crate) fn map_particle_groups_ahead<P, T, R, A, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &mut [P],
    log_weights: &mut [T],
    group: usize,
    ahead: A,
    f: F,
) -> Vec<R>
where
    P: Send + Sync,
    T: Send,
    R: Send,
    A: Fn(&P, u32) + Send + Sync,
    F: Fn(usize, &mut [P], &mut [T], &mut Vec<R>) + Send + Sync,
{
    let group = group.max(1);
    let run = |start: usize, ps: &mut [P], ws: &mut [T]| {
        debug_assert_eq!(ps.len(), ws.len());
        let n = ps.len().min(ws.len());
        let mut out = Vec::with_capacity(n);
        for first in (0..n).step_by(group) {
            for (k, level) in [(first + 2 * group, 0), (first + group, 1)] {
                for p in ps.iter().skip(k).take(group) {
                    ahead(p, level);
                }
            }
            let end = (first + group).min(n);
            f(
                start + first,
                &mut ps[first..end],
                &mut ws[first..end],
                &mut out,
            );
        }
        out
    };
    if !parallel {
        return run(0, particles, log_weights);
    }
    let n = particles.len();
    let chunks = particles
        .chunks_mut(MIN_TASK)
        .zip(log_weights.chunks_mut(MIN_TASK));
    let work = || fork::map_chunks(chunks, |c, (ps, ws)| run(c * MIN_TASK, ps, ws));
    concat_parts(in_pool(pool, work), n)
}

/// `f(i, particle)` for every particle, results in particle order; on the pool when
/// `parallel`.
pub(crate) fn map_particles<P, T, F>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    particles: &[P],
    f: F,
) -> Vec<T>
where
    P: Sync,
    T: Send,
    F: Fn(usize, &P) -> T + Send + Sync,
{
    if !parallel {
        return particles.iter().enumerate().map(|(i, p)| f(i, p)).collect();
    }
    in_pool(pool, || map_task_chunks(particles.chunks(MIN_TASK), &f))
}

/// `items[i].clone()` for each `i` of `indices`, in order; on the pool when `parallel`, each
/// claimer of a chunk writing its copies straight into their places in the result, so no
/// thread moves them again and each copy stays in the cache of the core that made it, which
/// usually updates it next ([`fork::map_chunks`] gives a chunk to the same core from pass to
/// pass).
pub(crate) fn clone_drawn<T: Clone + Send + Sync>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    items: &[T],
    indices: &[usize],
) -> Vec<T> {
    if !parallel {
        return indices.iter().map(|&i| items[i].clone()).collect();
    }
    let n = indices.len();
    let mut out: Vec<T> = Vec::with_capacity(n);
    let slots = &mut out.spare_capacity_mut()[..n];
    let chunks = slots.chunks_mut(MIN_TASK).zip(indices.chunks(MIN_TASK));
    let work = || {
        fork::map_chunks(chunks, |_, (slots, drawn)| {
            for (slot, &i) in slots.iter_mut().zip(drawn) {
                slot.write(items[i].clone());
            }
        })
    };
    let chunks_done = in_pool(pool, work).len();
    assert_eq!(
        chunks_done,
        n.div_ceil(MIN_TASK),
        "a chunk of copies is missing"
    );
    // SAFETY: the first `n` slots are initialised. `map_chunks` returns only after every
    // chunk's closure has run to its end (a panic in one is re-raised, and then this line is
    // not reached: the copies made leak, nothing is read uninitialised), and the chunks of
    // `slots` and `indices` have equal lengths, so each slot got one `write`.
    #[allow(unsafe_code)]
    unsafe {
        out.set_len(n);
    }
    out
}

/// `consume` of each of `items`; on the pool when `parallel`, in halves split down to
/// [`MIN_TASK`] items (rayon's splitting: the calling thread starts on the first half, the
/// other threads steal the rest).
pub(crate) fn consume_each<T: Send>(
    pool: Option<&rayon::ThreadPool>,
    parallel: bool,
    items: Vec<T>,
    consume: impl Fn(T) + Send + Sync,
) {
    use rayon::prelude::*;
    if !parallel {
        items.into_iter().for_each(consume);
        return;
    }
    in_pool(pool, || {
        items
            .into_par_iter()
            .with_min_len(MIN_TASK)
            .for_each(consume)
    });
}

/// `f(i, item i)` over items given as consecutive chunks of `MIN_TASK`, results in order; on
/// the current pool.
pub(crate) fn map_task_chunks<C, T, F>(chunks: C, f: F) -> Vec<T>
where
    C: ExactSizeIterator + Send,
    C::Item: IntoIterator + Send,
    T: Send,
    F: Fn(usize, <C::Item as IntoIterator>::Item) -> T + Sync,
{
    let parts = fork::map_chunks(chunks, |c, chunk| {
        let first = c * MIN_TASK;
        chunk
            .into_iter()
            .enumerate()
            .map(|(k, x)| f(first + k, x))
            .collect::<Vec<T>>()
    });
    let n = parts.iter().map(Vec::len).sum();
    concat_parts(parts, n)
}

/// The chunks' results as one vector of `n`: one block copy per chunk (`append`), not a move
/// per item through `flatten`.
fn concat_parts<T>(parts: Vec<Vec<T>>, n: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(n);
    for mut part in parts {
        out.append(&mut part);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The copies of the drawn items, in the order drawn, for draws that repeat, skip and
    /// run past a task's boundary, on one and on two threads; each copy is its own value
    /// (a `String` that owns its bytes: a slot left unwritten would show as a wrong string
    /// or a crash).
    #[test]
    fn clone_drawn_gives_the_drawn_items_in_order() -> Result<(), rayon::ThreadPoolBuildError> {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()?;
            for n in [0, 1, MIN_TASK - 1, MIN_TASK, MIN_TASK + 1, 1000] {
                let items: Vec<String> = (0..n).map(|i| format!("item {i}")).collect();
                let indices: Vec<usize> = (0..n).map(|j| (j * 7 / 5) % n.max(1)).collect();
                let drawn = clone_drawn(Some(&pool), true, &items, &indices);
                let expected: Vec<String> = indices.iter().map(|&i| items[i].clone()).collect();
                assert_eq!(drawn, expected, "{threads} threads, {n} items");
            }
        }
        Ok(())
    }
}
