//! How the update reads a batch: [`Samples`], by sample index, over the rollout's columns
//! ([`Batch`]) and over [`Packed`], the same batch one record per sample, which the
//! minibatches' random order reads with one or two cache misses a sample.

use crate::gail::policy::{flat, flat_mut, Row};
use crate::gail::rollout::Batch;

/// Read access to the samples of a batch, by index.
pub(super) trait Samples {
    fn features(&self, i: usize) -> &[u32];
    fn action(&self, i: usize) -> u8;
    fn logprob(&self, i: usize) -> f64;
    fn value(&self, i: usize) -> f64;
    fn advantage(&self, i: usize) -> f64;
    fn ret(&self, i: usize) -> f64;
    /// Hint that sample `i` is read soon (a cache prefetch; changes no value).
    #[inline(always)]
    fn prefetch(&self, _i: usize) {}
}

impl Samples for Batch {
    #[inline(always)]
    fn features(&self, i: usize) -> &[u32] {
        self.obs.row(i)
    }
    #[inline(always)]
    fn action(&self, i: usize) -> u8 {
        self.actions[i]
    }
    #[inline(always)]
    fn logprob(&self, i: usize) -> f64 {
        self.logprobs[i]
    }
    #[inline(always)]
    fn value(&self, i: usize) -> f64 {
        self.values[i]
    }
    #[inline(always)]
    fn advantage(&self, i: usize) -> f64 {
        self.advantages[i]
    }
    #[inline(always)]
    fn ret(&self, i: usize) -> f64 {
        self.returns[i]
    }
}

/// The batch one record per sample: advantage, return, value, old log-probability, then
/// action, feature count and the feature indices, in whole 64-byte lines. Minibatches visit
/// samples in random order; with [`Batch`]'s column layout each sample costs about eight
/// cache misses (one per column and the CSR offsets), here one or two adjacent lines.
#[derive(Debug, Default)]
pub(super) struct Packed {
    /// Record `i` is `data[i * lines..(i + 1) * lines]`.
    data: Vec<Row>,
    lines: usize,
}

/// f64 words before the integer part of a record.
const HEADER_F64: usize = 4;

impl Packed {
    pub(super) fn pack(&mut self, batch: &Batch) {
        let n = batch.len();
        let max_nnz = (0..n).map(|i| batch.obs.row(i).len()).max().unwrap_or(0);
        // 32 bytes of floats, 8 of action and count, then 4 per feature.
        self.lines = (HEADER_F64 * 8 + 8 + 4 * max_nnz).div_ceil(64);
        self.data.clear();
        self.data.resize(n * self.lines, Row::default());
        for i in 0..n {
            let rec = flat_mut(&mut self.data[i * self.lines..(i + 1) * self.lines]);
            rec[0] = batch.advantages[i];
            rec[1] = batch.returns[i];
            rec[2] = batch.values[i];
            rec[3] = batch.logprobs[i];
            let feats = batch.obs.row(i);
            let ints = Self::ints_mut(rec);
            ints[0] = u32::from(batch.actions[i]);
            ints[1] = feats.len() as u32;
            ints[2..2 + feats.len()].copy_from_slice(feats);
        }
    }

    #[inline(always)]
    fn rec(&self, i: usize) -> &[f64] {
        flat(&self.data[i * self.lines..(i + 1) * self.lines])
    }

    /// The integer part of a record (after the header floats).
    #[inline(always)]
    fn ints(rec: &[f64]) -> &[u32] {
        let tail = &rec[HEADER_F64..];
        // SAFETY: f64 storage reinterpreted as twice as many u32s (alignment 8 >= 4, every
        // bit pattern valid, same lifetime and length in bytes).
        unsafe { std::slice::from_raw_parts(tail.as_ptr().cast::<u32>(), tail.len() * 2) }
    }

    fn ints_mut(rec: &mut [f64]) -> &mut [u32] {
        let tail = &mut rec[HEADER_F64..];
        // SAFETY: as in `ints`; the borrow is unique.
        unsafe { std::slice::from_raw_parts_mut(tail.as_mut_ptr().cast::<u32>(), tail.len() * 2) }
    }
}

impl Samples for Packed {
    #[inline(always)]
    fn features(&self, i: usize) -> &[u32] {
        let ints = Self::ints(self.rec(i));
        &ints[2..2 + ints[1] as usize]
    }
    #[inline(always)]
    fn action(&self, i: usize) -> u8 {
        Self::ints(self.rec(i))[0] as u8
    }
    #[inline(always)]
    fn logprob(&self, i: usize) -> f64 {
        self.rec(i)[3]
    }
    #[inline(always)]
    fn value(&self, i: usize) -> f64 {
        self.rec(i)[2]
    }
    #[inline(always)]
    fn advantage(&self, i: usize) -> f64 {
        self.rec(i)[0]
    }
    #[inline(always)]
    fn ret(&self, i: usize) -> f64 {
        self.rec(i)[1]
    }
    /// The minibatch visits records in random order, so the hardware prefetcher cannot
    /// guess the next one: without this hint the first read of each record waits on a
    /// cache miss (about a third of the PPO epochs' time, docs/profiles/).
    #[inline(always)]
    fn prefetch(&self, i: usize) {
        #[cfg(target_arch = "x86_64")]
        if let Some(line) = self.data.get(i * self.lines..(i + 1) * self.lines) {
            for l in line {
                // SAFETY: a prefetch of a valid address has no effect on program state.
                unsafe {
                    std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                        (l as *const Row).cast::<i8>(),
                    )
                };
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = i;
    }
}
