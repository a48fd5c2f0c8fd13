//! The linear classes' sums over the learner's feature map: the scores `h(s, a) = b_a +
//! Σ_{f active in s} W[f][a]` of every pair, the gradient `Σ_{s,a} d(s, a) ∂h(s, a)/∂W` of
//! per-pair derivatives `d`, and the discriminator's logistic-loss gradient, which fuses
//! the two (scores, then `d = (e + l) σ(h) - e`, then the gradient) in one sweep over the
//! states so that the scores never go to memory.
//!
//! **The order of the sums is fixed**, and is the one of the plain algorithms
//! ([`scores_plain`], [`grad_plain`]): a score starts at the bias and adds the active
//! features' weights in the state's feature order; the gradient runs over fixed chunks of
//! [`CHUNK`] states, each chunk's partial starting at 0 and adding each state's `d` (states
//! increasing, a state whose `d` is all zero skipped), and the total starts at 0 and adds
//! the partials in chunk order. The fast versions keep each parameter's sequence of
//! additions and only do the `A` actions of a row at once (AVX2, rows padded to 8 lanes, no
//! fused multiply-add), so they give the same doubles at any thread count (the test
//! `predict_exact::the_linear_kernels_give_the_bits_of_the_plain_sums` checks the bits).
//!
//! # Complexity
//! O(Σ_s |features(s)| · A) per call, chunks in parallel; O(|chunks| · (inputs + 1) · A) more
//! for the gradient's partials.

use rayon::prelude::*;

use super::kernels;
use super::mdp::GameMdp;
use super::sigmoid::sigmoid_in_place;
use super::transposed::ChunkRows;

/// States per chunk of the sums (module docs).
pub const CHUNK: usize = 2048;

thread_local! {
    /// Each thread's scores of one chunk in [`Features::disc_grad`], reused across calls.
    static SCRATCH: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
    /// Each thread's derivatives of one chunk, rows of [`LANES`] (the AVX2 gradient).
    static DERIVS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Lanes of a padded weight row.
const LANES: usize = super::transposed::LANES;

/// A game MDP's feature lists, flattened (`idx[off[s]..off[s + 1]]` are state `s`'s active
/// inputs, in its order), with the sizes the sums need.
#[derive(Clone, Debug)]
pub struct Features {
    off: Vec<u32>,
    idx: Vec<u32>,
    n_actions: usize,
    n_inputs: usize,
    simd: bool,
    /// The chunks' partial gradients, kept across calls (fresh ones every Adam step were
    /// most of the pages the game touched).
    parts: Vec<Vec<f64>>,
    /// Each chunk's states by feature row (AVX2 only; built at the first
    /// [`Features::disc_grad`], which sums its gradient by rows).
    rows: Vec<ChunkRows>,
}

impl Features {
    /// `mdp`'s features, flattened.
    pub fn new(mdp: &GameMdp) -> Features {
        let mut off = Vec::with_capacity(mdp.n_states() + 1);
        let total: usize = mdp.features.iter().map(Vec::len).sum();
        let mut idx = Vec::with_capacity(total);
        off.push(0);
        for f in &mdp.features {
            idx.extend_from_slice(f);
            off.push(idx.len() as u32);
        }
        assert!(
            idx.len() < u32::MAX as usize,
            "predict: more than 2^32 active features (a game too large to play)"
        );
        Features {
            off,
            idx,
            n_actions: mdp.n_actions,
            n_inputs: mdp.n_inputs,
            simd: kernels::avx2() && mdp.n_actions <= LANES,
            parts: Vec::new(),
            rows: Vec::new(),
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.off.len() - 1
    }

    /// Number of parameters, `(n_inputs + 1) x A` (bias row last).
    pub fn n_params(&self) -> usize {
        (self.n_inputs + 1) * self.n_actions
    }

    fn of(&self, s: usize) -> &[u32] {
        &self.idx[self.off[s] as usize..self.off[s + 1] as usize]
    }

    /// The weights `(n_inputs + 1) x A` as rows of [`LANES`], the padding lanes 0.
    fn padded(&self, w: &[f64]) -> Vec<f64> {
        let a = self.n_actions;
        assert_eq!(w.len(), self.n_params(), "linear weights of the wrong size");
        let mut p = vec![0.0; (self.n_inputs + 1) * LANES];
        for (row, src) in p.chunks_mut(LANES).zip(w.chunks(a)) {
            row[..a].copy_from_slice(src);
        }
        p
    }

    /// The scores of every pair for weights `w` (module docs), per pair.
    pub fn scores(&self, w: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        self.scores_into(w, &mut out);
        out
    }

    /// [`Features::scores`] into `out` (resized; every element written): a buffer kept
    /// across game steps, as fresh ones of |pairs| doubles are fresh pages every step.
    pub fn scores_into(&self, w: &[f64], out: &mut Vec<f64>) {
        let a = self.n_actions;
        out.clear();
        out.resize(self.n_states() * a, 0.0);
        if !self.simd {
            out.par_chunks_mut(CHUNK * a)
                .enumerate()
                .for_each(|(c, o)| self.scores_chunk_plain(w, c * CHUNK, o));
            return;
        }
        let wp = self.padded(w);
        out.par_chunks_mut(CHUNK * a)
            .enumerate()
            .for_each(|(c, o)| {
                let s0 = c * CHUNK;
                for (j, row) in o.chunks_mut(a).enumerate() {
                    let mut h = [0.0; LANES];
                    self.score_lanes(&wp, s0 + j, &mut h);
                    row.copy_from_slice(&h[..a]);
                }
            });
    }

    fn scores_chunk_plain(&self, w: &[f64], s0: usize, out: &mut [f64]) {
        let a = self.n_actions;
        let bias = self.n_inputs * a;
        for (j, row) in out.chunks_mut(a).enumerate() {
            row.copy_from_slice(&w[bias..bias + a]);
            for &i in self.of(s0 + j) {
                for (h, x) in row.iter_mut().zip(&w[i as usize * a..(i as usize + 1) * a]) {
                    *h += x;
                }
            }
        }
    }

    /// One state's scores in [`LANES`] lanes from padded weights (AVX2 only).
    #[inline]
    fn score_lanes(&self, wp: &[f64], s: usize, h: &mut [f64; LANES]) {
        let f = self.of(s);
        debug_assert!(f.iter().all(|&i| (i as usize) < self.n_inputs));
        // SAFETY: `simd` is set only where AVX2 is present; every index is below `n_inputs`
        // (checked by `GameMdp::new`), so every row read is inside `wp`.
        #[cfg(target_arch = "x86_64")]
        unsafe {
            avx2::score(wp, self.n_inputs, f, h)
        };
    }

    /// The gradient `Σ d(s, a) ∂h(s, a)/∂W` for per-pair `d` (module docs).
    pub fn grad(&mut self, d: &[f64]) -> Vec<f64> {
        let a = self.n_actions;
        assert_eq!(d.len(), self.n_states() * a);
        let mut parts = self.take_parts();
        parts.par_iter_mut().enumerate().for_each(|(c, g)| {
            for s in c * CHUNK..((c + 1) * CHUNK).min(self.n_states()) {
                self.add_state(g, s, &d[s * a..(s + 1) * a]);
            }
        });
        self.reduce(parts)
    }

    /// The partials, zero, one per chunk (taken from `self`, given back by `reduce`).
    fn take_parts(&mut self) -> Vec<Vec<f64>> {
        let n = self.n_states().div_ceil(CHUNK);
        let len = (self.n_inputs + 1) * if self.simd { LANES } else { self.n_actions };
        let mut parts = std::mem::take(&mut self.parts);
        parts.resize_with(n, Vec::new);
        parts.par_iter_mut().for_each(|p| {
            p.clear();
            p.resize(len, 0.0);
        });
        parts
    }

    /// The discriminator's gradient of `Σ e softplus(-h) + Σ l softplus(h)` at weights `w`
    /// (the scores, `d = (e + l) σ(h) - e` per pair, 0 where `e` and `l` are both 0, then
    /// [`Features::grad`] of `d`), with the doubles of those three steps done apart.
    pub fn disc_grad(&mut self, w: &[f64], w_e: &[f64], w_l: &[f64]) -> Vec<f64> {
        let a = self.n_actions;
        assert!(w_e.len() == self.n_states() * a && w_l.len() == w_e.len());
        let wp = self.simd.then(|| self.padded(w));
        if self.simd && self.rows.is_empty() {
            self.rows = self.chunk_rows();
        }
        let mut parts = self.take_parts();
        let this = &*self;
        parts.par_iter_mut().enumerate().for_each(|(c, g)| {
            let states = c * CHUNK..((c + 1) * CHUNK).min(this.n_states());
            SCRATCH.with(|cell| {
                // No chunk runs inside another on one thread (nothing here yields to rayon).
                let mut h = cell.borrow_mut();
                h.clear();
                h.resize(states.len() * a, 0.0);
                match &wp {
                    Some(wp) => {
                        let mut lanes = [0.0; LANES];
                        for (j, row) in h.chunks_mut(a).enumerate() {
                            this.score_lanes(wp, states.start + j, &mut lanes);
                            row.copy_from_slice(&lanes[..a]);
                        }
                    }
                    None => this.scores_chunk_plain(w, states.start, &mut h),
                }
                // The same doubles as `sigmoid` of each score (`super::sigmoid`).
                sigmoid_in_place(&mut h);
                if wp.is_some() {
                    this.sum_by_rows(c, states.start, &h, w_e, w_l, g);
                    return;
                }
                let mut row = vec![0.0; a];
                for (j, s) in states.enumerate() {
                    for x in 0..a {
                        let (e, l) = (w_e[s * a + x], w_l[s * a + x]);
                        // d/dh [e softplus(-h) + l softplus(h)] = e (sigmoid(h) - 1) + l sigmoid(h).
                        row[x] = if e == 0.0 && l == 0.0 {
                            0.0
                        } else {
                            (e + l) * h[j * a + x] - e
                        };
                    }
                    this.add_state(g, s, &row);
                }
            });
        });
        self.reduce(parts)
    }

    /// Every chunk's [`ChunkRows`].
    fn chunk_rows(&self) -> Vec<ChunkRows> {
        let n = self.n_states();
        (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map_init(
                || vec![0u32; self.n_inputs],
                |count, c| {
                    let s0 = c * CHUNK;
                    ChunkRows::build(&self.off, &self.idx, s0, CHUNK.min(n - s0), count)
                },
            )
            .collect()
    }

    /// Chunk `c`'s gradient partial `g` from its sigmoids `sig` (states from `s0`): the
    /// derivatives of [`Features::disc_grad`] into rows of [`LANES`], summed by feature row
    /// (`super::transposed`, the doubles of [`Features::add_state`] state by state).
    #[allow(clippy::too_many_arguments)]
    fn sum_by_rows(
        &self,
        c: usize,
        s0: usize,
        sig: &[f64],
        w_e: &[f64],
        w_l: &[f64],
        g: &mut [f64],
    ) {
        let a = self.n_actions;
        let n = sig.len() / a;
        DERIVS.with(|cell| {
            // No chunk runs inside another on one thread (nothing here yields to rayon).
            let mut d = cell.borrow_mut();
            d.resize(n * LANES, 0.0);
            for j in 0..n {
                let k0 = (s0 + j) * a;
                let row = &mut d[j * LANES..(j + 1) * LANES];
                for x in 0..LANES {
                    row[x] = if x >= a {
                        0.0
                    } else {
                        let (e, l) = (w_e[k0 + x], w_l[k0 + x]);
                        // d/dh [e softplus(-h) + l softplus(h)] = e (sigmoid(h) - 1) + l sigmoid(h).
                        if e == 0.0 && l == 0.0 {
                            0.0
                        } else {
                            (e + l) * sig[j * a + x] - e
                        }
                    };
                }
            }
            // SAFETY: `simd` (AVX2 present) is the caller's condition; the chunk's rows were
            // built for its `n` states over inputs below `n_inputs`, and `g` has
            // `n_inputs + 1` rows of LANES (`take_parts`).
            #[cfg(target_arch = "x86_64")]
            unsafe {
                self.rows[c].sum_rows(&d, n, g, self.n_inputs)
            };
        });
    }

    /// Adds state `s`'s derivatives `ds` (one per action) to the bias row and its features'
    /// rows of the partial `g`; nothing when all are zero.
    #[inline]
    fn add_state(&self, g: &mut [f64], s: usize, ds: &[f64]) {
        if ds.iter().all(|&x| x == 0.0) {
            return;
        }
        let f = self.of(s);
        if self.simd {
            let mut d = [0.0; LANES];
            d[..ds.len()].copy_from_slice(ds);
            // SAFETY: AVX2 present (`simd`); indices below `n_inputs`, rows inside `g`.
            #[cfg(target_arch = "x86_64")]
            unsafe {
                avx2::add_rows(g, self.n_inputs, f, &d)
            };
            return;
        }
        let a = self.n_actions;
        let bias = self.n_inputs * a;
        for (x, y) in g[bias..bias + a].iter_mut().zip(ds) {
            *x += y;
        }
        for &i in f {
            for (x, y) in g[i as usize * a..(i as usize + 1) * a].iter_mut().zip(ds) {
                *x += y;
            }
        }
    }

    /// The total of the chunks' partials, from 0 in chunk order, as `(n_inputs + 1) x A`.
    fn reduce(&mut self, parts: Vec<Vec<f64>>) -> Vec<f64> {
        let a = self.n_actions;
        let w = if self.simd { LANES } else { a };
        let mut g = vec![0.0; self.n_params()];
        // Each parameter's sum over the chunks is its own: rows in parallel.
        g.par_chunks_mut(64 * a).enumerate().for_each(|(b, out)| {
            for p in &parts {
                for (r, row) in out.chunks_mut(a).enumerate() {
                    let src = &p[(b * 64 + r) * w..(b * 64 + r) * w + a];
                    for (x, y) in row.iter_mut().zip(src) {
                        *x += y;
                    }
                }
            }
        });
        self.parts = parts;
        g
    }
}

/// Scores by the plain algorithm (module docs): the reference of [`Features::scores`].
pub fn scores_plain(mdp: &GameMdp, w: &[f64]) -> Vec<f64> {
    let a = mdp.n_actions;
    let bias = mdp.n_inputs * a;
    let mut out = Vec::with_capacity(mdp.n_states() * a);
    for f in &mdp.features {
        let base = out.len();
        out.extend_from_slice(&w[bias..bias + a]);
        let row = &mut out[base..base + a];
        for &i in f {
            for (h, x) in row.iter_mut().zip(&w[i as usize * a..(i as usize + 1) * a]) {
                *h += x;
            }
        }
    }
    out
}

/// The gradient by the plain algorithm (module docs): the reference of [`Features::grad`].
pub fn grad_plain(mdp: &GameMdp, d: &[f64]) -> Vec<f64> {
    let a = mdp.n_actions;
    let np = (mdp.n_inputs + 1) * a;
    let bias = mdp.n_inputs * a;
    let mut total = vec![0.0; np];
    for (c, fs) in mdp.features.chunks(CHUNK).enumerate() {
        let mut g = vec![0.0; np];
        for (j, f) in fs.iter().enumerate() {
            let s = c * CHUNK + j;
            let ds = &d[s * a..(s + 1) * a];
            if ds.iter().all(|&x| x == 0.0) {
                continue;
            }
            for (x, y) in g[bias..bias + a].iter_mut().zip(ds) {
                *x += y;
            }
            for &i in f {
                for (x, y) in g[i as usize * a..(i as usize + 1) * a].iter_mut().zip(ds) {
                    *x += y;
                }
            }
        }
        for (x, y) in total.iter_mut().zip(g) {
            *x += y;
        }
    }
    total
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::LANES;
    use std::arch::x86_64::*;

    /// `h = bias + Σ_{i in f} wp[i]` lane by lane, rows of [`LANES`], bias row `n_inputs`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn score(wp: &[f64], n_inputs: usize, f: &[u32], h: &mut [f64; LANES]) {
        debug_assert!(wp.len() == (n_inputs + 1) * LANES);
        let p = wp.as_ptr();
        let b = p.add(n_inputs * LANES);
        let (mut lo, mut hi) = (_mm256_loadu_pd(b), _mm256_loadu_pd(b.add(4)));
        for &i in f {
            let r = p.add(i as usize * LANES);
            lo = _mm256_add_pd(lo, _mm256_loadu_pd(r));
            hi = _mm256_add_pd(hi, _mm256_loadu_pd(r.add(4)));
        }
        _mm256_storeu_pd(h.as_mut_ptr(), lo);
        _mm256_storeu_pd(h.as_mut_ptr().add(4), hi);
    }

    /// `g[row] += d` lane by lane for the bias row `n_inputs` and every row of `f`.
    #[target_feature(enable = "avx2")]
    pub unsafe fn add_rows(g: &mut [f64], n_inputs: usize, f: &[u32], d: &[f64; LANES]) {
        debug_assert!(g.len() == (n_inputs + 1) * LANES);
        let p = g.as_mut_ptr();
        let (dl, dh) = (
            _mm256_loadu_pd(d.as_ptr()),
            _mm256_loadu_pd(d.as_ptr().add(4)),
        );
        add_row(p.add(n_inputs * LANES), dl, dh);
        for &i in f {
            add_row(p.add(i as usize * LANES), dl, dh);
        }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn add_row(r: *mut f64, dl: __m256d, dh: __m256d) {
        _mm256_storeu_pd(r, _mm256_add_pd(_mm256_loadu_pd(r), dl));
        _mm256_storeu_pd(r.add(4), _mm256_add_pd(_mm256_loadu_pd(r.add(4)), dh));
    }
}
