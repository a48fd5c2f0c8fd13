//! What the benches share: positional arguments and filters, thread pools, and the oracle
//! rows of the exact analysis.
#![allow(dead_code)]

use num_rational::BigRational;
use num_traits::Zero;
use rewardbias::envs::EnvKind;
use rewardbias::rewards::{RewardFn, RewardPair};
use rewardbias::solve::DetMdp;

/// The `n`-th argument unless it is a flag (`cargo bench` passes `--bench`).
pub fn positional(n: usize) -> Option<String> {
    std::env::args().nth(n).filter(|a| !a.starts_with('-'))
}

/// Whether `env` passes `filter`, a substring of the gymnasium id (none: every env).
pub fn selected(env: EnvKind, filter: Option<&String>) -> bool {
    filter.is_none_or(|f| env.gym_id().contains(f.as_str()))
}

/// A rayon pool of `threads` threads.
pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
}

/// Every reward row with a finite oracle reward at R = 1, with its absorbing-state reward per
/// step (the expert reward for DAC, else 0).
pub fn oracle_rows() -> Vec<(RewardFn, RewardPair<BigRational>, BigRational)> {
    let one = BigRational::from_integer(1.into());
    RewardFn::all()
        .iter()
        .filter_map(|&row| {
            let pair = row.oracle(&one).ok()?;
            let absorbing = if row == RewardFn::Dac {
                pair.expert.clone()
            } else {
                BigRational::zero()
            };
            Some((row, pair, absorbing))
        })
        .collect()
}

/// `d` with the oracle's two rewards (index 0: non-expert, 1: expert).
pub fn with_pair(d: &DetMdp, pair: &RewardPair<BigRational>) -> DetMdp {
    let mut d = d.clone();
    d.reward_values = vec![pair.other.clone(), pair.expert.clone()];
    d
}
