//! Independent jobs of very different sizes on the thread pool, longest first: the jobs are
//! ordered by an estimated cost and every worker takes the next one when it finishes its
//! last (Graham's longest-processing-time rule), so the pool stays busy until the last few
//! small jobs and the run does not end on one large job started late. Jobs of one *group*
//! (ones that fill a cache the others read) are kept apart: a worker passes over a job whose
//! group is running while a job of another group waits, so that the later job of a group
//! finds the earlier one's work done instead of redoing it at the same time. Results come
//! back in the jobs' order, whatever ran where, so the outcome does not depend on the thread
//! count.
//!
//! # Complexity
//! O(n log n) to order `n` jobs, then O(n) under one lock per job started (n is a few
//! dozen); with exact costs and no groups the makespan is at most 4/3 - 1/(3m) times the
//! optimum on `m` threads.

use std::sync::Mutex;

use rayon::prelude::*;

/// Which jobs have started and how many of each group run now.
struct Board {
    /// Job indices in decreasing order of cost; `None` once started.
    waiting: Vec<Option<usize>>,
    /// Running jobs per group.
    running: Vec<(u64, usize)>,
}

impl Board {
    fn busy(&self, g: u64) -> bool {
        self.running.iter().any(|&(h, n)| h == g && n > 0)
    }

    /// The first waiting job whose group is idle, else the first waiting job.
    fn take(&mut self, group: &impl Fn(usize) -> Option<u64>) -> Option<usize> {
        let free = |i: usize| group(i).is_none_or(|g| !self.busy(g));
        let k = (self.waiting.iter().position(|w| w.is_some_and(free)))
            .or_else(|| self.waiting.iter().position(Option::is_some))?;
        let i = self.waiting[k].take()?;
        if let Some(g) = group(i) {
            match self.running.iter_mut().find(|(h, _)| *h == g) {
                Some(e) => e.1 += 1,
                None => self.running.push((g, 1)),
            }
        }
        Some(i)
    }

    fn finish(&mut self, g: Option<u64>) {
        if let Some(e) = g.and_then(|g| self.running.iter_mut().find(|(h, _)| *h == g)) {
            e.1 -= 1;
        }
    }
}

/// `run` of every item, in the items' order; the items are started in decreasing order of
/// `cost` (ties in the items' order) by one worker per thread of the pool, each passing over
/// an item whose `group` (`None`: none) has an item running while another item waits.
pub(crate) fn longest_first<T, R>(
    items: &[T],
    cost: impl Fn(&T) -> u64,
    group: impl Fn(&T) -> Option<u64> + Sync,
    run: impl Fn(&T) -> R + Sync,
) -> Vec<R>
where
    T: Sync,
    R: Send,
{
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(cost(&items[i])));
    let board = Mutex::new(Board {
        waiting: order.into_iter().map(Some).collect(),
        running: Vec::new(),
    });
    let group_of = |i: usize| group(&items[i]);
    let workers = rayon::current_num_threads().clamp(1, items.len().max(1));
    let done: Vec<Vec<(usize, R)>> = (0..workers)
        .into_par_iter()
        .map(|_| {
            let mut out = Vec::new();
            loop {
                let Some(i) = board.lock().expect("schedule lock").take(&group_of) else {
                    return out;
                };
                out.push((i, run(&items[i])));
                board.lock().expect("schedule lock").finish(group_of(i));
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

#[cfg(test)]
mod tests {
    use super::Board;

    #[test]
    fn a_group_waits_while_other_work_waits_then_runs_anyway() {
        // Jobs 0 and 1 share group 7; job 2 has none.
        let group = |i: usize| [Some(7), Some(7), None][i];
        let mut b = Board {
            waiting: vec![Some(0), Some(1), Some(2)],
            running: Vec::new(),
        };
        assert_eq!(b.take(&group), Some(0));
        assert_eq!(b.take(&group), Some(2), "job 1 waits while job 0 runs");
        assert_eq!(
            b.take(&group),
            Some(1),
            "nothing else left: job 1 runs anyway"
        );
        assert_eq!(b.take(&group), None);
        b.finish(group(0));
        b.finish(group(1));
        assert!(!b.busy(7));
    }

    #[test]
    fn results_come_back_in_the_items_order() {
        let items: Vec<u64> = (0..20).collect();
        let out = super::longest_first(&items, |&x| x % 7, |&x| Some(x % 3), |&x| x * 10);
        assert_eq!(out, items.iter().map(|x| x * 10).collect::<Vec<_>>());
    }
}
