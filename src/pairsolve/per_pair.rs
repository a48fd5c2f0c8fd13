//! Certified optimal behaviour under per-pair rewards (a user's table, a learned `D`).
//!
//! The merged components of [`crate::mdp`] share one transition structure among
//! colour-equivalent layouts, but per-pair rewards of real observations may differ between
//! those layouts. So each raw layout ([`LayoutStates`]) is solved as its component's
//! transitions with its own rewards (those of the real pairs its component states map to);
//! layouts whose rewards coincide (always, for a colour-blind reward such as the oracle's)
//! share one solve. Component states a layout cannot reach get an arbitrary reward (the first
//! value): they cannot influence the values, the optimal actions or the outcomes of the states
//! the layout can reach.
//!
//! The result is what `verify` reports for a row (success over all optimal policies, the
//! canonical optimal policy's outcome mix, a witness), with the same solver
//! ([`crate::solve::solve`], [`crate::solve::outcomes`]).
//!
//! The problems of one component are solved in groups over one shared copy of its transitions
//! ([`component`]): the float policy iteration of [`crate::solve::solve`], then
//! [`crate::solve::bounded_cert`], an `f64` certificate with a rigorous a-posteriori error bound that
//! proves "one optimal action per state, every other action strictly worse" without exact
//! arithmetic (the usual case under a learned `D`, whose rewards are distinct doubles). A
//! problem it cannot prove (ties, near-ties: e.g. every layout of an untrained `D`) goes to
//! the exact path ([`crate::solve::solve`] with exact evaluation and certificate), so the optimal sets,
//! the canonical policy and every reported number are the exact ones either way. [`evaluate`]
//! also needs the exact values: one exact evaluation ([`crate::solve::exact_eval`]) of each
//! certified policy.
//!
//! # Complexity
//! Per distinct (component, reward vector): k float rounds of O(n_states n_actions) plus one
//! O(n_states n_actions) bounded certificate, no big numbers ([`evaluate`]: plus one exact
//! evaluation); the exact solve only where the bound cannot decide. Groups run in parallel.
//! Plus O(Σ_layouts |component pairs|) hashing to find the distinct problems, and one exact
//! addition per initial state and reported sum (mostly one big-integer comparison and one
//! small in-place addition, [`tally`]).

use std::sync::Arc;

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use crate::solve::{outcomes, DetMdp, Method, Next, Outcome, TerminalKind, TerminalValues};

mod component;
mod finite;
mod tally;
use crate::mdp::pairs::{FibMap, LayoutStates, Pairs};
use crate::mdp::Transition;
use crate::rational::Gamma;
use crate::rewards::table::PairRewards;
pub use finite::{evaluate_finite, evaluate_finite_by_layout, FiniteEvaluation};
use tally::ExactSum;
pub use tally::Tally;

/// Probabilities of the four ways an episode can go, exact.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct OutcomeMix {
    /// Ends with the env's reward.
    pub success: BigRational,
    /// Ends without it.
    pub failure: BigRational,
    /// Never ends.
    pub looping: BigRational,
    /// Cut by the step limit (finite horizons only; 0 here).
    pub timeout: BigRational,
}

/// A trajectory of the canonical optimal policy that does not succeed, with the returns that
/// make it optimal.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairWitness {
    /// The trajectory.
    pub path: PairPath,
    /// The witness's discounted return under the rewards, exactly.
    pub witness_return: BigRational,
    /// The expert's actions (lowest-index shortest-path action) from the same state.
    pub expert_actions: Vec<u8>,
    /// The expert's discounted return under the rewards, exactly.
    pub expert_return: BigRational,
}

/// The optimum under per-pair rewards, at one discount factor, infinite horizon.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairEvaluation {
    /// Initial-probability-weighted success of the worst optimal policy.
    pub success_min: BigRational,
    /// ... of the best optimal policy.
    pub success_max: BigRational,
    /// Outcome mix of the canonical optimal policy (lowest-index optimal action).
    pub mix: OutcomeMix,
    /// The first initial state (layouts in order) whose canonical policy does not succeed.
    pub witness: Option<PairWitness>,
    /// How many distinct (component, rewards) problems were solved.
    pub solves: usize,
    /// The optimal value of the start, weighted by the initial distribution, exactly.
    pub value: BigRational,
}

/// Why [`evaluate`] could not run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PairSolveError {
    /// The rewards do not cover the task's pairs.
    #[error("{got} rewards for {expected} pairs; the table must have one value per pair of `states --pairs`")]
    WrongLength {
        /// Pairs of the task.
        expected: usize,
        /// Rewards given.
        got: usize,
    },
    /// A component needs more distinct rewards than the solver's `u16` indices hold.
    #[error("component {0} has more than 65,536 distinct rewards")]
    TooManyValues(usize),
    /// The solver refused (malformed model).
    #[error(transparent)]
    Solve(#[from] crate::solve::SolveError),
}

/// Solves the task exactly under per-pair `rewards` (indexed by [`Pairs`] pair ids) at
/// `gamma`; `absorbing` is DAC's per-step reward after any terminal (`None` for other rows).
///
/// The guarantee is the solver's ([`crate::solve::Guarantee::Exact`] for the given rationals); what
/// the rationals are is `rewards.guarantee`.
///
/// # Errors
/// [`PairSolveError`] for a reward vector of the wrong length, a component with too many
/// distinct rewards, or a malformed model.
pub fn evaluate(
    pairs: &Pairs,
    rewards: &PairRewards,
    gamma: &Gamma,
    absorbing: Option<&BigRational>,
) -> Result<PairEvaluation, PairSolveError> {
    let solved = Problems::solve(pairs, rewards, gamma, absorbing, true)?;
    let (tally, first) = solved.tally(pairs, true);
    let (mix, success_min, success_max, value) = tally.finish();
    let witness = first
        .map(|f| -> Result<PairWitness, PairSolveError> {
            // The problem's whole exact MDP: the expert's trajectory leaves the optimal policy.
            let (c, idx) = &solved.problems[f.problem];
            let det = problem_mdp(pairs, *c, idx, rewards)?;
            let (t, terminal) = (&f.trajectory, &solved.terminal);
            let e = outcomes::trajectory(&det, f.local, &first_expert_policy(&det));
            Ok(PairWitness {
                path: f.path,
                witness_return: outcomes::trajectory_return(&det, gamma, terminal, t),
                expert_return: outcomes::trajectory_return(&det, gamma, terminal, &e),
                expert_actions: e.actions,
            })
        })
        .transpose()?;
    Ok(PairEvaluation {
        success_min,
        success_max,
        mix,
        witness,
        solves: solved.solved.len(),
        value,
    })
}

/// A trajectory of the canonical optimal policy that does not succeed, without its returns.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairPath {
    /// The initial state (global id of [`Pairs`]).
    pub state: u32,
    /// Its probability under `reset`.
    pub probability: BigRational,
    /// The states visited (global ids), `states[i]` where `actions[i]` is taken.
    pub states: Vec<u32>,
    /// The actions taken.
    pub actions: Vec<u8>,
    /// For a loop, the index in `actions` where the repeating cycle begins.
    pub cycle_start: Option<usize>,
    /// `loop` or `failure`.
    pub end: &'static str,
    /// The merged component the layout belongs to.
    pub component: usize,
}

/// What optimal agents do under per-pair rewards: [`PairEvaluation`] without the optimal
/// value and the witness's returns (which cost exact arithmetic per initial state).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PairOptimum {
    /// Initial-probability-weighted success of the worst optimal policy.
    pub success_min: BigRational,
    /// ... of the best optimal policy.
    pub success_max: BigRational,
    /// Outcome mix of the canonical optimal policy (lowest-index optimal action).
    pub mix: OutcomeMix,
    /// The first initial state (layouts in order) whose canonical policy does not succeed.
    pub witness: Option<PairPath>,
    /// How many distinct (component, rewards) problems were solved.
    pub solves: usize,
    /// The canonical optimal policy as one action per global state (pair-space state ids):
    /// what a stationary agent of this optimum does, for evaluating it within a step limit.
    /// A global state shared by several layouts sees the same rewards and successors in each,
    /// so its canonical action is the same in all of them.
    pub policy: Vec<u8>,
}

/// [`evaluate`] without the value and the witness's returns: the same success range, outcome
/// mix and witness path.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_optimum(
    pairs: &Pairs,
    rewards: &PairRewards,
    gamma: &Gamma,
    absorbing: Option<&BigRational>,
) -> Result<PairOptimum, PairSolveError> {
    let solved = Problems::solve(pairs, rewards, gamma, absorbing, false)?;
    let (tally, first) = solved.tally(pairs, false);
    let (mix, success_min, success_max, _) = tally.finish();
    let mut policy = vec![0u8; pairs.n_states()];
    for (lay, &p) in pairs.layouts.iter().zip(&solved.layout_problem) {
        let local = &solved.solved[p].policy;
        for (l, &g) in lay.global.iter().enumerate() {
            if g != u32::MAX {
                policy[g as usize] = local[l];
            }
        }
    }
    Ok(PairOptimum {
        success_min,
        success_max,
        mix,
        witness: first.map(|f| f.path),
        solves: solved.solved.len(),
        policy,
    })
}

/// Every distinct problem of a task under per-pair rewards, solved.
struct Problems {
    /// The problem of every layout.
    layout_problem: Vec<usize>,
    /// Every distinct problem: (component, reward index per component pair).
    problems: Vec<(usize, Vec<u32>)>,
    solved: Vec<Solved>,
    terminal: TerminalValues,
}

/// The first initial state whose canonical optimal policy does not succeed.
struct FirstFailure {
    problem: usize,
    /// Its component state.
    local: usize,
    trajectory: outcomes::Trajectory,
    path: PairPath,
}

impl Problems {
    /// `with_value`: with every problem's exact values and exact MDP (the optimal value and
    /// the witness's returns need them).
    fn solve(
        pairs: &Pairs,
        rewards: &PairRewards,
        gamma: &Gamma,
        absorbing: Option<&BigRational>,
        with_value: bool,
    ) -> Result<Problems, PairSolveError> {
        check_length(pairs, rewards)?;
        let terminal = match absorbing {
            Some(r) if !r.is_zero() => TerminalValues::absorbing(gamma, r),
            _ => TerminalValues::zero(),
        };
        let (layout_problem, problems) = distinct_problems(pairs, rewards);
        // The problems of each component in groups (the unit of parallel work), sharing the
        // component's transitions.
        let mut by_component: Vec<Vec<usize>> = vec![Vec::new(); pairs.mdp.components.len()];
        for (i, (c, _)) in problems.iter().enumerate() {
            by_component[*c].push(i);
        }
        let groups: Vec<(usize, &[usize])> = by_component
            .iter()
            .enumerate()
            .flat_map(|(c, ids)| ids.chunks(component::GROUP).map(move |g| (c, g)))
            .collect();
        let done: Vec<Vec<Result<Solved, PairSolveError>>> = groups
            .par_iter()
            .map(|&(c, ids)| {
                component::solve_group(
                    pairs, c, ids, &problems, rewards, gamma, &terminal, with_value,
                )
            })
            .collect();
        let mut slots: Vec<Option<Result<Solved, PairSolveError>>> =
            (0..problems.len()).map(|_| None).collect();
        for ((_, ids), results) in groups.iter().zip(done) {
            for (&i, r) in ids.iter().zip(results) {
                slots[i] = Some(r);
            }
        }
        // The first error in problem order, as one problem at a time would meet it.
        let solved: Vec<Solved> = slots
            .into_iter()
            .map(|r| r.expect("every problem is in one group"))
            .collect::<Result<_, _>>()?;
        Ok(Problems {
            layout_problem,
            problems,
            solved,
            terminal,
        })
    }

    /// The tally over every initial state (`with_value`: the optimal value too) and the first
    /// initial state, layouts in order, whose canonical policy does not succeed.
    fn tally(&self, pairs: &Pairs, with_value: bool) -> (Tally, Option<FirstFailure>) {
        // Colour-equivalent layouts start in the same component states of one problem: sum
        // their probabilities first, so each (problem, state) is tallied (and its exact value
        // read) once. Under a learned D every layout is its own problem, so most starts have
        // one probability, taken as it is.
        let mut starts: Vec<((usize, u32), &BigRational)> = Vec::new();
        let mut first = None;
        for (lay, &p) in pairs.layouts.iter().zip(&self.layout_problem) {
            let solved = &self.solved[p];
            for (l, prob) in &lay.initial {
                starts.push(((p, *l), prob));
                let l = *l as usize;
                let fails = !matches!(
                    solved.out.canonical[l],
                    Outcome::Terminal(TerminalKind::Success)
                );
                if first.is_none() && fails {
                    let t = outcomes::trajectory(&solved.det, l, &solved.policy);
                    let path = PairPath {
                        state: lay.global[l],
                        probability: prob.clone(),
                        states: t.states.iter().map(|&x| lay.global[x as usize]).collect(),
                        actions: t.actions.clone(),
                        cycle_start: t.cycle_start,
                        end: match t.end {
                            outcomes::End::Loop => "loop",
                            outcomes::End::Terminal(k) => k.name(),
                        },
                        component: lay.component,
                    };
                    first = Some(FirstFailure {
                        problem: p,
                        local: l,
                        trajectory: t,
                        path,
                    });
                }
            }
        }
        starts.sort_by_key(|&(k, _)| k);
        let mut tally = Tally::default();
        // Per problem, its starts' probabilities; the values are summed per problem
        // ([`crate::solve::ExactValues::weighted_sums`]: one exact ratio per value root, not one per
        // start).
        for by_problem in starts.chunk_by(|a, b| a.0 .0 == b.0 .0) {
            let p = by_problem[0].0 .0;
            let mut terms: Vec<(usize, BigRational)> = Vec::new();
            for group in by_problem.chunk_by(|a, b| a.0 == b.0) {
                let l = group[0].0 .1 as usize;
                let prob = match group {
                    [(_, q)] => (*q).clone(),
                    _ => {
                        let mut sum = ExactSum::default();
                        for (_, q) in group {
                            sum.add(q);
                        }
                        sum.total()
                    }
                };
                tally.add_outcome(&self.solved[p].out, l, &prob);
                if with_value {
                    terms.push((l, prob));
                }
            }
            if with_value {
                let exact = self.solved[p].exact.as_ref();
                let exact = exact.expect("with_value gives every exact value");
                let refs: Vec<(usize, &BigRational)> = terms.iter().map(|(l, q)| (*l, q)).collect();
                for v in exact.weighted_sums(&refs) {
                    tally.add_value(&v);
                }
            }
        }
        (tally, first)
    }
}

/// One reward per pair of the task, or the error that says so.
pub(super) fn check_length(pairs: &Pairs, rewards: &PairRewards) -> Result<(), PairSolveError> {
    if rewards.index.len() != pairs.n_pairs() {
        return Err(PairSolveError::WrongLength {
            expected: pairs.n_pairs(),
            got: rewards.index.len(),
        });
    }
    Ok(())
}

/// Distinct problems, (component, reward index of every component pair), and the problem of
/// every layout.
pub(super) fn distinct_problems(
    pairs: &Pairs,
    rewards: &PairRewards,
) -> (Vec<usize>, Vec<(usize, Vec<u32>)>) {
    let mut problem_of: FibMap<(usize, Vec<u32>), usize> = FibMap::default();
    let mut problems: Vec<(usize, Vec<u32>)> = Vec::new();
    let layout_problem: Vec<usize> = pairs
        .layouts
        .iter()
        .map(|lay| {
            let key = (lay.component, layout_rewards(lay, rewards));
            *problem_of.entry(key).or_insert_with_key(|k| {
                problems.push(k.clone());
                problems.len() - 1
            })
        })
        .collect();
    (layout_problem, problems)
}

/// The expert's policy as one action per state: the lowest-index shortest-path action (0
/// where the state has none).
pub fn first_expert_policy(d: &DetMdp) -> Vec<u8> {
    d.expert
        .iter()
        .map(|&m| if m == 0 { 0 } else { m.trailing_zeros() as u8 })
        .collect()
}

/// The reward index of every pair of the layout's component, as the layout sees it.
fn layout_rewards(lay: &LayoutStates, rewards: &PairRewards) -> Vec<u32> {
    let mut v = Vec::with_capacity(lay.global.len() * 7);
    for &g in &lay.global {
        for a in 0..7 {
            v.push(if g == u32::MAX {
                0
            } else {
                rewards.index[Pairs::pair_id(g, a)]
            });
        }
    }
    v
}

/// One problem solved: what the tally and the witness read.
struct Solved {
    /// The component's transitions (the problem's rewards are not all there: see
    /// [`problem_mdp`]).
    det: Arc<DetMdp>,
    /// The canonical optimal policy.
    policy: Vec<u8>,
    /// The exact optimal values, when asked for or when the exact path solved it.
    exact: Option<crate::solve::ExactValues>,
    out: outcomes::Outcomes,
}

fn solve_one(
    pairs: &Pairs,
    c: usize,
    idx: &[u32],
    rewards: &PairRewards,
    gamma: &Gamma,
    terminal: &TerminalValues,
) -> Result<Solved, PairSolveError> {
    let det = problem_mdp(pairs, c, idx, rewards)?;
    let s = super::rewarded::solve_det(det, gamma, terminal, Method::ExactPolicyCertificate)?;
    Ok(Solved {
        det: Arc::new(s.det),
        policy: s.sol.policy,
        exact: s.sol.exact,
        out: s.out,
    })
}

/// Component `c`'s transitions with the rewards `idx` (indices into `rewards`, per pair).
pub(super) fn problem_mdp(
    pairs: &Pairs,
    c: usize,
    idx: &[u32],
    rewards: &PairRewards,
) -> Result<DetMdp, PairSolveError> {
    // Local reward indices, in order of first use.
    let mut local: FibMap<u32, u16> = FibMap::default();
    let mut reward_values = Vec::new();
    let mut reward = Vec::with_capacity(idx.len());
    for &g in idx {
        let k = match local.get(&g) {
            Some(&k) => k,
            None => {
                let k = u16::try_from(reward_values.len())
                    .map_err(|_| PairSolveError::TooManyValues(c))?;
                local.insert(g, k);
                reward_values.push(rewards.values[g as usize].clone());
                k
            }
        };
        reward.push(k);
    }
    Ok(DetMdp {
        reward,
        reward_values,
        ..component_shape(pairs, c)
    })
}

/// Component `c`'s transitions, with one reward (0) everywhere.
pub(super) fn component_shape(pairs: &Pairs, c: usize) -> DetMdp {
    let comp = &pairs.mdp.components[c];
    let next = comp.next.iter().map(|&t| solver_next(t)).collect();
    // The expert only seeds the float policy iteration; any start gives the same optimum.
    let expert = comp
        .shortest
        .iter()
        .map(|&m| if m == 0 { 0 } else { 1 << m.trailing_zeros() })
        .collect();
    DetMdp {
        n_states: comp.len(),
        n_actions: 7,
        next,
        reward: vec![0; comp.len() * 7],
        reward_values: vec![BigRational::zero()],
        expert,
    }
}

/// A component's transition as the solver's successor: the one translation from `mdp` to
/// `solve`, shared by every place that builds a [`DetMdp`] from a component.
pub fn solver_next(t: Transition) -> Next {
    match t {
        Transition::State(j) => Next::State(j),
        Transition::Success => Next::Terminal(TerminalKind::Success),
        Transition::Failure => Next::Terminal(TerminalKind::Failure),
    }
}
