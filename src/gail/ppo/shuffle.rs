//! The minibatch permutation: `rand` 0.8's `SliceRandom::shuffle` (Durstenfeld's
//! Fisher-Yates, `gen_range(0..i + 1)` as a `u32` by Lemire's widening multiply with
//! rejection), giving the same permutation and consuming the same random words, done in two
//! passes: all swap targets drawn first, then the swaps, each target prefetched a few swaps
//! ahead. The swaps hit the index array at random, which does not stay in cache between
//! epochs (the records of the batch evict it), so rand's one-pass form waits on a cache
//! miss per element. O(n) time, O(n) extra memory (the targets). Checked against rand by
//! the tests `ppo_shuffle`.

use rand::RngCore;

/// Swaps ahead that the target of a swap is prefetched.
const AHEAD: usize = 16;

/// Shuffles `v` exactly as `rand::seq::SliceRandom::shuffle(v, rng)` does (same order, same
/// random words drawn), `targets` being scratch space.
///
/// # Panics
/// If `v` has more than `u32::MAX` elements (rand then draws `u64`s; the learner's batches
/// are far smaller).
pub fn shuffle<T: Copy>(v: &mut [T], rng: &mut impl RngCore, targets: &mut Vec<u32>) {
    let n = v.len();
    assert!(n <= u32::MAX as usize, "a batch of more than 2^32 samples");
    targets.clear();
    // rand: `for i in (1..len).rev() { swap(i, gen_range(0..i + 1)) }`.
    for i in (1..n).rev() {
        targets.push(below(rng, i as u32 + 1));
    }
    for (k, i) in (1..n).rev().enumerate() {
        if let Some(&ahead) = targets.get(k + AHEAD) {
            prefetch(v, ahead as usize);
        }
        v.swap(i, targets[k] as usize);
    }
}

/// `rng.gen_range(0..range)` for a `u32` range, as rand 0.8.8 computes it
/// (`UniformInt::<u32>::sample_single_inclusive(0, range - 1)`): the zone is
/// `(range << range.leading_zeros()) - 1`, a 32-bit word `v` is accepted when the low half of
/// `v * range` is at most the zone, and the result is the high half.
#[inline(always)]
pub fn below(rng: &mut impl RngCore, range: u32) -> u32 {
    let zone = (range << range.leading_zeros()).wrapping_sub(1);
    loop {
        let m = u64::from(rng.next_u32()) * u64::from(range);
        if (m as u32) <= zone {
            return (m >> 32) as u32;
        }
    }
}

#[inline(always)]
fn prefetch<T>(v: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(x) = v.get(i) {
        // SAFETY: a prefetch of a valid address has no effect on program state.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                (x as *const T).cast::<i8>(),
            )
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (v, i);
}
