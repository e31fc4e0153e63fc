//! Thread count and the serial fallback after `fork`.
//!
//! Rayon's global pool does not survive `fork()`: a child process (a
//! PyTorch DataLoader worker, a multiprocessing pool) that touches it would
//! wait forever for threads that no longer exist. The Python module marks
//! the child through `os.register_at_fork`, and from then on every helper
//! here runs serially in it.

use std::sync::atomic::{AtomicBool, Ordering};

static FORKED: AtomicBool = AtomicBool::new(false);

/// Points per chunk of the per-point parallel passes (re-centring, the
/// sensor-height cells, the ground bins' ids, fragment absorption): large
/// enough that a chunk's work dwarfs its dispatch, small enough that two
/// threads share a sweep evenly.
pub(crate) const CHUNK_POINTS: usize = 16 * 1024;

/// Environment variable that caps the number of worker threads.
pub const NUM_THREADS_ENV: &str = "PTSEG_NUM_THREADS";

/// Marks this process as a fork child: all later work is serial.
pub fn mark_forked() {
    FORKED.store(true, Ordering::SeqCst);
}

/// Number of threads parallel work may use (1 when serial).
pub fn num_threads() -> usize {
    if FORKED.load(Ordering::Relaxed) {
        return 1;
    }
    #[cfg(feature = "parallel")]
    {
        init_pool();
        rayon::current_num_threads()
    }
    #[cfg(not(feature = "parallel"))]
    {
        1
    }
}

/// True when parallel helpers fan out to the thread pool.
pub fn is_parallel() -> bool {
    num_threads() > 1
}

#[cfg(feature = "parallel")]
fn init_pool() {
    static INIT: std::sync::Once = std::sync::Once::new();
    INIT.call_once(|| {
        let n = std::env::var(NUM_THREADS_ENV).ok().and_then(|v| v.trim().parse::<usize>().ok());
        if let Some(n) = n.filter(|&n| n > 0) {
            // Fails only when the global pool already exists (a host
            // application built it): then its size wins, which is right.
            let _ = rayon::ThreadPoolBuilder::new().num_threads(n).build_global();
        }
    });
}

/// `items.map(f).collect()`, on the thread pool when parallel.
///
/// Results keep the input order, so output never depends on scheduling.
pub fn map<T, R, F>(items: &[T], f: F) -> Vec<R>
where
    T: Sync,
    R: Send,
    F: Fn(&T) -> R + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if is_parallel() {
        use rayon::prelude::*;
        return items.par_iter().map(f).collect();
    }
    items.iter().map(f).collect()
}

/// `(0..n).map(f).collect()`, on the thread pool when parallel.
pub fn map_range<R, F>(n: usize, f: F) -> Vec<R>
where
    R: Send,
    F: Fn(usize) -> R + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if is_parallel() {
        use rayon::prelude::*;
        return (0..n).into_par_iter().map(f).collect();
    }
    (0..n).map(f).collect()
}

/// `f(i, chunk)` for every `chunk_len`-long chunk `i` of `data` (the last
/// may be shorter), on the thread pool when parallel.
pub fn for_each_chunk_mut<T, F>(data: &mut [T], chunk_len: usize, f: F)
where
    T: Send,
    F: Fn(usize, &mut [T]) + Sync + Send,
{
    #[cfg(feature = "parallel")]
    if is_parallel() {
        use rayon::prelude::*;
        data.par_chunks_mut(chunk_len).enumerate().for_each(|(i, c)| f(i, c));
        return;
    }
    data.chunks_mut(chunk_len).enumerate().for_each(|(i, c)| f(i, c));
}

/// `f(i, a_chunk, b_chunk)` for chunk `i` of `a` (`a_len` long) and chunk
/// `i` of `b` (`b_len` long): two buffers filled side by side, on the
/// thread pool when parallel. Both must hold the same number of chunks.
pub fn for_each_chunk_pair_mut<A, B, F>(a: &mut [A], a_len: usize, b: &mut [B], b_len: usize, f: F)
where
    A: Send,
    B: Send,
    F: Fn(usize, &mut [A], &mut [B]) + Sync + Send,
{
    debug_assert_eq!(a.len().div_ceil(a_len.max(1)), b.len().div_ceil(b_len.max(1)));
    #[cfg(feature = "parallel")]
    if is_parallel() {
        use rayon::prelude::*;
        a.par_chunks_mut(a_len).zip(b.par_chunks_mut(b_len)).enumerate().for_each(|(i, (x, y))| f(i, x, y));
        return;
    }
    a.chunks_mut(a_len).zip(b.chunks_mut(b_len)).enumerate().for_each(|(i, (x, y))| f(i, x, y));
}

/// Runs `a` and `b`, in parallel when allowed, and returns both results.
pub fn join<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    #[cfg(feature = "parallel")]
    if is_parallel() {
        return rayon::join(a, b);
    }
    (a(), b())
}

/// `items` work items (the segments of a scorer's batch) cut into `(start,
/// len)` chunks of at most `size`, as even as they come, their count a
/// multiple of `workers` (when there are that many items): worker `k` takes
/// chunks `k, k + workers, ...`, so every worker gets the same number of
/// items, give or take one per chunk. Cut by `size` alone, 300 segments in
/// chunks of 64 on 2 workers leave one worker 172 and the other 128.
#[cfg_attr(not(feature = "onnx"), allow(dead_code))]
pub(crate) fn balanced_chunks(items: usize, size: usize, workers: usize) -> Vec<(usize, usize)> {
    let (size, workers) = (size.max(1), workers.max(1));
    let count = items.div_ceil(size).div_ceil(workers).saturating_mul(workers).min(items);
    let mut chunks = Vec::with_capacity(count);
    let mut start = 0;
    for c in 0..count {
        let n = items / count + usize::from(c < items % count);
        chunks.push((start, n));
        start += n;
    }
    chunks
}

#[cfg(test)]
mod tests {
    use super::balanced_chunks;

    #[test]
    fn balanced_chunks_cover_the_items_evenly() {
        for items in 0..300 {
            for size in [1, 7, 64] {
                for workers in 1..5 {
                    let chunks = balanced_chunks(items, size, workers);
                    let mut next = 0;
                    for &(s, n) in &chunks {
                        assert_eq!(s, next, "{items} {size} {workers}");
                        assert!((1..=size).contains(&n), "{items} {size} {workers}: {n}");
                        next += n;
                    }
                    assert_eq!(next, items);
                    let (lo, hi) = (chunks.iter().map(|c| c.1).min(), chunks.iter().map(|c| c.1).max());
                    assert!(hi.unwrap_or(0) - lo.unwrap_or(0) <= 1, "{items} {size} {workers}: {chunks:?}");
                    if items.div_ceil(size).div_ceil(workers) * workers <= items {
                        assert_eq!(chunks.len() % workers, 0, "{items} {size} {workers}");
                    }
                    // No more chunks than the size and the workers ask for.
                    assert!(chunks.len() <= items.div_ceil(size).div_ceil(workers) * workers);
                }
            }
        }
        assert_eq!(balanced_chunks(300, 64, 2), vec![(0, 50), (50, 50), (100, 50), (150, 50), (200, 50), (250, 50)]);
    }
}
