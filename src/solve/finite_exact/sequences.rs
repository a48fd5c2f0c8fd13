//! The fast path of [`super::solve_finite`]: value classes as reward sequences, ordered in
//! `f64` with a certified error bound, compared exactly only when two are too close to tell.
//!
//! **Why equal values are equal sequences.** Scaled by the common denominator `D`, the value
//! of a state with `k` steps to go is `sum_{i<k} c_i gamma^i`: `c_i` is the reward collected
//! at step `i`, or the absorbing reward once a terminal is entered. Let `gamma = p / q` in
//! lowest terms. If two such sums are equal with coefficient differences `d_i`, not all 0,
//! take the lowest `i0` with `d_i0 != 0`; multiplying by `q^m / p^i0` gives
//! `d_i0 q^(m - i0) = 0 (mod p)`, so `p | d_i0`. When every difference between two
//! coefficients is below `p` in absolute value (on the tasks: rewards in {-1, 0, 1}, `p = 99`)
//! that is impossible: **equal values have identical coefficient sequences**. So a class
//! with `k` steps to go is a pair (coefficient, class with `k - 1` to go), hash-consed, and
//! no arithmetic is needed to find ties: two actions tie exactly iff their pairs are equal.
//! The caller checks the condition and takes the general path otherwise.
//!
//! **Order.** Classes are sorted by an `f64` value computed by the same recurrence
//! `v = c + gamma v'`; its error after `k` steps is at most `16 u A k (k + 1)` (`u = 2^-53`, `A`
//! the largest coefficient in absolute value; with the coefficients and `gamma` rounded to
//! within `4u`, each step adds at most `10.1 u A (k + 1)` and scales the old error by
//! `1 + 6u`, as `|v| <= A k`). Two keys whose `f64` values differ
//! by more than twice that are ordered as the floats say; closer ones are compared exactly,
//! by walking both sequences down until they reach the same class (everything after that
//! is common and cancels) and evaluating the sign of the difference with integers.
//!
//! **Repeated steps.** As in the general path, when a level has the same classes as the one
//! before, the next step has the same keys; if they still sort the same way, every decision
//! repeats and nothing per state is touched (the class definitions are even shared).
//!
//! # Complexity
//! Per step decided anew: O(n_states * n_actions + K log K) `f64` work for `K` distinct
//! keys; per repeated step O(K). Plus O(m^2 log q / 64) word operations per exact
//! comparison of sequences that differ over their first `m` steps (rare: only for gaps
//! near `f64` resolution), and one big-integer multiply-add per class on the sequences of
//! the final classes. Memory: O(T K) for the class definitions.

use std::cmp::Ordering;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::{lowest_terms, successors, FiniteSolution, Trail, Values, OTHER_END, SUCCESS};
use crate::rational::{to_f64, Gamma};
use crate::solve::DetMdp;

/// The classes of one level: (coefficient index, class one level down), by increasing value.
type Defs = Vec<(u16, u32)>;

/// `x`'s bits as an integer with the same order (for a plain integer sort of the floats).
fn ordered_bits(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b | 1 << 63
    }
}

/// The inverse of [`ordered_bits`].
fn from_ordered_bits(o: u64) -> f64 {
    f64::from_bits(if o >> 63 == 1 { o & !(1 << 63) } else { !o })
}

/// The distinct coefficients, scaled by `den` to integers, and their `f64` values.
struct Coeffs {
    ints: Vec<BigInt>,
    f: Vec<f64>,
}

/// What a step decided besides the numbers, to try again on the next step.
struct Shape {
    /// Every distinct key, by increasing value.
    order: Vec<u32>,
    masks: Vec<u8>,
}

/// Every level's class definitions (levels with the same definitions share one entry).
struct Levels {
    store: Vec<Defs>,
    at: Vec<u32>,
}

impl Levels {
    fn defs(&self, k: usize) -> &Defs {
        &self.store[self.at[k] as usize]
    }
}

/// The fast path, or `None` when some two coefficients differ by `p` or more (then equal
/// values need not be equal sequences) or do not fit an `f64`.
///
/// Its step loop stays whole (the steps it calls are [`step_keys`], [`sort_runs`],
/// [`best_actions`], [`new_classes`]): what remains threads the level's classes, the repeated
/// shape and the trail from one step to the next.
pub(super) fn solve(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
    want: Values,
) -> Option<FiniteSolution> {
    let (n, na) = (mdp.n_states, mdp.n_actions);
    let t_max = horizon as usize;
    let Setup {
        den,
        coeffs,
        of_reward,
        abs,
        p,
        q,
        a_max,
    } = setup(mdp, gamma, absorbing)?;
    let nv = coeffs.ints.len();
    let g = to_f64(gamma);
    let tol = |k: usize| tolerance(a_max, k);

    // Level 0: one class (the empty sequence), which the terminal is in too.
    let mut levels = Levels {
        store: vec![Vec::new()],
        at: vec![0],
    };
    let mut val: Vec<f64> = vec![0.0];
    let mut class: Vec<u32> = vec![0; n];
    let mut term: u32 = 0;
    let mut shape: Option<Shape> = None;
    let mut stable = false;
    let mut trail = Trail::new(mdp, t_max);
    // Per (s, a): coefficient index, and the successor state (or SUCCESS, OTHER_END).
    let succ = successors(mdp);
    let coef_of: Vec<u16> = mdp.reward.iter().map(|&r| of_reward[r as usize]).collect();
    for k in 1..=t_max {
        let t = t_max - k;
        let c = val.len();
        let key_val = |key: u32| {
            let (v, cl) = (key as usize / c, key as usize % c);
            coeffs.f[v] + g * val[cl]
        };
        let cmp = |x: u32, y: u32| {
            let (fx, fy) = (key_val(x), key_val(y));
            if fy - fx > tol(k) {
                Ordering::Less
            } else if fx - fy > tol(k) {
                Ordering::Greater
            } else {
                exact_cmp(&levels, &coeffs, &p, &q, k, c, x, y)
            }
        };
        let repeated = match (&shape, stable) {
            (Some(sh), true) => sh
                .order
                .windows(2)
                .all(|w| cmp(w[0], w[1]) == Ordering::Less),
            _ => false,
        };
        if repeated {
            let sh = shape.as_ref().expect("checked");
            trail.keys += sh.order.len();
            // Same keys in the same order: the same classes, defined alike.
            let same = levels.at[k - 1];
            levels.at.push(same);
        } else {
            let term_key = abs as u32 * c as u32 + term;
            let (used, key_of) = step_keys(&succ, &coef_of, &class, term, c, nv, term_key);
            // Sorted by the floats (as order-preserving integers), then runs of keys closer
            // than the error bound sorted exactly; keys in different runs are ordered by
            // their floats.
            let mut by_float: Vec<(u64, u32)> = used
                .iter()
                .enumerate()
                .filter(|(_, &u)| u)
                .map(|(key, _)| (ordered_bits(key_val(key as u32)), key as u32))
                .collect();
            by_float.sort_unstable();
            let mut order = sort_runs(&by_float, tol(k), |x, y| {
                exact_cmp(&levels, &coeffs, &p, &q, k, c, x, y)
            });
            let mut rank = vec![0u32; nv * c];
            for (r, &key) in order.iter().enumerate() {
                rank[key as usize] = r as u32;
            }
            let mut attained = vec![false; nv * c];
            attained[term_key as usize] = true;
            let (masks, best_key) = best_actions(&key_of, &rank, na, &mut attained);
            // The new classes: the attained keys, by increasing value.
            let (defs, new_class, new_term) =
                new_classes(&order, &attained, &best_key, term_key, c);
            stable = new_class == class && new_term == term && defs.len() == c;
            class = new_class;
            term = new_term;
            trail.keys += order.len();
            levels.store.push(defs);
            levels.at.push((levels.store.len() - 1) as u32);
            trail.decided(&masks);
            order.shrink_to_fit();
            shape = Some(Shape { order, masks });
        }
        // The new level's floats, from its definitions.
        let new_val: Vec<f64> = levels
            .defs(k)
            .iter()
            .map(|&(v, cl)| coeffs.f[v as usize] + g * val[cl as usize])
            .collect();
        val = new_val;
        let masks = &shape.as_ref().expect("set by the first step").masks;
        trail.close(t, !repeated, masks, &succ);
    }
    let values = match want {
        Values::All => exact_values(&levels, &coeffs, &p, &q, &den, t_max, &class),
        Values::Skip => Vec::new(),
    };
    Some(trail.solution(mdp, values, shape.map(|sh| sh.masks)))
}

/// The coefficients of the fast path, or `None` when it does not apply (see [`solve`]).
struct Setup {
    /// The rewards' and `absorbing`'s common denominator `D`.
    den: BigInt,
    coeffs: Coeffs,
    /// Per reward index, its coefficient index; and the absorbing value's.
    of_reward: Vec<u16>,
    abs: u16,
    /// `gamma = p / q`.
    p: BigInt,
    q: BigInt,
    /// The largest coefficient's magnitude, rounded up.
    a_max: f64,
}

/// The distinct coefficients over their common denominator, when every two differ by less
/// than `p` and all fit an `f64`.
fn setup(mdp: &DetMdp, gamma: &Gamma, absorbing: &BigRational) -> Option<Setup> {
    let mut den = BigInt::one();
    for v in mdp.reward_values.iter().chain(std::iter::once(absorbing)) {
        den = den.lcm(v.denom());
    }
    let scale = |v: &BigRational| v.numer() * (&den / v.denom());
    let scaled: Vec<BigInt> = mdp.reward_values.iter().map(scale).collect();
    let a_abs = scale(absorbing);
    let (p, q) = (gamma.numer().clone(), gamma.denom().clone());
    // The condition first: a learned D has thousands of distinct rewards, and the index below
    // is quadratic in them (it is cheap once the condition holds: at most p distinct values).
    let all = || scaled.iter().chain(std::iter::once(&a_abs));
    let lo = all().min().expect("the absorbing value at least");
    let hi = all().max().expect("the absorbing value at least");
    if hi - lo >= p {
        return None;
    }
    let mut ints: Vec<BigInt> = Vec::new();
    let mut index = |x: &BigInt| -> u16 {
        match ints.iter().position(|y| y == x) {
            Some(i) => i as u16,
            None => {
                ints.push(x.clone());
                (ints.len() - 1) as u16
            }
        }
    };
    let of_reward: Vec<u16> = scaled.iter().map(&mut index).collect();
    let abs = index(&a_abs);
    let coeffs = Coeffs {
        f: ints
            .iter()
            .map(|a| to_f64(&BigRational::new(a.clone(), den.clone())))
            .collect(),
        ints,
    };
    if coeffs.f.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let a_max = coeffs.f.iter().fold(0.0f64, |m, x| m.max(x.abs())) * (1.0 + 1e-12);
    Some(Setup {
        den,
        coeffs,
        of_reward,
        abs,
        p,
        q,
        a_max,
    })
}

/// The error bound of the floats of the keys with `k` steps to go.
fn tolerance(a_max: f64, k: usize) -> f64 {
    let u = f64::EPSILON / 2.0;
    let kf = k as f64;
    2.0 * 16.0 * u * a_max * kf * (kf + 1.0) * (1.0 + 1e-9) + f64::MIN_POSITIVE
}

/// Every pair's Q-key `(coefficient, class of the successor)` as `coefficient * c + class`
/// (`c` classes one level down; a terminal is in class `term`), and which keys occur
/// (`term_key` always).
fn step_keys(
    succ: &[u32],
    coef_of: &[u16],
    class: &[u32],
    term: u32,
    c: usize,
    nv: usize,
    term_key: u32,
) -> (Vec<bool>, Vec<u32>) {
    let mut used = vec![false; nv * c];
    let mut key_of = vec![0u32; succ.len()];
    used[term_key as usize] = true;
    for i in 0..succ.len() {
        let cl = match succ[i] {
            SUCCESS | OTHER_END => term,
            j => class[j as usize],
        };
        let key = coef_of[i] as u32 * c as u32 + cl;
        used[key as usize] = true;
        key_of[i] = key;
    }
    (used, key_of)
}

/// The new level's classes: the attained keys of `order`, by increasing value, as
/// (coefficient, class one level down); each state's class (of its best key) and the
/// terminal's (of `term_key`).
fn new_classes(
    order: &[u32],
    attained: &[bool],
    best_key: &[u32],
    term_key: u32,
    c: usize,
) -> (Defs, Vec<u32>, u32) {
    let mut id = vec![u32::MAX; attained.len()];
    let mut defs: Defs = Vec::new();
    for &key in order {
        if attained[key as usize] {
            id[key as usize] = defs.len() as u32;
            defs.push(((key as usize / c) as u16, (key as usize % c) as u32));
        }
    }
    let new_class: Vec<u32> = best_key.iter().map(|&b| id[b as usize]).collect();
    (defs, new_class, id[term_key as usize])
}

/// The keys of `by_float` (sorted by their floats' bits) in exact order: runs of keys closer
/// than `tol_k` sorted by `exact`, keys in different runs ordered by their floats.
fn sort_runs(
    by_float: &[(u64, u32)],
    tol_k: f64,
    exact: impl Fn(u32, u32) -> Ordering,
) -> Vec<u32> {
    let mut order: Vec<u32> = Vec::with_capacity(by_float.len());
    let mut i = 0;
    while i < by_float.len() {
        let mut j = i + 1;
        while j < by_float.len()
            && from_ordered_bits(by_float[j].0) - from_ordered_bits(by_float[j - 1].0) <= tol_k
        {
            j += 1;
        }
        let start = order.len();
        order.extend(by_float[i..j].iter().map(|x| x.1));
        if j - i > 1 {
            order[start..].sort_by(|&x, &y| exact(x, y));
        }
        i = j;
    }
    order
}

/// Per state of `key_of` (`na` keys a state), the optimal actions and the best key, by
/// `rank`; every best key marked in `attained`.
fn best_actions(
    key_of: &[u32],
    rank: &[u32],
    na: usize,
    attained: &mut [bool],
) -> (Vec<u8>, Vec<u32>) {
    let n = key_of.len() / na;
    let mut masks = vec![0u8; n];
    let mut best_key = vec![0u32; n];
    for s in 0..n {
        let keys = &key_of[s * na..(s + 1) * na];
        // Distinct keys have distinct ranks, so the optimal actions are those with the best
        // key itself.
        let (mut best, mut best_rank, mut mask) = (keys[0], rank[keys[0] as usize], 1u8);
        for (a, &key) in keys.iter().enumerate().skip(1) {
            let r = rank[key as usize];
            if r > best_rank {
                (best, best_rank, mask) = (key, r, 1 << a);
            } else if key == best {
                mask |= 1 << a;
            }
        }
        masks[s] = mask;
        best_key[s] = best;
        attained[best as usize] = true;
    }
    (masks, best_key)
}

/// The exact order of two distinct keys with `k` steps to go (never equal: see the module
/// docs). Walks both sequences down to where they join and evaluates the difference of
/// their prefixes, `sum_{i<m} d_i gamma^i`, by Horner's rule in integers:
/// `H_m = 0, H_i = d_i q^(m - i) + p H_(i+1)`, whose sign is the sign of the difference.
#[allow(clippy::too_many_arguments)]
fn exact_cmp(
    levels: &Levels,
    coeffs: &Coeffs,
    p: &BigInt,
    q: &BigInt,
    k: usize,
    c: usize,
    x: u32,
    y: u32,
) -> Ordering {
    if x == y {
        return Ordering::Equal;
    }
    let (vx, mut a) = (x as usize / c, (x as usize % c) as u32);
    let (vy, mut b) = (y as usize / c, (y as usize % c) as u32);
    let mut d: Vec<BigInt> = vec![&coeffs.ints[vx] - &coeffs.ints[vy]];
    let mut lvl = k - 1;
    while a != b {
        // Level 0 has one class, so the walk ends by lvl = 0.
        let defs = levels.defs(lvl);
        let (va, ca) = defs[a as usize];
        let (vb, cb) = defs[b as usize];
        d.push(&coeffs.ints[va as usize] - &coeffs.ints[vb as usize]);
        a = ca;
        b = cb;
        lvl -= 1;
    }
    let mut h = BigInt::zero();
    let mut q_pow = q.clone();
    for di in d.iter().rev() {
        h = di * &q_pow + p * &h;
        q_pow *= q;
    }
    let sign = h.sign();
    debug_assert!(!h.is_zero(), "distinct sequences have distinct values");
    match sign {
        num_bigint::Sign::Minus => Ordering::Less,
        num_bigint::Sign::NoSign => Ordering::Equal,
        num_bigint::Sign::Plus => Ordering::Greater,
    }
}

/// `V_0` of every state exactly, as numerators over `D q^T` of the classes the states are
/// in with `T` steps to go. The first class is evaluated down its whole sequence; every
/// later one walks down its own until it meets a class an earlier one went through (each
/// class marks the classes it passes), and adds to that one's numerator the difference of
/// their prefixes, `H q^(T - m)` for prefixes of length `m`: big numbers only as long as the
/// sequences differ, and marks (not numbers) on the shared parts.
fn exact_values(
    levels: &Levels,
    coeffs: &Coeffs,
    p: &BigInt,
    q: &BigInt,
    den: &BigInt,
    t_max: usize,
    class: &[u32],
) -> Vec<BigRational> {
    let mut q_pows = vec![BigInt::one()];
    for k in 1..=t_max {
        let next = &q_pows[k - 1] * q;
        q_pows.push(next);
    }
    // sum_{i<m} d_i p^i q^(m-i) by Horner's rule, for m = d.len().
    let horner = |d: &[BigInt]| {
        let mut h = BigInt::zero();
        for (i, di) in d.iter().enumerate().rev() {
            h = di * &q_pows[d.len() - i] + p * &h;
        }
        h
    };
    let mut owner: Vec<Vec<u32>> = (0..=t_max)
        .map(|l| vec![u32::MAX; levels.defs(l).len().max(1)])
        .collect();
    let n_top = owner[t_max].len();
    let mut nums: Vec<Option<BigInt>> = vec![None; n_top];
    let denom = den * &q_pows[t_max];
    let dq = den * q;
    let mut per_class: Vec<Option<BigRational>> = vec![None; n_top];
    for &x in class {
        if nums[x as usize].is_some() {
            continue;
        }
        let mut coefs: Vec<BigInt> = Vec::new();
        let (mut lvl, mut cl) = (t_max, x);
        while lvl > 0 && owner[lvl][cl as usize] == u32::MAX {
            owner[lvl][cl as usize] = x;
            let (v, child) = levels.defs(lvl)[cl as usize];
            coefs.push(coeffs.ints[v as usize].clone());
            cl = child;
            lvl -= 1;
        }
        let num = if lvl == 0 && owner[0][0] == u32::MAX {
            owner[0][0] = x;
            horner(&coefs)
        } else {
            let y = owner[lvl][cl as usize];
            let m = coefs.len();
            let mut cy = y;
            for (l, d) in (t_max - m + 1..=t_max).rev().zip(coefs.iter_mut()) {
                let (v, child) = levels.defs(l)[cy as usize];
                *d -= &coeffs.ints[v as usize];
                cy = child;
            }
            let base = nums[y as usize].as_ref().expect("evaluated first");
            base + horner(&coefs) * &q_pows[t_max - m]
        };
        nums[x as usize] = Some(num);
    }
    class
        .iter()
        .map(|&x| {
            per_class[x as usize]
                .get_or_insert_with(|| {
                    let num = nums[x as usize].as_ref().expect("evaluated above");
                    lowest_terms(num, &denom, &dq)
                })
                .clone()
        })
        .collect()
}
