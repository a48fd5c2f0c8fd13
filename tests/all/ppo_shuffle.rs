//! The PPO update's minibatch permutation (`gail::ppo::shuffle`) against rand 0.8's
//! `SliceRandom::shuffle`: the same permutation and the same random words consumed, so that
//! every run file stays byte-identical.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rewardbias::gail::ppo::shuffle::{below, shuffle};

/// Same permutation and same stream position afterwards, over lengths that include 0, 1,
/// powers of two and the learner's batch sizes, several epochs in a row on one rng (as the
/// update does).
#[test]
fn same_permutation_and_words_as_rand() {
    let mut targets = Vec::new();
    for n in [0usize, 1, 2, 3, 7, 64, 1000, 4096, 16384, 32768, 50_001] {
        for seed in 0..3u64 {
            let mut a: Vec<usize> = (0..n).collect();
            let mut b = a.clone();
            let mut ra = ChaCha8Rng::seed_from_u64(seed);
            ra.set_stream(5);
            let mut rb = ra.clone();
            for _epoch in 0..3 {
                a.shuffle(&mut ra);
                shuffle(&mut b, &mut rb, &mut targets);
                assert_eq!(a, b, "n = {n}, seed {seed}");
            }
            assert_eq!(ra.gen::<u64>(), rb.gen::<u64>(), "n = {n}: stream position");
        }
    }
}

/// Ranges just above a power of two reject most often (about half the words at 2^31 + 1):
/// the rejection path consumes words exactly as rand's does.
#[test]
fn rejections_match_rand() {
    let mut ra = ChaCha8Rng::seed_from_u64(9);
    let mut rb = ra.clone();
    for range in [1u32, 2, 3, (1 << 31) + 1, u32::MAX, (1 << 30) + 7] {
        for _ in 0..200 {
            assert_eq!(ra.gen_range(0..range), below(&mut rb, range));
        }
    }
    assert_eq!(ra.gen::<u32>(), rb.gen::<u32>());
}
