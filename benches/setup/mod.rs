//! What the benches share: positional arguments and filters, and thread pools.
#![allow(dead_code)]

use rewardbias::envs::EnvKind;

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
