//! A stochastic stationary policy evaluated exactly on a task's MDP: the probability of
//! success, failure and timeout within the step limit, from the exact initial distribution
//! (an absorbing Markov chain unrolled backward over T steps, not sampling).
//!
//! With `m_t(s)` the probability of being in `s` after `t` steps (`m_0` the initial
//! distribution), `m_{t+1}(s') = Σ_{(s,a) -> s'} m_t(s) π(a|s)`; success within `T` steps is
//! `Σ_{t<T} Σ_s m_t(s) π(success actions | s)` (failure alike), timeout `Σ_s m_T(s)`
//! ([`ChainModel`]).
//!
//! **Why `f64`, and what it guarantees.** The policy's probabilities are doubles (softmax
//! outputs), i.e. dyadic rationals, so the exact chain values are dyadic too, but their
//! numerators grow by about 53 bits per step: after T = 180 to 720 steps every state holds a
//! number of 10^4 bits or more, and one step costs a big multiply per pair (measured in
//! `benches/table_bench.rs`: see the README). In `f64` the recursion costs one multiply-add per
//! pair and step, and because every term is non-negative its rounding error has a rigorous
//! a-priori bound ([`ChainOutcome::error_bound`], derived at [`error_bound`]): the chain's
//! exact probabilities under the given doubles lie within that distance of the reported ones
//! ([`crate::solve::Guarantee::Enclosed`]). [`evaluate_exact`] does the same in `BigRational` for tiny
//! chains and tests.
//!
//! # Complexity
//! [`evaluate`]: O(T · n_states · n_actions) time (one multiply-add per pair and step),
//! O(n_states · n_actions) space for the predecessor lists of [`ChainModel`]. Independent
//! blocks of states run all steps in parallel; each state's sum and each chunk's total has a
//! fixed order, so the result does not depend on the blocking or the thread count.
//! [`ChainModel::evaluate_many`] runs several policies side by side in one pass (the same
//! doubles per policy as alone), sharing the structure's loads among them.

use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};
use rayon::prelude::*;

use crate::envs::Action;
use crate::mdp::pairs::Pairs;
use crate::mdp::Transition;

/// Outcome probabilities of a policy within `steps` steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainOutcome {
    /// Probability of success.
    pub success: f64,
    /// Probability of failure.
    pub failure: f64,
    /// Probability that the episode is still running after `steps` steps (truncated).
    pub timeout: f64,
    /// Each exact probability lies within this of the reported one.
    pub error_bound: f64,
    /// The step limit.
    pub steps: u32,
}

/// Why a policy cannot be evaluated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ChainError {
    /// Table lengths disagree.
    #[error("{what} has length {got}, expected {expected}")]
    BadLength {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it should have.
        expected: usize,
    },
    /// A probability is negative or not finite.
    #[error("state {state} action {action}: probability {p} is not a finite number >= 0")]
    BadProbability {
        /// State.
        state: usize,
        /// Action.
        action: usize,
        /// The value.
        p: f64,
    },
    /// A state's probabilities do not sum to 1 (within 1e-9).
    #[error("state {state}: action probabilities sum to {sum}, not 1")]
    NotNormalised {
        /// State.
        state: usize,
        /// Their sum.
        sum: f64,
    },
}

/// Unit roundoff of `f64`.
const U: f64 = f64::EPSILON / 2.0;

/// `gamma_n = n u / (1 - n u)`, Higham's bound on the relative error of an n-term sum.
fn gamma_n(n: usize) -> f64 {
    let nu = n as f64 * U;
    nu / (1.0 - nu)
}

/// The a-priori error bound of [`ChainModel::evaluate`].
///
/// Let `S >= max_s Σ_a π(a|s)` exactly (the computed maximum times `1 + gamma_A` for `A`
/// actions), `d` the largest number of predecessor entries of a state, `G = min(n, CHUNK) +
/// ceil(n / CHUNK) + A + 1` (a chunked sum of products of `A`-term sums), and `E_t = Σ_s |m̂_t(s) - m_t(s)|`
/// the error of the computed mass. Rounding `p0` gives `E_0 <= u`. A pull step is a `d`-term
/// dot product of non-negative terms, so `E_{t+1} <= S E_t + gamma_d S M̂_t`, where the
/// computed mass `M̂_t = Σ_s m̂_t(s) <= B_t := (1 + u) (S (1 + gamma_d))^t`; hence `E_t <=
/// B_t (u + t gamma_d)`. Each step's success (failure) increment is off by at most `S E_t`
/// (propagated) plus `gamma_G S B_t` (its own rounding), and summing the `T` increments adds
/// `gamma_T` of their total; the timeout, a chunked sum of `m̂_T`, is off by `E_T + gamma_G
/// B_T`. With `B_t <= B_T` every output is within
/// `B_T [S (T + 1)(u + T gamma_d) + (gamma_G + 2 gamma_T)(S T + 1)]`, evaluated with a 1 % margin
/// (far more than the rounding of the bound itself).
pub fn error_bound(
    steps: u32,
    n_actions: usize,
    max_in: usize,
    max_row_sum: f64,
    n_states: usize,
) -> f64 {
    let s = max_row_sum.max(1.0) * (1.0 + gamma_n(n_actions));
    let gd = gamma_n(max_in.max(1));
    let gg = gamma_n(n_states.min(CHUNK) + n_states.div_ceil(CHUNK) + n_actions + 1);
    let gt = gamma_n(steps.max(1) as usize);
    let t = steps as f64;
    let b = (1.0 + U) * (s * (1.0 + gd)).powf(t);
    b * (s * (t + 1.0) * (U + t * gd) + (gg + 2.0 * gt) * (s * t + 1.0)) * 1.01
}

/// `next` holds one transition per (state, action) of `n` states.
fn check_next(next: &[Transition], n_actions: usize, n: usize) -> Result<(), ChainError> {
    if next.len() != n * n_actions {
        return Err(ChainError::BadLength {
            what: "next",
            got: next.len(),
            expected: n * n_actions,
        });
    }
    Ok(())
}

fn check(
    next: &[Transition],
    n_actions: usize,
    initial: &[BigRational],
    policy: &[f64],
) -> Result<f64, ChainError> {
    let n = initial.len();
    check_next(next, n_actions, n)?;
    check_policy(n, n_actions, policy)
}

/// Checks that `policy` holds a probability distribution per state; returns the largest row
/// sum as computed.
fn check_policy(n: usize, n_actions: usize, policy: &[f64]) -> Result<f64, ChainError> {
    if policy.len() != n * n_actions {
        return Err(ChainError::BadLength {
            what: "policy",
            got: policy.len(),
            expected: n * n_actions,
        });
    }
    let mut max_sum = 0.0f64;
    for s in 0..n {
        let row = &policy[s * n_actions..(s + 1) * n_actions];
        let mut sum = 0.0;
        for (a, &p) in row.iter().enumerate() {
            if !(p.is_finite() && p >= 0.0) {
                return Err(ChainError::BadProbability {
                    state: s,
                    action: a,
                    p,
                });
            }
            sum += p;
        }
        if (sum - 1.0).abs() > 1e-9 {
            return Err(ChainError::NotNormalised { state: s, sum });
        }
        max_sum = max_sum.max(sum);
    }
    Ok(max_sum)
}

/// Success, failure and timeout probabilities of `policy` within `steps` steps.
///
/// `next[s * n_actions + a]` is the transition of pair `(s, a)`, `initial[s]` the exact
/// initial probability of `s`, `policy[s * n_actions + a] = π(a|s)` (each row summing to 1
/// within 1e-9; the doubles are taken as given, not renormalised). For many policies on one
/// chain, build the [`ChainModel`] once.
///
/// # Errors
/// [`ChainError`] for inconsistent lengths or a row that is not a probability distribution.
pub fn evaluate(
    next: &[Transition],
    n_actions: usize,
    initial: &[BigRational],
    policy: &[f64],
    steps: u32,
) -> Result<ChainOutcome, ChainError> {
    ChainModel::new(next, n_actions, initial)?.evaluate(policy, steps)
}

/// States summed per chunk, then chunks in order: the sums are deterministic for any
/// thread count, and their rounding grows with `CHUNK + n / CHUNK`, not with `n`.
const CHUNK: usize = 1024;

/// A chain's structure, for evaluating many policies on it: the predecessors of every state
/// (pull form, so each state's new mass is a fixed sequential sum) and the initial
/// distribution, cut into independent blocks.
///
/// **Forward, not backward.** [`ChainModel::evaluate`] pushes the initial mass forward:
/// `m_0 = p0`, `m_{t+1}(s') = Σ_{(s,a) -> s'} m_t(s) π(a|s)`; success (failure) within `T`
/// steps is `Σ_{t<T} Σ_s m_t(s) π(success actions | s)`, timeout `Σ_s m_T(s)`. One scalar per
/// state and step instead of the three values per state of the backward recursion, for the
/// same exact answer.
///
/// **Blocks.** The sums of a step run over fixed chunks of [`CHUNK`] consecutive states. Chunks
/// joined by a transition are in one block (union-find), so no mass crosses between blocks:
/// each block runs all `T` steps on its own (in cache, in parallel with the others), keeping
/// each chunk's partial sums per step, and those are added up chunk by chunk in order after.
/// Every operation and its order is the one the plain step-by-step pass over all states
/// performs, so the doubles are the same for any blocking and thread count.
#[derive(Clone, Debug)]
pub struct ChainModel {
    n_actions: usize,
    n_states: usize,
    n_chunks: usize,
    blocks: Vec<Block>,
    /// The largest number of predecessor entries of a state.
    max_in: usize,
}

/// Chunks closed under the transitions, with their states numbered locally (the chunks'
/// states in chunk order).
#[derive(Clone, Debug)]
struct Block {
    /// The chunks, increasing.
    chunks: Vec<u32>,
    /// Global id of each local state.
    states: Vec<u32>,
    /// `pred_start[s'] .. pred_start[s' + 1]` index `pred_pair` / `pred_src`.
    pred_start: Vec<u32>,
    /// The pair `(s, a)` (global id `s * n_actions + a`) of each predecessor entry.
    pred_pair: Vec<u32>,
    /// Its state `s`, local.
    pred_src: Vec<u32>,
    /// The actions of each local state that end the episode: global pair id, and 0 for
    /// success, 1 for failure.
    ends: Vec<(u32, u8)>,
    /// `ends_start[s] .. ends_start[s + 1]` index `ends`.
    ends_start: Vec<u32>,
    /// Initial probability of every local state, rounded to nearest.
    initial: Vec<f64>,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

impl ChainModel {
    /// The model of the chain with transitions `next` (row-major, `n_actions` per state) and
    /// exact initial probabilities `initial`.
    ///
    /// # Errors
    /// [`ChainError::BadLength`] when `next` is not `initial.len() * n_actions` long.
    pub fn new(
        next: &[Transition],
        n_actions: usize,
        initial: &[BigRational],
    ) -> Result<ChainModel, ChainError> {
        let n = initial.len();
        check_next(next, n_actions, n)?;
        let n_chunks = n.div_ceil(CHUNK);
        let mut parent: Vec<u32> = (0..n_chunks as u32).collect();
        for (k, t) in next.iter().enumerate() {
            if let Transition::State(j) = *t {
                let (a, b) = (
                    find(&mut parent, (k / n_actions / CHUNK) as u32),
                    find(&mut parent, j / CHUNK as u32),
                );
                parent[a.max(b) as usize] = a.min(b);
            }
        }
        // Blocks in order of their first chunk; local ids in chunk order.
        let mut block_of = vec![u32::MAX; n_chunks];
        let mut members: Vec<Vec<u32>> = Vec::new();
        for c in 0..n_chunks as u32 {
            let r = find(&mut parent, c) as usize;
            if block_of[r] == u32::MAX {
                block_of[r] = members.len() as u32;
                members.push(Vec::new());
            }
            members[block_of[r] as usize].push(c);
        }
        let mut local = vec![0u32; n];
        let mut in_count = vec![0u32; n];
        for t in next {
            if let Transition::State(j) = *t {
                in_count[j as usize] += 1;
            }
        }
        let max_in = in_count.iter().copied().max().unwrap_or(0) as usize;
        let blocks = members
            .into_iter()
            .map(|chunks| {
                let states: Vec<u32> = chunks
                    .iter()
                    .flat_map(|&c| c as usize * CHUNK..((c as usize + 1) * CHUNK).min(n))
                    .map(|g| g as u32)
                    .collect();
                for (l, &g) in states.iter().enumerate() {
                    local[g as usize] = l as u32;
                }
                let mut pred_start = vec![0u32; states.len() + 1];
                for (l, &g) in states.iter().enumerate() {
                    pred_start[l + 1] = pred_start[l] + in_count[g as usize];
                }
                let mut fill = pred_start.clone();
                let total = pred_start[states.len()] as usize;
                let (mut pred_pair, mut pred_src) = (vec![0u32; total], vec![0u32; total]);
                let (mut ends, mut ends_start) = (Vec::new(), vec![0u32]);
                // Sources in increasing global order: each state's entries in pair order.
                for &g in &states {
                    for a in 0..n_actions {
                        let k = g as usize * n_actions + a;
                        match next[k] {
                            Transition::State(j) => {
                                let e = &mut fill[local[j as usize] as usize];
                                pred_pair[*e as usize] = k as u32;
                                pred_src[*e as usize] = local[g as usize];
                                *e += 1;
                            }
                            Transition::Success => ends.push((k as u32, 0)),
                            Transition::Failure => ends.push((k as u32, 1)),
                        }
                    }
                    ends_start.push(ends.len() as u32);
                }
                Block {
                    initial: states
                        .iter()
                        .map(|&g| initial[g as usize].to_f64().unwrap_or(f64::NAN))
                        .collect(),
                    chunks,
                    states,
                    pred_start,
                    pred_pair,
                    pred_src,
                    ends,
                    ends_start,
                }
            })
            .collect();
        Ok(ChainModel {
            n_actions,
            n_states: n,
            n_chunks,
            blocks,
            max_in,
        })
    }

    /// [`evaluate`] of `policy` on this chain.
    ///
    /// # Errors
    /// As [`evaluate`].
    pub fn evaluate(&self, policy: &[f64], steps: u32) -> Result<ChainOutcome, ChainError> {
        let max_sum = check_policy(self.n_states, self.n_actions, policy)?;
        let [out] = self.run_lanes::<1>([policy], [max_sum], steps);
        Ok(out)
    }

    /// [`ChainModel::evaluate`] of every policy of `policies`, each with exactly the doubles
    /// it gets alone: the policies run [`LANES`] at a time through one pass over the chain
    /// (the same operations in the same order per policy, side by side), which shares the
    /// predecessor lists' loads and lets the lanes' arithmetic run as vector instructions.
    ///
    /// # Errors
    /// As [`evaluate`], for the first policy that fails its check.
    pub fn evaluate_many(
        &self,
        policies: &[&[f64]],
        steps: u32,
    ) -> Result<Vec<ChainOutcome>, ChainError> {
        let sums: Vec<f64> = policies
            .iter()
            .map(|p| check_policy(self.n_states, self.n_actions, p))
            .collect::<Result<_, _>>()?;
        let mut out = Vec::with_capacity(policies.len());
        for (ps, ms) in policies.chunks(LANES).zip(sums.chunks(LANES)) {
            // A short last group repeats its last policy; the copies are dropped.
            let lane = |j: usize| j.min(ps.len() - 1);
            let got = self.run_lanes::<LANES>(
                std::array::from_fn(|j| ps[lane(j)]),
                std::array::from_fn(|j| ms[lane(j)]),
                steps,
            );
            out.extend_from_slice(&got[..ps.len()]);
        }
        Ok(out)
    }

    /// The `L` (checked) policies through one pass: per block, then the chunk sums in order.
    fn run_lanes<const L: usize>(
        &self,
        policies: [&[f64]; L],
        max_sums: [f64; L],
        steps: u32,
    ) -> [ChainOutcome; L] {
        let na = self.n_actions;
        // Per block: per step and chunk the [success, failure] increments, and per chunk the
        // final mass, each per lane.
        let parts: Vec<(Vec<[[f64; L]; 2]>, Vec<[f64; L]>)> = self
            .blocks
            .par_iter()
            .map(|b| b.run(policies, steps))
            .collect();
        let mut per_chunk: Vec<(usize, usize)> = vec![(0, 0); self.n_chunks];
        for (bi, b) in self.blocks.iter().enumerate() {
            for (i, &c) in b.chunks.iter().enumerate() {
                per_chunk[c as usize] = (bi, i);
            }
        }
        let (mut success, mut failure) = ([0.0f64; L], [0.0f64; L]);
        for t in 0..steps as usize {
            let (mut s_inc, mut f_inc) = ([0.0f64; L], [0.0f64; L]);
            for &(bi, i) in &per_chunk {
                let p = &parts[bi].0[t * self.blocks[bi].chunks.len() + i];
                for j in 0..L {
                    s_inc[j] += p[0][j];
                    f_inc[j] += p[1][j];
                }
            }
            for j in 0..L {
                success[j] += s_inc[j];
                failure[j] += f_inc[j];
            }
        }
        let mut timeout = [0.0f64; L];
        for &(bi, i) in &per_chunk {
            for (x, m) in timeout.iter_mut().zip(&parts[bi].1[i]) {
                *x += m;
            }
        }
        // Rounding can put a sum a few ulps outside [0, 1]; the exact probability is inside, so
        // clamping only brings the estimate closer to it (the bound still holds).
        std::array::from_fn(|j| ChainOutcome {
            success: success[j].clamp(0.0, 1.0),
            failure: failure[j].clamp(0.0, 1.0),
            timeout: timeout[j].clamp(0.0, 1.0),
            error_bound: error_bound(steps, na, self.max_in, max_sums[j], self.n_states),
            steps,
        })
    }
}

/// Policies evaluated side by side by [`ChainModel::evaluate_many`].
pub const LANES: usize = 4;

impl Block {
    /// All `steps` steps of this block for `L` policies side by side: per step and chunk
    /// (chunk-major within a step) the [success, failure] increments, and per chunk the mass
    /// left at the end, per lane.
    ///
    /// The increments skip the states without an ending action, whose terms are exactly +0
    /// (as are those of states without mass, which the plain pass skips instead): every mass
    /// and sum is +0 or positive, so adding +0 never changes a sum, and the doubles are those
    /// of the plain pass.
    fn run<const L: usize>(
        &self,
        policies: [&[f64]; L],
        steps: u32,
    ) -> (Vec<[[f64; L]; 2]>, Vec<[f64; L]>) {
        let n = self.states.len();
        // Per chunk, the states with an ending action: the probability of stepping into
        // success and into failure (actions in order), per lane.
        let mut ends: Vec<(u32, [[f64; L]; 2])> = Vec::new();
        let mut ends_chunk = vec![0u32];
        for l in 0..n {
            let range = self.ends_start[l] as usize..self.ends_start[l + 1] as usize;
            if !range.is_empty() {
                let mut e = [[0.0f64; L]; 2];
                for &(k, kind) in &self.ends[range] {
                    for j in 0..L {
                        e[kind as usize][j] += policies[j][k as usize];
                    }
                }
                ends.push((l as u32, e));
            }
            if (l + 1) % CHUNK == 0 || l + 1 == n {
                ends_chunk.push(ends.len() as u32);
            }
        }
        // Each predecessor entry's weight per lane, in entry order beside `pred_src`.
        let weights: Vec<[f64; L]> = self
            .pred_pair
            .iter()
            .map(|&k| std::array::from_fn(|j| policies[j][k as usize]))
            .collect();
        let mut mass: Vec<[f64; L]> = self.initial.iter().map(|&x| [x; L]).collect();
        let mut new = vec![[0.0f64; L]; n];
        let chunks = self.chunks.len();
        let mut incs: Vec<[[f64; L]; 2]> = Vec::with_capacity(steps as usize * chunks);
        for _ in 0..steps {
            for range in ends_chunk.windows(2) {
                let mut acc = [[0.0f64; L]; 2];
                for (l, e) in &ends[range[0] as usize..range[1] as usize] {
                    let m = &mass[*l as usize];
                    for j in 0..L {
                        acc[0][j] += m[j] * e[0][j];
                        acc[1][j] += m[j] * e[1][j];
                    }
                }
                incs.push(acc);
            }
            for (out, range) in new.iter_mut().zip(self.pred_start.windows(2)) {
                let r = range[0] as usize..range[1] as usize;
                let mut acc = [0.0f64; L];
                for (&src, w) in self.pred_src[r.clone()].iter().zip(&weights[r]) {
                    let m = &mass[src as usize];
                    for j in 0..L {
                        acc[j] += m[j] * w[j];
                    }
                }
                *out = acc;
            }
            std::mem::swap(&mut mass, &mut new);
        }
        let left = mass
            .chunks(CHUNK)
            .map(|part| {
                let mut acc = [0.0f64; L];
                for m in part {
                    for j in 0..L {
                        acc[j] += m[j];
                    }
                }
                acc
            })
            .collect();
        (incs, left)
    }
}

/// [`evaluate`] on a task's real states and pairs (`policy` indexed by pair id), within the
/// task's step limit.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_pairs(pairs: &Pairs, policy: &[f64]) -> Result<ChainOutcome, ChainError> {
    evaluate(
        &pairs.next,
        Action::COUNT,
        &pairs.initial_p,
        policy,
        pairs.spec().max_steps(),
    )
}

/// [`evaluate`] in exact rational arithmetic (the doubles of `policy` taken exactly):
/// `(success, failure, timeout)`. Cost grows with the numbers' size (about 53 bits per step),
/// so this is for tiny chains and tests.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_exact(
    next: &[Transition],
    n_actions: usize,
    initial: &[BigRational],
    policy: &[f64],
    steps: u32,
) -> Result<[BigRational; 3], ChainError> {
    check(next, n_actions, initial, policy)?;
    let n = initial.len();
    let pi: Vec<BigRational> = policy
        .iter()
        .map(|&p| BigRational::from_float(p).unwrap_or_default())
        .collect();
    let zero = BigRational::zero();
    let one = BigRational::from_integer(1.into());
    let mut cur: Vec<[BigRational; 3]> = vec![[zero.clone(), zero.clone(), one]; n];
    for _ in 0..steps {
        let new: Vec<[BigRational; 3]> = (0..n)
            .into_par_iter()
            .map(|s| {
                let mut acc = [zero.clone(), zero.clone(), zero.clone()];
                for a in 0..n_actions {
                    let k = s * n_actions + a;
                    if pi[k].is_zero() {
                        continue;
                    }
                    match next[k] {
                        Transition::State(t) => {
                            for (x, v) in acc.iter_mut().zip(&cur[t as usize]) {
                                *x += &pi[k] * v;
                            }
                        }
                        Transition::Success => acc[0] += &pi[k],
                        Transition::Failure => acc[1] += &pi[k],
                    }
                }
                acc
            })
            .collect();
        cur = new;
    }
    let mut total = [zero.clone(), zero.clone(), zero];
    for (s, p0) in initial.iter().enumerate() {
        if !p0.is_zero() {
            for k in 0..3 {
                total[k] += p0 * &cur[s][k];
            }
        }
    }
    Ok(total)
}
