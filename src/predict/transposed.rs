//! The linear gradient of one chunk of states by rows instead of by states: for every
//! feature row, the chunk's states that have the feature, increasing, so that a row's partial
//! is summed in registers and stored once, instead of loaded, added and stored once per
//! state (the scatter of [`super::linear`], bound by its stores).
//!
//! **The same doubles as the scatter.** A row's partial starts at `+0` and the scatter adds
//! to it each state's derivatives in increasing state order (a feature listed twice by a
//! state, twice in a row); a row's list here holds the same states in the same order, so each
//! parameter sees the same additions. The scatter skips a state whose derivatives are all
//! zero; here it is added, which changes nothing: a sum that starts at `+0` is never `-0`
//! (`x + y` is `-0` only when both are), and `x + (±0) = x` for every other `x`, NaN
//! included. The test `predict_linear::the_linear_kernels_give_the_bits_of_the_plain_sums`
//! compares the discriminator's gradient with the plain algorithm's bits.
//!
//! # Complexity
//! Building: O(Σ_s |features(s)| + chunks · inputs). Per call: O(Σ_s |features(s)| · A) for a
//! chunk's rows, four rows at once (independent sums) so that the additions overlap.

/// Lanes of a padded derivative or weight row (as [`super::linear`]'s).
pub(crate) const LANES: usize = 8;

/// One chunk's rows (module docs).
#[derive(Clone, Debug, Default)]
pub(crate) struct ChunkRows {
    /// Per listed row: the row, and the end of its states in `states` (each starts at the
    /// previous one's end); rows with states only, longest first.
    rows: Vec<(u32, u32)>,
    /// The chunk's local state indices, row by row, increasing within a row.
    states: Vec<u16>,
}

impl ChunkRows {
    /// The rows of the states `s0..s0 + n` of the flattened lists `off`/`idx` over
    /// `n_inputs` rows; `count` is scratch of `n_inputs` zeros, left zero.
    pub(crate) fn build(
        off: &[u32],
        idx: &[u32],
        s0: usize,
        n: usize,
        count: &mut [u32],
    ) -> ChunkRows {
        assert!(
            n <= u16::MAX as usize + 1,
            "a chunk too large for u16 indices"
        );
        let lists = &idx[off[s0] as usize..off[s0 + n] as usize];
        let mut touched: Vec<u32> = Vec::new();
        for &i in lists {
            if count[i as usize] == 0 {
                touched.push(i);
            }
            count[i as usize] += 1;
        }
        // Longest first, so that the rows taken four at a time have close lengths.
        touched.sort_by_key(|&i| (std::cmp::Reverse(count[i as usize]), i));
        let mut start = vec![0u32; touched.len()];
        let mut rows = Vec::with_capacity(touched.len());
        let mut end = 0u32;
        for (k, &i) in touched.iter().enumerate() {
            start[k] = end;
            end += count[i as usize];
            rows.push((i, end));
        }
        // Each row's slot cursor; `count` becomes the row's position in `touched`.
        for (k, &i) in touched.iter().enumerate() {
            count[i as usize] = k as u32;
        }
        let mut states = vec![0u16; lists.len()];
        for j in 0..n {
            let s = s0 + j;
            for &i in &idx[off[s] as usize..off[s + 1] as usize] {
                let k = count[i as usize] as usize;
                states[start[k] as usize] = j as u16;
                start[k] += 1;
            }
        }
        for &i in &touched {
            count[i as usize] = 0;
        }
        ChunkRows { rows, states }
    }

    /// `g[row] = Σ d[state]` from `+0` over each listed row's states in order, and the bias
    /// row `bias` over all `n` states; `d` holds `n` rows of [`LANES`], `g` rows of
    /// [`LANES`]. Rows not listed are left as they are.
    ///
    /// # Safety
    /// AVX2 must be present; `d.len() >= n * LANES`, every state below `n`, every row and
    /// `bias` below `g.len() / LANES` (true of the rows [`ChunkRows::build`] made for `n`
    /// states of lists whose inputs are below `bias`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn sum_rows(&self, d: &[f64], n: usize, g: &mut [f64], bias: usize) {
        use std::arch::x86_64::*;
        debug_assert!(d.len() >= n * LANES && (bias + 1) * LANES <= g.len());
        let (dp, gp, st) = (d.as_ptr(), g.as_mut_ptr(), self.states.as_ptr());
        let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for j in 0..n {
            lo = _mm256_add_pd(lo, _mm256_loadu_pd(dp.add(j * LANES)));
            hi = _mm256_add_pd(hi, _mm256_loadu_pd(dp.add(j * LANES + 4)));
        }
        _mm256_storeu_pd(gp.add(bias * LANES), lo);
        _mm256_storeu_pd(gp.add(bias * LANES + 4), hi);
        let mut begin = 0usize;
        let mut k = 0;
        while k + 4 <= self.rows.len() {
            let r = &self.rows[k..k + 4];
            let b = [begin, r[0].1 as usize, r[1].1 as usize, r[2].1 as usize];
            let e = [
                r[0].1 as usize,
                r[1].1 as usize,
                r[2].1 as usize,
                r[3].1 as usize,
            ];
            let len = [e[0] - b[0], e[1] - b[1], e[2] - b[2], e[3] - b[3]];
            let m = len[0].min(len[1]).min(len[2]).min(len[3]);
            let mut acc = [_mm256_setzero_pd(); 8];
            for t in 0..m {
                for q in 0..4 {
                    let p = dp.add(*st.add(b[q] + t) as usize * LANES);
                    acc[2 * q] = _mm256_add_pd(acc[2 * q], _mm256_loadu_pd(p));
                    acc[2 * q + 1] = _mm256_add_pd(acc[2 * q + 1], _mm256_loadu_pd(p.add(4)));
                }
            }
            for q in 0..4 {
                let (mut lo, mut hi) = (acc[2 * q], acc[2 * q + 1]);
                for t in b[q] + m..e[q] {
                    let p = dp.add(*st.add(t) as usize * LANES);
                    lo = _mm256_add_pd(lo, _mm256_loadu_pd(p));
                    hi = _mm256_add_pd(hi, _mm256_loadu_pd(p.add(4)));
                }
                let o = gp.add(r[q].0 as usize * LANES);
                _mm256_storeu_pd(o, lo);
                _mm256_storeu_pd(o.add(4), hi);
            }
            begin = e[3];
            k += 4;
        }
        for &(row, end) in &self.rows[k..] {
            let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            for t in begin..end as usize {
                let p = dp.add(*st.add(t) as usize * LANES);
                lo = _mm256_add_pd(lo, _mm256_loadu_pd(p));
                hi = _mm256_add_pd(hi, _mm256_loadu_pd(p.add(4)));
            }
            let o = gp.add(row as usize * LANES);
            _mm256_storeu_pd(o, lo);
            _mm256_storeu_pd(o.add(4), hi);
            begin = end as usize;
        }
    }
}
