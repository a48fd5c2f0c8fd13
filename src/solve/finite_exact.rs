//! Exact finite-horizon backward induction (time in the state, truncation = timeout).
//!
//! `V_T = 0`, `V_t(s) = max_a r(s, a) + gamma W_{t+1}(s, a)`, where `W` is `V_{t+1}(next)` for
//! a state and the terminal's value for a terminal: DAC's absorbing state pays `r_abs` per
//! step until the step limit, `r_abs (1 - gamma^left) / (1 - gamma)` with `left = T - t - 1`
//! steps after the terminal is entered. Same semantics as the `f64` version in `verify`, but
//! ties are exact: an action is optimal iff its value equals the best one exactly, however
//! small the gap (values here differ by as little as `gamma^T`, far below `f64` resolution).
//!
//! **Shared structure.** With `gamma = p / q` and `D` the common denominator of the rewards
//! and `r_abs`, every value at time `t` is an integer over the same denominator
//! `D q^(T - t)`: `N_t = a_r q^(T-t) + p N_{t+1}` (`r = a_r / D`). So at each time step the
//! values are integers to compare, and states with equal values share one *class*: the
//! distinct Q-keys `(reward index, class of the successor)` are evaluated once per step (one
//! multiply-add each), sorted, and ranked; a state's value class is the best rank among its
//! actions and its optimal set is the actions attaining that rank. Everything per state is
//! array indexing on ranks; big integers are touched once per distinct key per step.
//!
//! # Complexity
//! O(T * (n_states * n_actions + K log K)) time for `K` distinct Q-keys per step (a few
//! hundred on the tasks), with one big-integer multiply-add per key, and a big gcd only for
//! final values not already in lowest terms; O(T * n_states) bytes for
//! the canonical (lowest optimal) action per step, O(n_states + K) big integers at a time.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Zero};

use super::{DetMdp, Next, SolveError, TerminalKind};
use crate::rational::Gamma;

/// The exact finite-horizon answer for one component.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FiniteSolution {
    /// `V_0` of every state, exactly.
    pub values: Vec<BigRational>,
    /// Optimal actions at time 0, per state (bitmask).
    pub optimal0: Vec<u8>,
    /// Per state at time 0: every optimal (time-dependent) policy reaches success.
    pub success_min: Vec<bool>,
    /// Per state at time 0: some optimal policy reaches success.
    pub success_max: Vec<bool>,
    /// Per state at time 0: how the canonical policy (lowest optimal action at every step)
    /// ends: `Some(kind)` for a terminal, `None` for truncation at the step limit.
    pub canonical_end: Vec<Option<TerminalKind>>,
    /// Distinct Q-keys evaluated, summed over the steps.
    pub keys: usize,
}

/// Solves `mdp` over `horizon` steps at `gamma` exactly; every terminal is worth the
/// absorbing value described in the module docs (pass 0 except for DAC).
///
/// # Errors
/// [`SolveError::BadGamma`] or [`SolveError::Mdp`].
///
/// # Complexity
/// See the module docs.
pub fn solve_finite(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
) -> Result<FiniteSolution, SolveError> {
    mdp.validate()?;
    let n = mdp.n_states;
    let na = mdp.n_actions;
    let t_max = horizon as usize;
    let mut den = BigInt::one();
    for v in mdp.reward_values.iter().chain(std::iter::once(absorbing)) {
        den = den.lcm(v.denom());
    }
    let scale = |v: &BigRational| v.numer() * (&den / v.denom());
    let rewards: Vec<BigInt> = mdp.reward_values.iter().map(scale).collect();
    let a_abs = scale(absorbing);
    let (p, q) = (gamma.numer().clone(), gamma.denom().clone());
    let nr = rewards.len();

    // Level t+1 (starting at T): class numerators over D q^(T-t-1), increasing; the state's
    // class; the terminal's class.
    let mut level_vals: Vec<BigInt> = vec![BigInt::zero()];
    let mut class_next: Vec<u32> = vec![0; n];
    let mut term_next: u32 = 0;
    // S_left = sum_{j<left} p^j q^(left-j): the absorbing numerator after `left` steps.
    let mut s_left = BigInt::zero();
    let mut q_pow = BigInt::one(); // q^(T - t)
    let mut canonical = vec![0u8; t_max * n];
    let mut smin_next = vec![false; n];
    let mut smax_next = vec![false; n];
    let (mut smin, mut smax) = (vec![false; n], vec![false; n]);
    let mut keys_total = 0usize;
    let mut optimal0 = vec![0u8; n];
    let mut key_of = vec![0u32; n * na];
    for t in (0..t_max).rev() {
        q_pow *= &q;
        let c = level_vals.len();
        // Dense key id: reward index * c + class of the successor.
        let mut used = vec![false; nr * c];
        for s in 0..n {
            for a in 0..na {
                let cn = match mdp.next(s, a) {
                    Next::State(j) => class_next[j as usize],
                    Next::Terminal(_) => term_next,
                } as usize;
                let k = mdp.reward_index(s, a) as usize * c + cn;
                used[k] = true;
                key_of[s * na + a] = k as u32;
            }
        }
        // One product per reward and per successor class, not per key: a key is one addition.
        let head: Vec<BigInt> = rewards.iter().map(|a| a * &q_pow).collect();
        let mut tail: Vec<Option<BigInt>> = vec![None; c];
        let mut keys: Vec<(BigInt, u32)> = Vec::new();
        for (k, _) in used.iter().enumerate().filter(|(_, &u)| u) {
            let (r, cn) = (k / c, k % c);
            let t = tail[cn].get_or_insert_with(|| &p * &level_vals[cn]);
            keys.push((&head[r] + &*t, k as u32));
        }
        keys_total += keys.len();
        keys.sort_unstable();
        // Rank by value; equal values share a rank.
        let mut rank_of_key = vec![u32::MAX; nr * c];
        let mut vals: Vec<BigInt> = Vec::with_capacity(keys.len() + 1);
        for (v, k) in keys {
            if vals.last() != Some(&v) {
                vals.push(v);
            }
            rank_of_key[k as usize] = (vals.len() - 1) as u32;
        }
        let mut class_now = vec![0u32; n];
        for s in 0..n {
            let ranks = &key_of[s * na..(s + 1) * na];
            let best = ranks
                .iter()
                .map(|&k| rank_of_key[k as usize])
                .max()
                .expect("at least one action");
            let mut mask = 0u8;
            for (a, &k) in ranks.iter().enumerate() {
                if rank_of_key[k as usize] == best {
                    mask |= 1 << a;
                }
            }
            class_now[s] = best;
            canonical[t * n + s] = mask.trailing_zeros() as u8;
            if t == 0 {
                optimal0[s] = mask;
            }
            let (mut all, mut any) = (true, false);
            for a in 0..na {
                if mask >> a & 1 == 0 {
                    continue;
                }
                let (lo, hi) = match mdp.next(s, a) {
                    Next::Terminal(k) => (k == TerminalKind::Success, k == TerminalKind::Success),
                    Next::State(j) => (smin_next[j as usize], smax_next[j as usize]),
                };
                all &= lo;
                any |= hi;
            }
            smin[s] = all;
            smax[s] = any;
        }
        std::mem::swap(&mut smin, &mut smin_next);
        std::mem::swap(&mut smax, &mut smax_next);
        // The terminal at level t (entered by an action at t - 1): `left = T - t` absorbing
        // steps, numerator a_abs * S_left over D q^(T-t); it joins the level's classes.
        let left_num = &q_pow + &p * &s_left; // S_{T-t} = q^(T-t) + p S_{T-t-1}
        s_left = left_num;
        let term_val = &a_abs * &s_left;
        let (tc, merged) = insert_sorted(&mut vals, term_val);
        if merged {
            term_next = tc;
        } else {
            for c in class_now.iter_mut() {
                if *c >= tc {
                    *c += 1;
                }
            }
            term_next = tc;
        }
        level_vals = vals;
        class_next = class_now;
    }
    // After the loop, level_vals/class_next describe V_0 over D q^T.
    // One gcd per class, not per state (the numbers have O(T log q) bits). `D q^T` has the
    // primes of `D q` only, so `v / (D q^T)` is already in lowest terms when `gcd(v, D q) =
    // 1`, decided by one remainder by a small number; the big gcd runs only otherwise.
    let denom = &den * &q_pow;
    let dq = &den * &q;
    let per_class: Vec<BigRational> = level_vals
        .iter()
        .map(|v| {
            if (v % &dq).gcd(&dq).is_one() {
                BigRational::new_raw(v.clone(), denom.clone())
            } else {
                BigRational::new(v.clone(), denom.clone())
            }
        })
        .collect();
    let values = (0..n)
        .map(|s| per_class[class_next[s] as usize].clone())
        .collect();
    let canonical_end = (0..n)
        .map(|s0| {
            let mut s = s0;
            for t in 0..t_max {
                match mdp.next(s, canonical[t * n + s] as usize) {
                    Next::Terminal(k) => return Some(k),
                    Next::State(j) => s = j as usize,
                }
            }
            None
        })
        .collect();
    if t_max == 0 {
        smin_next = vec![false; n];
        smax_next = vec![false; n];
    }
    Ok(FiniteSolution {
        values,
        optimal0,
        success_min: smin_next,
        success_max: smax_next,
        canonical_end,
        keys: keys_total,
    })
}

/// Inserts `v` into the increasing `vals`; returns its index and whether it was present.
fn insert_sorted(vals: &mut Vec<BigInt>, v: BigInt) -> (u32, bool) {
    match vals.binary_search(&v) {
        Ok(i) => (i as u32, true),
        Err(i) => {
            vals.insert(i, v);
            (i as u32, false)
        }
    }
}
