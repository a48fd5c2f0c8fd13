//! Exact finite-horizon backward induction (time in the state, truncation = timeout).
//!
//! `V_T = 0`, `V_t(s) = max_a r(s, a) + gamma W_{t+1}(s, a)`, where `W` is `V_{t+1}(next)` for
//! a state and the terminal's value for a terminal: DAC's absorbing state pays `r_abs` per
//! step until the step limit, `r_abs (1 - gamma^left) / (1 - gamma)` with `left = T - t - 1`
//! steps after the terminal is entered. Same semantics as the `f64` version in `verify`, but
//! ties are exact: an action is optimal iff its value equals the best one exactly, however
//! small the gap (values here differ by as little as `gamma^T`, far below `f64` resolution).
//!
//! Three exact paths, one answer (proptests check they agree, and each against brute force):
//!
//! - **Sequences** ([`sequences`], taken whenever every two coefficients, the rewards and
//!   `r_abs` over their common denominator `D`, differ by less than the numerator `p` of
//!   `gamma = p / q`; on the tasks' oracle rows always). Equal values then have identical
//!   reward sequences, so classes of equal value are hash-consed pairs (reward, class one step
//!   later), ordered by `f64` values with a certified error bound and compared exactly only
//!   when closer than that bound. No big integers per step; the final values are evaluated
//!   once per class, big numbers only where the sequences differ.
//! - **Filtered** ([`filtered`], otherwise: rewards of a learned discriminator, where nearly
//!   every pair has its own dyadic reward and the classes are nearly the pairs). Backward
//!   induction on the states in `f64` with a rigorous error bound; a comparison the bound
//!   cannot decide (a tie or a near-tie) is decided exactly by walking both sides forward
//!   along the canonical optimal policy of the later steps until they meet. It gives up when
//!   ties are everywhere (a walk budget), for:
//!
//! - **Values** ([`solve_finite_by_values`]). Every value at time `t` is an
//!   integer over the same denominator `D q^(T - t)`: `N_t = a_r q^(T-t) + p N_{t+1}`
//!   (`r = a_r / D`). The distinct Q-keys `(reward index, class of the successor)` are
//!   evaluated once per step (one multiply-add each), sorted, and ranked; a state's value
//!   class is the best rank among its actions and its optimal set is the actions attaining
//!   that rank.
//!
//! **Lanes** ([`lanes`], [`solve_finite_lanes`]): the filtered path for many problems that share
//! their transitions (the layouts of one component under a learned discriminator), their
//! float sweeps side by side in SIMD lanes, each lane deciding exactly what it would alone.
//!
//! **Shared across time steps (sequences and values).** When a level has the same classes as
//! the one before, the next step has the same keys; if their values still sort the same way
//! with the same ties (checked exactly), every decision repeats, and the step costs O(K) with
//! nothing per state. On the tasks most rows settle after a few dozen steps (the rows that keep
//! collecting rewards on a loop do not: their classes reorder every step).
//!
//! # Complexity
//! O(T * (n_states * n_actions + K log K)) time for `K` distinct Q-keys per step (a few
//! hundred on the tasks) on the steps decided anew, O(K) on repeated steps; the values path
//! adds one big-integer multiply-add per key and step; the filtered path costs
//! O(T * n_states * n_actions) float operations plus its walks ([`filtered`]). Final values
//! (only with [`Values::All`]) reduced without big gcds ([`lowest_terms`]). The canonical
//! (lowest optimal) policy is stored once per distinct policy; O(n_states + K) numbers per
//! level at a time.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Zero};

mod filtered;
mod lanes;
mod sequences;
mod trail;

pub use lanes::Lanes;
use trail::{Trail, WalkerSlots};

use super::{DetMdp, Next, SolveError, TerminalKind};
use crate::rational::Gamma;

/// The exact finite-horizon answer for one component.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FiniteSolution {
    /// `V_0` of every state, exactly (empty with [`Values::Skip`]).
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

/// One level of the induction: the distinct values of the level (numerators over
/// `D q^(T - t)`), increasing; each state's class (index into `vals`); the terminal's class.
struct Level {
    vals: Vec<BigInt>,
    class: Vec<u32>,
    term: u32,
}

/// Everything a step decided except the numbers: when the next step reads a level with the
/// same classes, it has the same keys, and if their values still sort the same way with the
/// same ties, it decides exactly the same (see the module docs).
struct Shape {
    /// Classes of the level read (a key id is reward index * `c` + class of the successor).
    c: usize,
    /// The distinct keys, by increasing value.
    order: Vec<u32>,
    /// `tie[i]`: key `order[i]` is worth exactly as much as `order[i - 1]`.
    tie: Vec<bool>,
    /// Where the terminal's value went among the distinct key values, and whether it
    /// equalled one of them.
    term: (u32, bool),
    /// Optimal actions per state.
    masks: Vec<u8>,
}

/// The numbers one step needs besides the level it reads: the reward numerators scaled to
/// the step's denominator, `p`, and the terminal's numerator at the new level.
struct StepInput<'a> {
    head: &'a [BigInt],
    p: &'a BigInt,
    term_val: BigInt,
}

/// Which exact values at time 0 a solve returns in [`FiniteSolution::values`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Values {
    /// Every state's.
    All,
    /// None (`values` is empty): the optimal sets, success flags and canonical ends only,
    /// which is all a success analysis reads.
    Skip,
}

/// Solves `mdp` over `horizon` steps at `gamma` exactly; every terminal is worth the
/// absorbing value described in the module docs (pass 0 except for DAC).
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed MDP.
///
/// # Complexity
/// See the module docs.
pub fn solve_finite(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
) -> Result<FiniteSolution, SolveError> {
    solve_finite_with(mdp, gamma, absorbing, horizon, Values::All)
}

/// [`solve_finite`] with a choice of the values returned: the sequence path where its
/// condition holds, else the filtered path, else (floats that do not fit, or ties everywhere)
/// the general one. The same answer whichever runs.
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed MDP.
pub fn solve_finite_with(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
    values: Values,
) -> Result<FiniteSolution, SolveError> {
    mdp.validate()?;
    if let Some(sol) = sequences::solve(mdp, gamma, absorbing, horizon, values) {
        return Ok(sol);
    }
    let want = values == Values::All;
    match filtered::solve(mdp, gamma, absorbing, horizon, want, true) {
        Some(sol) => Ok(sol),
        None => by_values(mdp, gamma, absorbing, horizon, values),
    }
}

/// The problems of `lanes`, which share the transitions of `shape`, by the filtered path side
/// by side ([`lanes`]; exact values skipped): per lane [`solve_finite_with`]'s answer with
/// [`Values::Skip`], or `None` where the filtered path gives up (then solve that lane's
/// problem with [`solve_finite_with`]).
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed `shape`.
pub fn solve_finite_lanes(
    shape: &DetMdp,
    lanes: &Lanes,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
) -> Result<Vec<Option<FiniteSolution>>, SolveError> {
    shape.validate()?;
    Ok(lanes::solve(shape, lanes, gamma, absorbing, horizon))
}

/// [`solve_finite`] by the filtered path ([`filtered`]) whatever the rewards, without its
/// walk budget (the general path only where the floats do not fit); the same answer, for
/// cross-checks.
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed MDP.
pub fn solve_finite_by_floats(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
) -> Result<FiniteSolution, SolveError> {
    mdp.validate()?;
    match filtered::solve(mdp, gamma, absorbing, horizon, true, false) {
        Some(sol) => Ok(sol),
        None => by_values(mdp, gamma, absorbing, horizon, Values::All),
    }
}

/// [`solve_finite`] by the general path only (exact big-integer values at every step),
/// whatever the rewards and `gamma`; the same answer, for cross-checks.
///
/// # Errors
/// [`SolveError::Mdp`] for a malformed MDP.
pub fn solve_finite_by_values(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
) -> Result<FiniteSolution, SolveError> {
    mdp.validate()?;
    by_values(mdp, gamma, absorbing, horizon, Values::All)
}

/// The general path on a validated MDP.
fn by_values(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
    want: Values,
) -> Result<FiniteSolution, SolveError> {
    let n = mdp.n_states;
    let t_max = horizon as usize;
    let mut den = BigInt::one();
    for v in mdp.reward_values.iter().chain(std::iter::once(absorbing)) {
        den = den.lcm(v.denom());
    }
    let scale = |v: &BigRational| v.numer() * (&den / v.denom());
    let rewards: Vec<BigInt> = mdp.reward_values.iter().map(scale).collect();
    let a_abs = scale(absorbing);
    let (p, q) = (gamma.numer().clone(), gamma.denom().clone());

    // Level T: every value 0, one class, the terminal in it.
    let mut level = Level {
        vals: vec![BigInt::zero()],
        class: vec![0; n],
        term: 0,
    };
    let mut shape: Option<Shape> = None;
    // The last step's shape applies to the next one (its level has the same classes).
    let mut stable = false;
    // S_left = sum_{j<left} p^j q^(left-j): the absorbing numerator after `left` steps.
    let mut s_left = BigInt::zero();
    let mut q_pow = BigInt::one(); // q^(T - t)
    let mut trail = Trail::new(mdp, t_max);
    let succ = successors(mdp);
    for t in (0..t_max).rev() {
        q_pow *= &q;
        // The terminal at level t (entered by an action at t - 1): `left = T - t` absorbing
        // steps, numerator a_abs * S_left over D q^(T-t).
        s_left = &q_pow + &p * &s_left;
        let head: Vec<BigInt> = rewards.iter().map(|a| a * &q_pow).collect();
        let input = StepInput {
            head: &head,
            p: &p,
            term_val: &a_abs * &s_left,
        };
        let repeated = match (&shape, stable) {
            (Some(sh), true) => reuse_step(sh, &level, &input),
            _ => None,
        };
        let decided_anew = repeated.is_none();
        match repeated {
            Some(vals) => {
                trail.keys += vals.len();
                level.vals = vals;
            }
            None => {
                let (sh, next) = full_step(mdp, &level, &input);
                trail.keys += sh.order.len();
                stable = next.class == level.class
                    && next.term == level.term
                    && next.vals.len() == level.vals.len();
                level = next;
                trail.decided(&sh.masks);
                shape = Some(sh);
            }
        }
        let masks = &shape.as_ref().expect("set by the first step").masks;
        trail.close(t, decided_anew, masks, &succ);
    }
    if want == Values::Skip {
        return Ok(trail.solution(mdp, Vec::new(), shape.map(|sh| sh.masks)));
    }
    // level describes V_0 over D q^T; only the classes some state is in are reduced.
    let denom = &den * &q_pow;
    let dq = &den * &q;
    let mut per_class: Vec<Option<BigRational>> = vec![None; level.vals.len()];
    let values = (0..n)
        .map(|s| {
            let c = level.class[s] as usize;
            per_class[c]
                .get_or_insert_with(|| lowest_terms(&level.vals[c], &denom, &dq))
                .clone()
        })
        .collect();
    Ok(trail.solution(mdp, values, shape.map(|sh| sh.masks)))
}

/// One step decided from scratch: every `(s, a)` mapped to its key, the distinct keys valued
/// and sorted, each state's best rank and optimal set read off.
///
/// O(n_states * n_actions + K log K) with `K` big-integer additions.
fn full_step(mdp: &DetMdp, level: &Level, input: &StepInput) -> (Shape, Level) {
    let (n, na) = (mdp.n_states, mdp.n_actions);
    let c = level.vals.len();
    let nr = input.head.len();
    let mut used = vec![false; nr * c];
    let mut key_of = vec![0u32; n * na];
    for s in 0..n {
        for a in 0..na {
            let cn = match mdp.next(s, a) {
                Next::State(j) => level.class[j as usize],
                Next::Terminal(_) => level.term,
            } as usize;
            let k = mdp.reward_index(s, a) as usize * c + cn;
            used[k] = true;
            key_of[s * na + a] = k as u32;
        }
    }
    // One product per successor class, not per key: a key is one addition.
    let mut tail: Vec<Option<BigInt>> = vec![None; c];
    let mut keys: Vec<(BigInt, u32)> = Vec::new();
    for (k, _) in used.iter().enumerate().filter(|(_, &u)| u) {
        let (r, cn) = (k / c, k % c);
        let t = tail[cn].get_or_insert_with(|| input.p * &level.vals[cn]);
        keys.push((&input.head[r] + &*t, k as u32));
    }
    keys.sort_unstable();
    // Rank by value; equal values share a rank.
    let mut rank_of_key = vec![u32::MAX; nr * c];
    let mut vals: Vec<BigInt> = Vec::with_capacity(keys.len() + 1);
    let mut order = Vec::with_capacity(keys.len());
    let mut tie = Vec::with_capacity(keys.len());
    for (v, k) in keys {
        let same = vals.last() == Some(&v);
        if !same {
            vals.push(v);
        }
        tie.push(same);
        order.push(k);
        rank_of_key[k as usize] = (vals.len() - 1) as u32;
    }
    let mut class = vec![0u32; n];
    let mut masks = vec![0u8; n];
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
        class[s] = best;
        masks[s] = mask;
    }
    // The terminal joins the level's classes.
    let (tc, merged) = insert_sorted(&mut vals, input.term_val.clone());
    if !merged {
        for x in class.iter_mut() {
            if *x >= tc {
                *x += 1;
            }
        }
    }
    let shape = Shape {
        c,
        order,
        tie,
        term: (tc, merged),
        masks,
    };
    (
        shape,
        Level {
            vals,
            class,
            term: tc,
        },
    )
}

/// The step again with the last step's decisions, if they still hold: the keys (the same,
/// since the level read has the same classes) valued, and checked to sort in the same order
/// with the same ties and the terminal landing in the same place. Returns the new level's
/// values, or `None` when anything moved.
///
/// O(K) big-integer additions and comparisons; nothing per state.
fn reuse_step(shape: &Shape, level: &Level, input: &StepInput) -> Option<Vec<BigInt>> {
    let c = shape.c;
    debug_assert_eq!(c, level.vals.len());
    let mut tail: Vec<Option<BigInt>> = vec![None; c];
    let mut vals: Vec<BigInt> = Vec::with_capacity(shape.order.len() + 1);
    for (&k, &tie) in shape.order.iter().zip(&shape.tie) {
        let (r, cn) = (k as usize / c, k as usize % c);
        let t = tail[cn].get_or_insert_with(|| input.p * &level.vals[cn]);
        let v = &input.head[r] + &*t;
        match vals.last() {
            None => vals.push(v),
            Some(last) => match (last.cmp(&v), tie) {
                (std::cmp::Ordering::Equal, true) => {}
                (std::cmp::Ordering::Less, false) => vals.push(v),
                _ => return None,
            },
        }
    }
    let (tc, merged) = shape.term;
    let tc = tc as usize;
    let tv = &input.term_val;
    if merged {
        (vals.get(tc) == Some(tv)).then_some(())?;
    } else {
        let above = tc == 0 || &vals[tc - 1] < tv;
        let below = tc == vals.len() || tv < &vals[tc];
        (above && below).then_some(())?;
        vals.insert(tc, input.term_val.clone());
    }
    Some(vals)
}

/// Successor codes for terminals in a [`successors`] table (states are `0..n_states`, far
/// below).
const SUCCESS: u32 = u32::MAX;
const OTHER_END: u32 = u32::MAX - 1;

/// Per (s, a): the successor state, or [`SUCCESS`] or [`OTHER_END`] for a terminal.
fn successors(mdp: &DetMdp) -> Vec<u32> {
    mdp.next
        .iter()
        .map(|x| match x {
            Next::State(j) => *j,
            Next::Terminal(TerminalKind::Success) => SUCCESS,
            Next::Terminal(_) => OTHER_END,
        })
        .collect()
}

/// `v / denom` in lowest terms, where every prime of `denom` divides `dq` (here `D q^T`
/// and `D q`). A big gcd of numbers with O(T log q) bits would dominate the whole solve;
/// instead each round finds a common factor through `v mod dq` (a small number) and divides
/// it out, until `v` is coprime to `dq`, hence to `denom`. Each round is a division by a
/// small number, and there are at most as many rounds as `denom` has prime factors.
fn lowest_terms(v: &BigInt, denom: &BigInt, dq: &BigInt) -> BigRational {
    if v.is_zero() {
        return BigRational::zero();
    }
    let (mut num, mut den) = (v.clone(), denom.clone());
    loop {
        let g = (&num % dq).gcd(dq);
        let g = (&den % &g).gcd(&g);
        if g.is_one() {
            return BigRational::new_raw(num, den);
        }
        num /= &g;
        den /= &g;
    }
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
