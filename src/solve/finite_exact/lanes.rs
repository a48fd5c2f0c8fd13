//! The filtered path ([`super::filtered`]) for many problems with the same transitions, their
//! float sweeps run side by side: the layouts of one component under a learned discriminator
//! (GoToDoor: 60 layouts of 64 states per component, each its own rewards). Every problem
//! ("lane") makes exactly the decisions the one-problem path makes (the same floats, bound
//! and exact comparisons); what is shared is the successor table and the loop, and the floats
//! of all lanes of a state sit side by side, so the sweep is one pass over contiguous lanes
//! per (state, action) and no per-problem exact MDP is built unless a comparison needs one.
//!
//! # Complexity
//! As [`super::filtered`] per lane; the per-lane setup is O(n_states n_actions) index reads
//! (no big numbers) until a lane meets a near-tie, which builds its exact MDP once.

use std::cell::OnceCell;

use num_rational::BigRational;

use super::filtered::{coefficient_bound, successor_states, tolerance, Exact};
use super::{successors, FiniteSolution, Trail};
use crate::rational::{to_f64, Gamma};
use crate::solve::DetMdp;

/// The problems of one sweep: the rewards of lane `l` at `(s, a)` are
/// `floats[reward[l][s * n_actions + a]]`, exactly the doubles of the exact rewards of
/// `exact(l)`, which is built only if the lane needs an exact comparison.
pub struct Lanes<'a> {
    /// Per lane, a reward id per `(s, a)`.
    pub reward: Vec<&'a [u32]>,
    /// Per reward id, its value as a double (exactly the exact value where that is a double,
    /// else the nearest).
    pub floats: &'a [f64],
    /// Lane `l`'s exact MDP (the shared transitions, its own rewards).
    pub exact: &'a (dyn Fn(usize) -> DetMdp + Sync),
}

/// [`super::filtered`]'s solve (exact values skipped, walk budget on) of every lane over the
/// transitions of `shape` (its rewards are not read): per lane the same answer, or `None`
/// where the one-problem path would give up.
///
/// Its step loop (about 90 lines) stays whole: the per-state sweep and the revisit of the
/// near lanes share a dozen per-step buffers, and splitting them apart would pass them all.
pub fn solve(
    shape: &DetMdp,
    lanes: &Lanes,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
) -> Vec<Option<FiniteSolution>> {
    let (n, na) = (shape.n_states, shape.n_actions);
    let nl = lanes.reward.len();
    // The float arrays hold the lanes rounded up to a multiple of 2 (the vector width; the
    // padding lane sweeps zeros and is never read).
    let nlp = nl.div_ceil(2) * 2;
    let t_max = horizon as usize;
    let g = to_f64(gamma);
    let abs_f = to_f64(absorbing);
    let a_max = lane_bounds(lanes, abs_f, g, t_max);
    let mut alive: Vec<bool> = a_max.iter().map(Option::is_some).collect();
    let nxt = successor_states(shape);
    let succ = successors(shape);
    // rf[(s na + a) nlp + l], v[s nlp + l] (the terminal's at s = n).
    let rf = lane_rewards(lanes, n * na, nlp);
    let exact_mdps: Vec<OnceCell<DetMdp>> = (0..nl).map(|_| OnceCell::new()).collect();
    let mut exacts: Vec<Option<Exact>> = (0..nl).map(|_| None).collect();
    let mut trails: Vec<Trail> = (0..nl).map(|_| Trail::new(shape, t_max)).collect();
    let mut v = vec![0.0f64; (n + 1) * nlp];
    let mut v_new = vec![0.0f64; (n + 1) * nlp];
    let mut masks = vec![1u8; nl * n];
    let mut best = vec![0.0f64; nlp];
    let mut second = vec![0.0f64; nlp];
    let mut arg = vec![0.0f64; nlp];
    let mut tol = vec![0.0f64; nl];
    let avx2 = has_avx2();
    for k in 1..=t_max {
        let t = t_max - k;
        for l in 0..nl {
            tol[l] = a_max[l].map_or(0.0, |a| tolerance(a, k));
        }
        for s in 0..n {
            // The best float Q, the best of the other actions and the first action attaining
            // the best, per lane (the floats are finite, so plain comparisons are max/min).
            best.fill(f64::NEG_INFINITY);
            second.fill(f64::NEG_INFINITY);
            arg.fill(0.0);
            let row = Row {
                rf: &rf[s * na * nlp..][..na * nlp],
                v: &v,
                nxt: &nxt[s * na..][..na],
                g,
            };
            sweep_state(&mut best, &mut second, &mut arg, &row, avx2);
            // One candidate (the module docs of `filtered`) is the usual case: every lane
            // takes its best first, branch-free, and only the lanes with more than one
            // candidate (a bit of `near`) are revisited below.
            v_new[s * nlp..][..nlp].copy_from_slice(&best);
            for (m, a) in masks.chunks_exact_mut(n).zip(&arg) {
                m[s] = a.to_bits() as u8;
            }
            for block in (0..nl).step_by(64) {
                let mut near: u64 = 0;
                for (i, l) in (block..nl.min(block + 64)).enumerate() {
                    near |= u64::from(second[l] >= best[l] - tol[l]) << i;
                }
                while near != 0 {
                    let l = block + near.trailing_zeros() as usize;
                    near &= near - 1;
                    let q = |a: usize| {
                        let i = s * na + a;
                        rf[i * nlp + l] + g * v[nxt[i] as usize * nlp + l]
                    };
                    let mut c = 0u8;
                    for a in 0..na {
                        c |= u8::from(q(a) >= best[l] - tol[l]) << a;
                    }
                    let mask = if !alive[l] {
                        1
                    } else {
                        let ex = exacts[l].get_or_insert_with(|| {
                            let mdp = exact_mdps[l].get_or_init(|| (lanes.exact)(l));
                            Exact::new(mdp, gamma, absorbing, &nxt, t_max, true)
                        });
                        match ex.decide(&trails[l], t_max, t, s, c) {
                            Some(m) => m,
                            None => {
                                alive[l] = false;
                                1
                            }
                        }
                    };
                    masks[l * n + s] = mask;
                    v_new[s * nlp + l] = q(mask.trailing_zeros() as usize);
                }
            }
        }
        for l in 0..nl {
            v_new[n * nlp + l] = abs_f + g * v[n * nlp + l];
        }
        std::mem::swap(&mut v, &mut v_new);
        for (l, trail) in trails.iter_mut().enumerate() {
            if alive[l] {
                let m = &masks[l * n..][..n];
                trail.keys += n * na;
                trail.step(t, m, &succ);
            }
        }
    }
    trails
        .into_iter()
        .enumerate()
        .map(|(l, trail)| {
            alive[l].then(|| {
                let m = (t_max > 0).then(|| masks[l * n..][..n].to_vec());
                trail.solution(shape, Vec::new(), m)
            })
        })
        .collect()
}

/// Per lane the bound `A` of [`coefficient_bound`], or `None` for a lane whose floats do not
/// fit.
fn lane_bounds(lanes: &Lanes, abs_f: f64, g: f64, t_max: usize) -> Vec<Option<f64>> {
    lanes
        .reward
        .iter()
        .map(|r| {
            let vals = r.iter().map(|&i| lanes.floats[i as usize]);
            if vals.clone().any(|x| !x.is_finite()) {
                return None;
            }
            coefficient_bound(vals, abs_f, g, t_max)
        })
        .collect()
}

/// The lanes' float rewards interleaved, `rf[i nlp + l]` for pair `i` of `n_pairs` and lane
/// `l` of `nlp` (padding lanes zero).
fn lane_rewards(lanes: &Lanes, n_pairs: usize, nlp: usize) -> Vec<f64> {
    let mut rf = vec![0.0f64; n_pairs * nlp];
    for (l, r) in lanes.reward.iter().enumerate() {
        for (i, &id) in r.iter().enumerate() {
            rf[i * nlp + l] = lanes.floats[id as usize];
        }
    }
    rf
}

/// One state's float inputs: per action `a` its lanes' rewards `rf[a nlp..][..nlp]` and
/// successor `nxt[a]`, whose lanes' values are `v[nxt[a] nlp..][..nlp]`.
struct Row<'a> {
    rf: &'a [f64],
    v: &'a [f64],
    nxt: &'a [u32],
    g: f64,
}

#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    std::is_x86_feature_detected!("avx2")
}

#[cfg(not(target_arch = "x86_64"))]
fn has_avx2() -> bool {
    false
}

/// Every action's float Q of every lane, `x = r + g v'`, folded into the lanes' best, the
/// best of the other actions and the first action attaining the best (as the bits of its
/// one-action mask, `1 << a`, so that no conversion is needed): per lane
/// `second = max(second, min(best, x))`, `arg = 1 << a if x > best`, `best = max(best, x)`, all on
/// finite doubles, so every lane gets the same bits whatever the vector width. The lanes are
/// padded to a multiple of 2.
#[inline(always)]
fn sweep_state(best: &mut [f64], second: &mut [f64], arg: &mut [f64], row: &Row, avx2: bool) {
    let n = best.len();
    assert!(n.is_multiple_of(2) && second.len() == n && arg.len() == n);
    assert!(row.rf.len() == row.nxt.len() * n);
    assert!(row.nxt.iter().all(|&j| (j as usize + 1) * n <= row.v.len()));
    #[cfg(target_arch = "x86_64")]
    {
        if avx2 {
            // SAFETY: the CPU has AVX2 (`has_avx2`); the bounds are asserted above.
            unsafe { sweep_state_avx2(best, second, arg, row) };
        } else {
            // SAFETY: SSE2 is part of the x86_64 baseline; the bounds are asserted above.
            unsafe { sweep_state_sse2(best, second, arg, row, 0) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = avx2;
        for (a, &j) in row.nxt.iter().enumerate() {
            let (r, vj) = (&row.rf[a * n..][..n], &row.v[j as usize * n..][..n]);
            for k in 0..n {
                let x = r[k] + row.g * vj[k];
                let b = best[k];
                let lower = if x < b { x } else { b };
                second[k] = if second[k] > lower { second[k] } else { lower };
                if x > b {
                    arg[k] = f64::from_bits(1u64 << a);
                    best[k] = x;
                }
            }
        }
    }
}

/// [`sweep_state`] two lanes at a time from lane `from` on.
///
/// # Safety
/// The bounds [`sweep_state`] asserts.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn sweep_state_sse2(
    best: &mut [f64],
    second: &mut [f64],
    arg: &mut [f64],
    row: &Row,
    from: usize,
) {
    use std::arch::x86_64::*;
    let n = best.len();
    let gv = _mm_set1_pd(row.g);
    for (a, &j) in row.nxt.iter().enumerate() {
        let (r, vj) = (
            row.rf.as_ptr().add(a * n),
            row.v.as_ptr().add(j as usize * n),
        );
        let av = _mm_castsi128_pd(_mm_set1_epi64x(1i64 << a));
        for k in (from..n).step_by(2) {
            let x = _mm_add_pd(
                _mm_loadu_pd(r.add(k)),
                _mm_mul_pd(gv, _mm_loadu_pd(vj.add(k))),
            );
            let b = _mm_loadu_pd(best.as_ptr().add(k));
            let gt = _mm_cmpgt_pd(x, b);
            let sc = _mm_max_pd(_mm_loadu_pd(second.as_ptr().add(k)), _mm_min_pd(x, b));
            let ar = _mm_or_pd(
                _mm_and_pd(gt, av),
                _mm_andnot_pd(gt, _mm_loadu_pd(arg.as_ptr().add(k))),
            );
            _mm_storeu_pd(second.as_mut_ptr().add(k), sc);
            _mm_storeu_pd(arg.as_mut_ptr().add(k), ar);
            _mm_storeu_pd(best.as_mut_ptr().add(k), _mm_max_pd(x, b));
        }
    }
}

/// [`sweep_state`] four lanes at a time, the last two (if the lanes are not a multiple of 4)
/// by [`sweep_state_sse2`].
///
/// # Safety
/// The CPU has AVX2; the bounds [`sweep_state`] asserts.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn sweep_state_avx2(best: &mut [f64], second: &mut [f64], arg: &mut [f64], row: &Row) {
    use std::arch::x86_64::*;
    let n = best.len();
    let n4 = n / 4 * 4;
    let gv = _mm256_set1_pd(row.g);
    for (a, &j) in row.nxt.iter().enumerate() {
        let (r, vj) = (
            row.rf.as_ptr().add(a * n),
            row.v.as_ptr().add(j as usize * n),
        );
        let av = _mm256_castsi256_pd(_mm256_set1_epi64x(1i64 << a));
        for k in (0..n4).step_by(4) {
            let x = _mm256_add_pd(
                _mm256_loadu_pd(r.add(k)),
                _mm256_mul_pd(gv, _mm256_loadu_pd(vj.add(k))),
            );
            let b = _mm256_loadu_pd(best.as_ptr().add(k));
            let gt = _mm256_cmp_pd::<_CMP_GT_OQ>(x, b);
            let sc = _mm256_max_pd(_mm256_loadu_pd(second.as_ptr().add(k)), _mm256_min_pd(x, b));
            let ar = _mm256_blendv_pd(_mm256_loadu_pd(arg.as_ptr().add(k)), av, gt);
            _mm256_storeu_pd(second.as_mut_ptr().add(k), sc);
            _mm256_storeu_pd(arg.as_mut_ptr().add(k), ar);
            _mm256_storeu_pd(best.as_mut_ptr().add(k), _mm256_max_pd(x, b));
        }
    }
    if n4 < n {
        sweep_state_sse2(best, second, arg, row, n4);
    }
}
