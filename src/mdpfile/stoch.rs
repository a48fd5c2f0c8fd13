//! A stochastic file's rows, exactly, at the run's gamma ([`crate::solve::stochastic`]).
//!
//! - **Expert.** By default the env-optimal policy: the actions optimal for the success
//!   reward (1 on a success step, 0 otherwise) discounted at the run's gamma, where success
//!   has positive probability (exact, certified). In a deterministic MDP that is the shortest
//!   paths, the expert of `verify`. It is fixed data, like demonstrations: the learner's
//!   rewards change with the row, not the expert. A file's `expert` replaces it.
//! - **Success.** The least and greatest success probability over the policies that take only
//!   optimal actions, and the canonical (lowest-index) optimal policy's outcome mix, weighted
//!   by the exact initial distribution.
//! - **Witness.** At the first initial state (file order) where the canonical policy's
//!   success probability is below 1: its most probable failing trajectory (ending in a
//!   failure step, or entering states it never leaves and never terminates from: `loop`),
//!   with the trajectory's exact probability; the returns are the expected returns of the
//!   canonical policy and of the expert from that state, exactly.
//! - **Thresholds in gamma**: exactly, by [`super::stoch_gamma`] (rows with the same rewards
//!   share one sweep); a component too large for the sweep says so in `thresholds_skipped`.
//!   DAC's windows are not computed for stochastic MDPs.
//!
//! # Complexity
//! Per row, a few exact policy-iteration rounds and reachability solves (see
//! [`crate::solve::sparse_exact`]); rows in parallel.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use num_rational::BigRational;
use num_traits::{One, Zero};
use rayon::prelude::*;

use super::rows::{jobs, leak_name};
use super::stoch_gamma::{picture, Picture};
use super::{Expert, FileMdp, Target};
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rational::{format, to_f64};
use crate::solve::stochastic::{self, StochMdp};
use crate::solve::{Guarantee, Next, TerminalKind, TerminalValues};
use crate::verify::{
    absorbing_reward, row_rewards, Discriminator, Evaluation, ExpertMode, Mix, Options, Row,
    Witness,
};

fn next_of(t: Target) -> Next {
    match t {
        Target::State(j) => Next::State(j),
        Target::Success => Next::Terminal(TerminalKind::Success),
        Target::Failure => Next::Terminal(TerminalKind::Failure),
    }
}

/// The file as a solver input with reward index 1 on `paid` pairs, 0 elsewhere.
pub fn stoch_mdp(m: &FileMdp, paid: impl Fn(usize, usize) -> bool) -> StochMdp {
    let one = BigRational::one();
    let mut out = vec![0u32];
    let mut outcomes = Vec::new();
    let mut reward = Vec::with_capacity(m.n_pairs());
    for s in 0..m.n_states() {
        for a in 0..m.n_actions(s) {
            for (t, p) in m.outcomes_of(m.step(s, a), &one) {
                outcomes.push((next_of(t), p.clone()));
            }
            out.push(outcomes.len() as u32);
            reward.push(paid(s, a) as u16);
        }
    }
    StochMdp {
        start: m.start.clone(),
        out,
        outcomes,
        reward,
        reward_values: vec![BigRational::zero(), BigRational::zero()],
    }
}

fn first_policy(mask: &[u8]) -> Vec<usize> {
    mask.iter()
        .map(|&x| {
            if x == 0 {
                0
            } else {
                x.trailing_zeros() as usize
            }
        })
        .collect()
}

/// The expert's action sets per state under `mode`, checked to reach success with positive
/// probability from every initial state.
///
/// # Errors
/// An initial state from which the expert never succeeds.
pub fn expert_masks(m: &FileMdp, mode: ExpertMode, gamma: &BigRational) -> Result<Vec<u8>> {
    let sm = stoch_mdp(m, |_, _| false);
    let full = match super::det::given_masks(m) {
        Some(full) => full,
        None => {
            let term = TerminalValues {
                values: [gamma.recip(), BigRational::zero(), BigRational::zero()],
            };
            let sol = stochastic::solve(&sm, gamma, &term).map_err(Error::Other)?;
            (0..m.n_states())
                .map(|s| {
                    if sol.values[s].is_zero() {
                        0
                    } else {
                        sol.optimal[s]
                    }
                })
                .collect()
        }
    };
    let first = super::det::first_actions(&full);
    let [success, _] = stochastic::absorption(&sm, &first_policy(&first)).map_err(Error::Other)?;
    for (s0, _) in &m.initial {
        if success[*s0 as usize].is_zero() {
            return Err(Error::Usage(match m.expert {
                Expert::Default => format!("field `initial`: success is unreachable from initial state {s0}: drop it from `initial`, or make success reachable from it"),
                _ => format!("field `expert`: the expert never reaches success from initial state {s0}: give it actions that lead to success with positive probability"),
            }));
        }
    }
    Ok(match mode {
        ExpertMode::All => full,
        ExpertMode::First => first,
    })
}

fn visited(m: &FileMdp, sm: &StochMdp, expert: &[u8]) -> Vec<bool> {
    let mut seen = vec![false; m.n_states()];
    let mut stack: Vec<usize> = Vec::new();
    for (s, _) in &m.initial {
        if !seen[*s as usize] {
            seen[*s as usize] = true;
            stack.push(*s as usize);
        }
    }
    while let Some(s) = stack.pop() {
        for a in (0..m.n_actions(s)).filter(|a| expert[s] >> a & 1 == 1) {
            for (t, _) in sm.outcomes(sm.start[s] as usize + a) {
                if let Next::State(j) = t {
                    if !seen[*j as usize] {
                        seen[*j as usize] = true;
                        stack.push(*j as usize);
                    }
                }
            }
        }
    }
    seen
}

/// The expert's action sets of the run (under `--expert`) and the file as a solver input with
/// reward index 1 on the pairs the discriminator scores as the expert's: its actions in every
/// state (action oracle), or in the states its trajectories reach (occupancy; the equilibrium's
/// D = 1/2 region).
///
/// # Errors
/// A bad expert (see [`expert_masks`]).
pub(crate) fn support(m: &FileMdp, opts: &Options) -> Result<(Vec<u8>, StochMdp)> {
    let expert = expert_masks(m, opts.expert, opts.gamma.get())?;
    let plain = stoch_mdp(m, |_, _| false);
    let paid = match opts.discriminator {
        Discriminator::Occupancy | Discriminator::Equilibrium => visited(m, &plain, &expert),
        Discriminator::Action => vec![true; m.n_states()],
    };
    let base = stoch_mdp(m, |s, a| paid[s] && expert[s] >> a & 1 == 1);
    Ok((expert, base))
}

/// The rows of a stochastic file under `opts` (infinite horizon).
///
/// # Errors
/// A bad expert, a reward without an oracle, or a solver failure.
pub fn rows(opts: &Options, m: &FileMdp, progress: &(impl Fn(&str) + Sync)) -> Result<Vec<Row>> {
    let name = leak_name(&m.name);
    let gamma = opts.gamma.get().clone();
    let (expert, base) = support(m, opts)?;
    let initial_states = m.initial_states.unwrap_or(m.initial.len());
    let jobs = jobs(opts);
    let keys = super::rows::picture_keys(opts, &jobs);
    let pictures: Vec<Picture> = keys
        .par_iter()
        .map(|(other, expert, absorbing)| {
            let mut sm = base.clone();
            sm.reward_values = vec![other.clone(), expert.clone()];
            picture(m, &sm, absorbing)
        })
        .collect();
    jobs.par_iter()
        .map(|&reward| {
            progress(&format!("{name}: {}", reward.name()));
            let (pair, g) = row_rewards(reward, opts)?;
            let absorbing = absorbing_reward(reward, &pair, opts);
            let mut sm = base.clone();
            sm.reward_values = vec![pair.other.clone(), pair.expert.clone()];
            let term = if absorbing.is_zero() {
                TerminalValues::zero()
            } else {
                TerminalValues::absorbing(&gamma, &absorbing)
            };
            let eval = evaluate(m, &sm, &gamma, &term, &expert, g).map_err(Error::Other)?;
            let key = (pair.other.clone(), pair.expert.clone(), absorbing.clone());
            let i = keys.iter().position(|k| *k == key).expect("every row's rewards have a picture");
            let (picture, thresholds_skipped) = match &pictures[i] {
                Ok(p) => {
                    let at = p.step.value_at(&gamma);
                    if at.min != eval.success_min || at.max != eval.success_max {
                        return Err(Error::Other(format!(
                            "{name} / {}: the sweep in gamma and the certified solver disagree at gamma = {} (a bug)",
                            reward.name(),
                            format(&gamma)
                        )));
                    }
                    (Some(p.clone()), None)
                }
                Err(e) if e.contains("a bug") => return Err(Error::Other(e.clone())),
                Err(e) => (None, Some(e.clone())),
            };
            Ok(Row {
                equilibrium: None,
                env: EnvKind::ALL[0],
                reward,
                initial_states,
                states: m.n_states(),
                eval,
                absorbing: reward.absorbing().then_some(absorbing),
                picture,
                dac: None,
                guarantee_tag: None,
                thresholds_skipped,
                env_name: Some(name),
            })
        })
        .collect()
}

/// One row at gamma: the optimum, its success range, the canonical mix and the witness.
pub(crate) fn evaluate(
    m: &FileMdp,
    sm: &StochMdp,
    gamma: &BigRational,
    term: &TerminalValues,
    expert: &[u8],
    guarantee: Guarantee,
) -> std::result::Result<Evaluation, String> {
    let sol = stochastic::solve(sm, gamma, term)?;
    let canonical: Vec<u8> = sol
        .optimal
        .iter()
        .map(|&x| 1 << x.trailing_zeros())
        .collect();
    let policy = first_policy(&canonical);
    let [succ, fail] = stochastic::absorption(sm, &policy)?;
    let smin = stochastic::success_extreme(sm, &sol.optimal, false)?;
    let smax = stochastic::success_extreme(sm, &sol.optimal, true)?;
    let mut mix = Mix::default();
    let (mut success_min, mut success_max, mut value) = (
        BigRational::zero(),
        BigRational::zero(),
        BigRational::zero(),
    );
    let mut witness = None;
    for (s, p) in &m.initial {
        let s = *s as usize;
        success_min += p * &smin[s];
        success_max += p * &smax[s];
        value += p * &sol.values[s];
        mix.success += p * &succ[s];
        mix.failure += p * &fail[s];
        mix.looping += p * (BigRational::one() - &succ[s] - &fail[s]);
        if witness.is_none() && !succ[s].is_one() {
            let e = first_policy(expert);
            let ev = stochastic::evaluate(sm, gamma, term, &e)?;
            witness = Some(make_witness(
                m,
                sm,
                &policy,
                &e,
                s,
                p,
                &succ,
                &fail,
                &sol.values[s],
                &ev[s],
                guarantee,
            ));
        }
    }
    Ok(Evaluation {
        success_min,
        success_max,
        mix,
        guarantee,
        witness,
        value,
    })
}

/// A path found by [`most_probable`]: states, actions, exact probability, how it ends.
struct Path {
    states: Vec<usize>,
    actions: Vec<u8>,
    probability: BigRational,
    end: &'static str,
    cycle_start: Option<usize>,
}

#[derive(PartialEq)]
struct Node(f64, usize);
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    // A min-heap on -log(probability), ties by state.
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// The most probable path of `policy` from `s0` to a `kind` step, or into a state of `stop`
/// (Dijkstra on -log p; the probability is the exact product along it).
fn most_probable(
    sm: &StochMdp,
    policy: &[usize],
    s0: usize,
    kind: TerminalKind,
    stop: impl Fn(usize) -> bool,
) -> Option<Path> {
    let n = sm.n_states();
    let goal = n;
    let mut dist = vec![f64::INFINITY; n + 1];
    let mut prev: Vec<Option<(usize, BigRational)>> = vec![None; n + 1];
    let mut heap = BinaryHeap::new();
    dist[s0] = 0.0;
    heap.push(Node(0.0, s0));
    let mut last = None;
    while let Some(Node(d, u)) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        if u == goal || stop(u) {
            last = Some(u);
            break;
        }
        for (t, p) in sm.outcomes(sm.start[u] as usize + policy[u]) {
            let v = match t {
                Next::State(j) => *j as usize,
                Next::Terminal(k) if *k == kind => goal,
                _ => continue,
            };
            let nd = d - to_f64(p).ln();
            if nd < dist[v] {
                dist[v] = nd;
                prev[v] = Some((u, p.clone()));
                heap.push(Node(nd, v));
            }
        }
    }
    let last = last?;
    let mut states = Vec::new();
    let mut probability = BigRational::one();
    let mut at = last;
    while let Some((u, p)) = &prev[at] {
        probability *= p;
        at = *u;
        states.push(at);
    }
    states.reverse();
    if last == goal {
        let actions = states.iter().map(|&s| policy[s] as u8).collect();
        return Some(Path {
            states,
            actions,
            probability,
            end: kind.name(),
            cycle_start: None,
        });
    }
    // Never terminating from `last`: follow its most probable outcome until a state repeats,
    // the cycle the policy keeps to.
    let mut at = last;
    let cycle_start = loop {
        if let Some(i) = states.iter().position(|&x| x == at) {
            break i;
        }
        states.push(at);
        let (t, p) = sm
            .outcomes(sm.start[at] as usize + policy[at])
            .iter()
            .fold(None::<&(Next, BigRational)>, |best, o| match best {
                Some(b) if b.1 >= o.1 => Some(b),
                _ => Some(o),
            })
            .expect("a pair has an outcome");
        probability *= p;
        match t {
            Next::State(j) => at = *j as usize,
            Next::Terminal(_) => unreachable!("a state that never terminates"),
        }
    };
    let actions = states.iter().map(|&s| policy[s] as u8).collect();
    Some(Path {
        states,
        actions,
        probability,
        end: "loop",
        cycle_start: Some(cycle_start),
    })
}

#[allow(clippy::too_many_arguments)]
fn make_witness(
    m: &FileMdp,
    sm: &StochMdp,
    policy: &[usize],
    expert: &[usize],
    s: usize,
    p: &BigRational,
    succ: &[BigRational],
    fail: &[BigRational],
    value: &BigRational,
    expert_value: &BigRational,
    guarantee: Guarantee,
) -> Witness {
    // Never terminating from there: the canonical policy loops with probability 1.
    let stuck = |u: usize| succ[u].is_zero() && fail[u].is_zero();
    let path = most_probable(sm, policy, s, TerminalKind::Failure, stuck)
        .expect("a start that does not surely succeed fails or loops with positive probability");
    let ex = most_probable(sm, expert, s, TerminalKind::Success, |_| false);
    let exact = guarantee == Guarantee::Exact;
    let names = |a: &[u8]| a.iter().map(|&x| m.action_name(x as usize)).collect();
    Witness {
        component: 0,
        initial_state: m.label(s),
        probability: format(p),
        actions: names(&path.actions),
        cycle_start: path.cycle_start,
        end: path.end.to_string(),
        witness_return: to_f64(value),
        witness_return_exact: exact.then(|| format(value)),
        expert_actions: ex.as_ref().map_or_else(Vec::new, |e| names(&e.actions)),
        expert_return: to_f64(expert_value),
        expert_return_exact: exact.then(|| format(expert_value)),
        trajectory_probability: Some(format(&path.probability)),
        states: Some(path.states.iter().map(|&u| m.label(u)).collect()),
    }
}
