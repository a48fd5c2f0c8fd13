//! Independent jobs of very different sizes on the thread pool, longest first: the jobs are
//! ordered by an estimated cost and every worker takes the next one when it finishes its
//! last (Graham's longest-processing-time rule), so the pool stays busy until the last few
//! small jobs and the run does not end on one large job started late. Results come back in
//! the jobs' order, whatever ran where, so the outcome does not depend on the thread count.
//!
//! # Complexity
//! O(n log n) to order `n` jobs, one atomic increment per job; with exact costs the makespan
//! is at most 4/3 - 1/(3m) times the optimum on `m` threads.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

/// `run` of every item, in the items' order; the items are started in decreasing order of
/// `cost` (ties in the items' order) by one worker per thread of the pool.
pub(crate) fn longest_first<T, R>(
    items: &[T],
    cost: impl Fn(&T) -> u64,
    run: impl Fn(&T) -> R + Sync,
) -> Vec<R>
where
    T: Sync,
    R: Send,
{
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(cost(&items[i])));
    let next = AtomicUsize::new(0);
    let workers = rayon::current_num_threads().clamp(1, items.len().max(1));
    let done: Vec<Vec<(usize, R)>> = (0..workers)
        .into_par_iter()
        .map(|_| {
            let mut out = Vec::new();
            loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = order.get(k) else {
                    return out;
                };
                out.push((i, run(&items[i])));
            }
        })
        .collect();
    let mut slots: Vec<Option<R>> = (0..items.len()).map(|_| None).collect();
    for (i, r) in done.into_iter().flatten() {
        slots[i] = Some(r);
    }
    slots
        .into_iter()
        .map(|r| r.expect("every job ran once"))
        .collect()
}
