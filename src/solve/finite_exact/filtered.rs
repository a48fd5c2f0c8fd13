//! The path of [`super::solve_finite`] for rewards without the structure the sequence path
//! needs (a learned discriminator: nearly every pair its own dyadic reward, so equal values
//! need not be equal sequences and the general path would do big-integer work on every key
//! at every step): backward induction in `f64` with a rigorous error bound, exact arithmetic
//! only for the comparisons the floats cannot decide.
//!
//! **The bound.** With `u = 2^-53`, `A` at least every |coefficient| (the rewards and
//! `r_abs`), the float recurrence `v = fl(r + fl(g v'))` (`g` the nearest double to gamma,
//! each reward rounded to nearest) has, after `k` steps, `|v - V_k| <= B_k = 2 u A k (k + 1)`
//! plus `k` underflow quanta: the step adds at most `u A` (the reward), `2 u |v'|` (gamma
//! rounded and the product rounded) and `u |v|` (the sum rounded), `<= 3.01 u A k` in all as
//! `|V_j| <= A j`, while `B_k - B_(k-1) = 4 u A k`. The same holds for the absorbing value (the
//! recurrence of a state paying `r_abs`). The code doubles it for margin. The float value
//! kept for a state is the float Q of an action decided exactly optimal, so the bound holds
//! level after level whatever was decided exactly.
//!
//! **Decisions.** At each `(s, t)` the actions whose float Q is within `2 B_k` of the best
//! float are the candidates; one candidate is the unique optimum. Otherwise the candidates
//! are compared exactly: the same (reward, successor) is a tie; the same successor compares
//! the rewards; else both sides are walked forward along the canonical optimal policy
//! already decided for the later steps (exactly optimal, so the walk's rewards are the
//! values' own terms) until they meet (the same state at the same step, or both in a
//! terminal: everything after cancels) or the horizon, and the sign of
//! `sum_i d_i gamma^i` over the reward differences `d_i` is read from integers by Horner's
//! rule. So the optimal sets, the success flags over all optimal time-dependent policies and
//! the canonical policy are those of the exact induction, and the values at time 0 are
//! evaluated exactly along the canonical policy ([`exact_values`]).
//!
//! **When it gives up.** Ties that are everywhere (few distinct rewards with large gaps, e.g.
//! an oracle row at a large scale) would make every step walk; the walks are counted and,
//! beyond a budget of the float sweep's size, the solve returns `None` and the caller takes
//! the general path, which handles few distinct values well. Both answers are exact, so the
//! budget only moves time.
//!
//! # Complexity
//! O(T n_states n_actions) float operations; per walk O(m) big-integer steps of O(m log q)
//! bits for sequences that differ over `m` steps (at most the budget in all); the values at
//! time 0: one big-integer multiply-add per distinct (state, step) the canonical policy
//! occupies from all states. Memory: O(n_states n_actions) plus one byte per state per
//! distinct canonical policy.

use std::cmp::Ordering;

use num_bigint::{BigInt, Sign};
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Zero};

use super::{lowest_terms, successors, FiniteSolution, Trail, WalkerSlots};
use crate::rational::{to_f64, Gamma};
use crate::solve::{DetMdp, Next};

/// Walk steps allowed per float pair-step before [`solve`] gives up (see the module docs),
/// and a floor for tiny problems.
const BUDGET_PER_PAIR_STEP: f64 = 0.125;
const BUDGET_FLOOR: u64 = 20_000;

/// The exact side of the solve: the rewards as integers over one denominator (built on the
/// first walk), and the walk work so far.
pub(super) struct Exact<'a> {
    mdp: &'a DetMdp,
    absorbing: &'a BigRational,
    /// Successor per pair: a state, or `n_states` for any terminal.
    nxt: &'a [u32],
    p: BigInt,
    q: BigInt,
    /// `(D, numerator of every reward over D, of r_abs last)`.
    scaled: Option<(BigInt, Vec<BigInt>)>,
    /// Walk steps taken, and the most allowed.
    work: u64,
    budget: u64,
}

impl<'a> Exact<'a> {
    /// The exact side of a solve of `mdp` (successors `nxt`), with the walk budget of a float
    /// sweep over `horizon` steps (or none).
    pub(super) fn new(
        mdp: &'a DetMdp,
        gamma: &Gamma,
        absorbing: &'a BigRational,
        nxt: &'a [u32],
        horizon: usize,
        budget: bool,
    ) -> Exact<'a> {
        let pair_steps = (mdp.n_states * mdp.n_actions) as f64 * horizon as f64;
        Exact {
            mdp,
            absorbing,
            nxt,
            p: gamma.numer().clone(),
            q: gamma.denom().clone(),
            scaled: None,
            work: 0,
            budget: if budget {
                ((pair_steps * BUDGET_PER_PAIR_STEP) as u64).max(BUDGET_FLOOR)
            } else {
                u64::MAX
            },
        }
    }

    /// Coefficient `i`: reward `i`, or `r_abs` for `i = n_rewards` (the terminal's step).
    fn coef(&self, i: u32) -> &BigRational {
        self.mdp
            .reward_values
            .get(i as usize)
            .unwrap_or(self.absorbing)
    }

    fn scaled(&mut self) -> &(BigInt, Vec<BigInt>) {
        let (mdp, absorbing) = (self.mdp, self.absorbing);
        self.scaled.get_or_insert_with(|| {
            let all = || mdp.reward_values.iter().chain(std::iter::once(absorbing));
            // Few distinct denominators (powers of two for doubles): the lcm over those only.
            let mut dens: Vec<&BigInt> = all().map(|v| v.denom()).collect();
            dens.sort_unstable();
            dens.dedup();
            let den = dens.into_iter().fold(BigInt::one(), |d, x| d.lcm(x));
            let ints = all().map(|v| v.numer() * (&den / v.denom())).collect();
            (den, ints)
        })
    }

    /// The optimal set among the candidate actions `cand` (more than one) of state `s` at
    /// step `t`, decided exactly; `None` when the walk budget is spent.
    pub(super) fn decide(
        &mut self,
        trail: &Trail,
        t_max: usize,
        t: usize,
        s: usize,
        cand: u8,
    ) -> Option<u8> {
        let base = s * self.mdp.n_actions;
        let key = |ex: &Exact, a: u32| {
            let i = base + a as usize;
            (ex.mdp.reward[i] as u32, ex.nxt[i])
        };
        let mut rest = cand;
        let mut top = rest.trailing_zeros();
        rest &= rest - 1;
        let mut mask = 1u8 << top;
        while rest != 0 {
            let a = rest.trailing_zeros();
            rest &= rest - 1;
            let (ka, kt) = (key(self, a), key(self, top));
            match self.cmp(trail, t_max, t, ka, kt)? {
                Ordering::Greater => {
                    top = a;
                    mask = 1 << a;
                }
                Ordering::Equal => mask |= 1 << a,
                Ordering::Less => {}
            }
        }
        Some(mask)
    }

    /// The exact order of the Q-keys `(ra, xa)` and `(rb, xb)` at step `t` (coefficient,
    /// successor at `t + 1`), the later steps' canonical policies read from `trail`.
    /// `None` when the walk budget is spent.
    fn cmp(
        &mut self,
        trail: &Trail,
        t_max: usize,
        t: usize,
        a: (u32, u32),
        b: (u32, u32),
    ) -> Option<Ordering> {
        if a == b {
            return Some(Ordering::Equal);
        }
        if a.1 == b.1 {
            return Some(self.coef(a.0).cmp(self.coef(b.0)));
        }
        let (n, na) = (self.mdp.n_states as u32, self.mdp.n_actions);
        let n_rewards = self.mdp.reward_values.len() as u32;
        let mut pairs = vec![(a.0, b.0)];
        let (mut x, mut y) = (a.1, b.1);
        let step = |z: u32, policy: &[u8]| -> (u32, u32) {
            if z == n {
                (n_rewards, n)
            } else {
                let i = z as usize * na + policy[z as usize] as usize;
                (self.mdp.reward[i] as u32, self.nxt[i])
            }
        };
        for tau in t + 1..t_max {
            if x == y {
                break;
            }
            let policy = &trail.canon[trail.canon_at[tau] as usize];
            let (rx, x2) = step(x, policy);
            let (ry, y2) = step(y, policy);
            pairs.push((rx, ry));
            (x, y) = (x2, y2);
        }
        self.work += pairs.len() as u64;
        if self.work > self.budget {
            return None;
        }
        let (p, q) = (self.p.clone(), self.q.clone());
        let (_, ints) = self.scaled();
        // sum_i d_i p^i q^(m - i) by Horner's rule from the end: its sign is the order.
        let mut h = BigInt::zero();
        let mut q_pow = q.clone();
        for &(rx, ry) in pairs.iter().rev() {
            h = (&ints[rx as usize] - &ints[ry as usize]) * &q_pow + &p * &h;
            q_pow *= &q;
        }
        Some(match h.sign() {
            Sign::Minus => Ordering::Less,
            Sign::NoSign => Ordering::Equal,
            Sign::Plus => Ordering::Greater,
        })
    }
}

/// Per (s, a): the successor state, or `n_states` for any terminal (one pseudo-state: every
/// terminal's value after the same number of steps is the same).
pub(super) fn successor_states(mdp: &DetMdp) -> Vec<u32> {
    let end = mdp.n_states as u32;
    mdp.next
        .iter()
        .map(|x| match x {
            Next::State(j) => *j,
            Next::Terminal(_) => end,
        })
        .collect()
}

/// `A` of the module docs for coefficients `vals` and `r_abs = abs`, with a margin; `None`
/// when the floats of a `horizon`-step sweep at `g` may not fit an `f64`.
pub(super) fn coefficient_bound(
    vals: impl Iterator<Item = f64>,
    abs: f64,
    g: f64,
    horizon: usize,
) -> Option<f64> {
    let a_max = vals
        .chain(std::iter::once(abs))
        .fold(0.0f64, |m, x| m.max(x.abs()))
        * (1.0 + 1e-12);
    let fits = |x: f64| x.is_finite() && (x * (horizon as f64 + 1.0)).is_finite();
    (fits(a_max) && g > 0.0 && g < 1.0).then_some(a_max)
}

/// How far below the best float Q an action stays a candidate after `k` steps: twice the
/// bound `B_k` of the module docs, doubled for margin, plus underflow quanta (2^-1074 per
/// operation).
#[inline]
pub(super) fn tolerance(a_max: f64, k: usize) -> f64 {
    let (u, kf) = (f64::EPSILON / 2.0, k as f64);
    2.0 * 2.0 * (2.0 * u * a_max * kf * (kf + 1.0) + 4.0 * kf * f64::from_bits(1))
}

/// The filtered solve, or `None` when a reward, `r_abs` or the values do not fit an `f64`,
/// or (with `budget`) when the exact walks exceed it. `values`: compute the exact values at
/// time 0 (else `values` is empty).
pub(super) fn solve(
    mdp: &DetMdp,
    gamma: &Gamma,
    absorbing: &BigRational,
    horizon: u32,
    values: bool,
    budget: bool,
) -> Option<FiniteSolution> {
    let (n, na) = (mdp.n_states, mdp.n_actions);
    let t_max = horizon as usize;
    let g = to_f64(gamma);
    let vals_f: Vec<f64> = mdp.reward_values.iter().map(to_f64).collect();
    let abs_f = to_f64(absorbing);
    if vals_f.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let a_max = coefficient_bound(vals_f.iter().copied(), abs_f, g, t_max)?;
    let nxt = successor_states(mdp);
    let rf: Vec<f64> = mdp.reward.iter().map(|&r| vals_f[r as usize]).collect();
    let succ = successors(mdp);
    let mut ex = Exact::new(mdp, gamma, absorbing, &nxt, t_max, budget);
    let mut trail = Trail::new(mdp, t_max);
    // Level k - 1's floats, the terminal's (k - 1 absorbing steps) last.
    let mut v = vec![0.0f64; n + 1];
    let mut v_new = vec![0.0f64; n + 1];
    let mut masks = vec![0u8; n];
    for k in 1..=t_max {
        let t = t_max - k;
        let tol = tolerance(a_max, k);
        for s in 0..n {
            let base = s * na;
            let mut qs = [0.0f64; 8];
            let mut best = f64::NEG_INFINITY;
            for a in 0..na {
                let x = rf[base + a] + g * v[nxt[base + a] as usize];
                qs[a] = x;
                best = best.max(x);
            }
            let mut cand = 0u8;
            for (a, &x) in qs[..na].iter().enumerate() {
                if x >= best - tol {
                    cand |= 1 << a;
                }
            }
            let mask = if cand.is_power_of_two() {
                cand
            } else {
                ex.decide(&trail, t_max, t, s, cand)?
            };
            masks[s] = mask;
            v_new[s] = qs[mask.trailing_zeros() as usize];
        }
        v_new[n] = abs_f + g * v[n];
        std::mem::swap(&mut v, &mut v_new);
        trail.keys += n * na;
        trail.step(t, &masks, &succ);
    }
    let vals = if values {
        exact_values(&mut ex, &trail, t_max)
    } else {
        Vec::new()
    };
    Some(trail.solution(mdp, vals, (t_max > 0).then_some(masks)))
}

/// `V_0` of every state exactly, along the canonical policy: all states walked forward
/// together (walks that meet stay merged), then the numerators over `D q^(T - t)` built
/// backwards, `N_t = a_r q^(T - t) + p N_(t + 1)`, one multiply-add per walker and step.
fn exact_values(ex: &mut Exact, trail: &Trail, t_max: usize) -> Vec<BigRational> {
    let mdp = ex.mdp;
    let (n, na) = (mdp.n_states, mdp.n_actions);
    let nt = n as u32;
    let (p, q) = (ex.p.clone(), ex.q.clone());
    let nxt = ex.nxt;
    let (den, ints) = ex.scaled().clone();
    let a_abs = ints.last().expect("r_abs is last");
    // Per step: per walker (reward index, slot of the successor among the next step's
    // walkers, or u32::MAX for the terminal).
    let mut steps: Vec<Vec<(u16, u32)>> = Vec::new();
    let mut walkers: Vec<u32> = (0..nt).collect();
    let mut slots = WalkerSlots::new(n);
    for t in 0..t_max {
        if walkers.is_empty() {
            break;
        }
        let policy = &trail.canon[trail.canon_at[t] as usize];
        let mut next_walkers = Vec::new();
        let fate = walkers
            .iter()
            .map(|&s| {
                let i = s as usize * na + policy[s as usize] as usize;
                let j = nxt[i];
                let to = if j == nt {
                    u32::MAX
                } else {
                    slots.of(j as usize, t, &mut next_walkers)
                };
                (mdp.reward[i], to)
            })
            .collect();
        steps.push(fate);
        walkers = next_walkers;
    }
    let mut q_pows = vec![BigInt::one()];
    for k in 1..=t_max {
        let x = &q_pows[k - 1] * &q;
        q_pows.push(x);
    }
    // The terminal entered at step t is worth a_abs S_(T - t - 1) over D q^(T - t - 1),
    // S_L = sum_{j < L} p^j q^(L - j).
    let mut term = vec![BigInt::zero(); t_max + 1];
    if !a_abs.is_zero() {
        let mut s_left = BigInt::zero();
        for l in 1..=t_max {
            s_left = &q_pows[l] + &p * &s_left;
            term[l] = a_abs * &s_left;
        }
    }
    // Walkers alive after the last recorded step are cut at the horizon (numerator 0).
    let mut nums: Vec<BigInt> = vec![BigInt::zero(); walkers.len()];
    for (t, fate) in steps.iter().enumerate().rev() {
        let left = t_max - t;
        nums = fate
            .iter()
            .map(|&(r, to)| {
                let tail = if to == u32::MAX {
                    &term[left - 1]
                } else {
                    &nums[to as usize]
                };
                &ints[r as usize] * &q_pows[left] + &p * tail
            })
            .collect();
    }
    let denom = &den * &q_pows[t_max];
    let dq = &den * &q;
    if steps.is_empty() {
        return vec![BigRational::zero(); n];
    }
    nums.iter().map(|x| lowest_terms(x, &denom, &dq)).collect()
}
