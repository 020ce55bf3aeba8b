//! Work split over the machine's cores, with results in input order (so output is deterministic).

use std::ops::Range;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// How many threads the IFC layer works on at most: one per available core, up to 16.
pub fn worker_threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, usize::from)
        .min(16)
}

/// Runs `work` over `0..n` in chunks of `chunk` items on up to all available cores and returns
/// the results in index order. Each thread builds its own state once with `init`.
///
/// Below two chunks everything runs on the calling thread.
pub(crate) fn map_chunks<S, R, I, W>(n: usize, chunk: usize, init: I, work: W) -> Vec<R>
where
    R: Send,
    I: Fn() -> S + Sync,
    W: Fn(&mut S, Range<usize>) -> Vec<R> + Sync,
{
    let chunk = chunk.max(1);
    let n_chunks = n.div_ceil(chunk);
    let n_threads = worker_threads().min(n_chunks);
    if n_threads <= 1 {
        let mut state = init();
        return work(&mut state, 0..n);
    }
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<(usize, Vec<R>)>> = Mutex::new(Vec::with_capacity(n_chunks));
    std::thread::scope(|scope| {
        for _ in 0..n_threads {
            scope.spawn(|| {
                let mut state = init();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n_chunks {
                        break;
                    }
                    let out = work(&mut state, i * chunk..((i + 1) * chunk).min(n));
                    // A poisoned lock means another worker panicked; scope re-raises that panic.
                    if let Ok(mut done) = done.lock() {
                        done.push((i, out));
                    }
                }
            });
        }
    });
    let mut done = done
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    done.sort_unstable_by_key(|(i, _)| *i);
    done.into_iter().flat_map(|(_, out)| out).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_keep_input_order_whatever_the_chunking() {
        for chunk in [1, 3, 7, 1000] {
            let out = map_chunks(
                100,
                chunk,
                || 0usize,
                |calls, range| {
                    *calls += 1;
                    range.map(|i| i * 2).collect()
                },
            );
            assert_eq!(out, (0..100).map(|i| i * 2).collect::<Vec<_>>());
        }
    }
}
