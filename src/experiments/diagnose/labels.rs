//! The labels of a diagnosis: what counts as success (with a margin), the optimum's verdict
//! over the two horizons the learner could be said to face, the attribution of a checkpoint,
//! and a run's summary over the second half of its training.
//!
//! **Why a margin.** A success probability of exactly 1/2, or 127/256, says nothing about
//! whether an agent succeeds: a label decided by the last bit of a measurement flips between
//! checkpoints. A probability counts as success at `>= 1/2 + MARGIN`, as failure at
//! `<= 1/2 - MARGIN`, and as `mixed` in between.
//!
//! **Why two horizons.** The learner is clock-free (no time in its features) and treats a
//! time-out as the end of the episode, so neither textbook optimum is the one it could reach:
//! the infinite-horizon optimum is stationary like the learner but ignores the step limit,
//! the optimum within the step limit respects it but needs a clock. The optimum's verdict is
//! a verdict about the reward only where both agree: the stationary infinite-horizon optimum
//! *run within the step limit* and the time-aware optimum within the step limit. Where one
//! succeeds and the other fails the verdict is `horizon-dependent`.

use std::collections::BTreeMap;

/// Half-width of the band around 1/2 where a success probability is `mixed`.
pub const MARGIN: f64 = 0.1;

/// From this success probability on, an agent succeeds (1/2 + [`MARGIN`]).
pub const SUCCEEDS_AT: f64 = 0.6;

/// Up to this success probability, an agent fails (1/2 - [`MARGIN`]).
pub const FAILS_AT: f64 = 0.4;

/// Every attribution label, in the report's order.
pub const ATTRIBUTIONS: [&str; 6] = [
    "biased",
    "optimisation",
    "not-converged",
    "ok",
    "horizon-dependent",
    "mixed",
];

/// A success probability's label: `succeeds`, `fails` or `mixed`.
pub fn outcome(success: f64) -> &'static str {
    if success >= SUCCEEDS_AT {
        "succeeds"
    } else if success <= FAILS_AT {
        "fails"
    } else {
        "mixed"
    }
}

/// The optimum's verdict from its two horizons (module docs): the stationary one's label and
/// the time-aware one's; `horizon-dependent` where one succeeds and the other fails.
pub fn optimum(stationary: &'static str, episode: &'static str) -> &'static str {
    match (stationary, episode) {
        (a, b) if a == b => a,
        ("succeeds", "fails") | ("fails", "succeeds") => "horizon-dependent",
        _ => "mixed",
    }
}

/// A checkpoint's attribution from the optimum's verdict and the learner's label.
pub fn attribution(optimum: &'static str, learner: &'static str) -> &'static str {
    match (optimum, learner) {
        ("horizon-dependent", _) => "horizon-dependent",
        ("fails", "fails") => "biased",
        ("succeeds", "fails") => "optimisation",
        ("fails", "succeeds") => "not-converged",
        ("succeeds", "succeeds") => "ok",
        _ => "mixed",
    }
}

/// The checkpoints a run's summary covers: the second half (the last `n - n/2`).
pub fn summarised(n: usize) -> std::ops::Range<usize> {
    n / 2..n
}

/// A run's summary of its checkpoints' attributions (`labels`, in update order): the share of
/// each label over [`summarised`], and the label holding more than half of them (`mixed` when
/// none does).
pub fn summary<'a>(labels: &[&'a str]) -> (&'a str, BTreeMap<&'a str, f64>) {
    let part = &labels[summarised(labels.len())];
    let mut shares: BTreeMap<&'a str, f64> = BTreeMap::new();
    for &l in part {
        *shares.entry(l).or_default() += 1.0;
    }
    let n = part.len().max(1) as f64;
    for v in shares.values_mut() {
        *v /= n;
    }
    let label = shares
        .iter()
        .find(|(_, &v)| v > 0.5)
        .map_or("mixed", |(&l, _)| l);
    (label, shares)
}
