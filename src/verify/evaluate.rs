//! Evaluation of one row at one discount factor: every component solved exactly, the
//! success of the optimal policies weighted over the initial states, and a witness where the
//! canonical optimal policy does not succeed.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::prepare::Prepared;
use crate::envs::{Action, EnvSpec};
use crate::error::{Error, Result};
use crate::rational::{format, to_f64, Gamma};
use crate::rewards::RewardPair;
use crate::solve::{
    self, outcomes, DetMdp, Guarantee, Method, Outcome, TerminalKind, TerminalValues,
};

/// One outcome mix, as exact probabilities.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Mix {
    /// Episodes that end with the env's reward.
    pub success: BigRational,
    /// Episodes that end without it (lava, wrong door, blue first).
    pub failure: BigRational,
    /// Episodes that never end.
    pub looping: BigRational,
    /// Episodes cut by the step limit (finite horizons only).
    pub timeout: BigRational,
}

/// A trajectory that shows what goes wrong, with both returns.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Witness {
    /// The component (initial layout class) it starts in.
    pub component: usize,
    /// The initial state, as `states` prints it.
    pub initial_state: serde_json::Value,
    /// Its probability under `reset` (summed over colour-equivalent layouts).
    pub probability: String,
    /// The optimal policy's actions.
    pub actions: Vec<String>,
    /// For a loop: the index in `actions` where the repeating cycle begins.
    pub cycle_start: Option<usize>,
    /// `loop`, `failure` or `timeout`.
    pub end: String,
    /// The witness's discounted return under the row's reward.
    pub witness_return: f64,
    /// Exactly (null when not exact).
    pub witness_return_exact: Option<String>,
    /// The expert's actions from the same state.
    pub expert_actions: Vec<String>,
    /// The expert's discounted return under the row's reward.
    pub expert_return: f64,
    /// Exactly (null when not exact).
    pub expert_return_exact: Option<String>,
}

impl Witness {
    /// The actions as words, with the repeating cycle of a loop bracketed:
    /// `forward right [cycle: left forward left ]`.
    pub fn actions_text(&self) -> String {
        let mut a: Vec<&str> = self.actions.iter().map(String::as_str).collect();
        if let Some(c) = self.cycle_start {
            a.insert(c, "[cycle:");
            a.push("]");
        }
        a.join(" ")
    }
}

/// The answer for one task and reward row at one discount factor.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// Weighted success of the worst optimal policy.
    pub success_min: BigRational,
    /// Weighted success of the best optimal policy.
    pub success_max: BigRational,
    /// Outcome mix of the canonical optimal policy (lowest-index optimal action).
    pub mix: Mix,
    /// What the numbers are known to be.
    pub guarantee: Guarantee,
    /// The first initial state whose canonical optimal policy does not succeed.
    pub witness: Option<Witness>,
    /// The optimal value of the start, weighted by the initial distribution (exact in the
    /// infinite horizon; the f64 value as a rational in the finite one).
    pub value: BigRational,
}

fn action_names(actions: &[u8]) -> Vec<String> {
    actions
        .iter()
        .map(|&a| Action::ALL[a as usize].name().to_string())
        .collect()
}

/// The initial state as the `states` command prints it (without its probability).
pub fn state_json(spec: EnvSpec, s: &crate::envs::EnvState) -> serde_json::Value {
    serde_json::to_value(crate::envs::initial_states::StateRecord::of(spec.kind, s))
        .expect("a state serialises")
}

/// Solves every component of `prep` at `gamma` with the given rewards, exactly.
///
/// # Errors
/// Only for an invalid gamma (checked by the caller) or a malformed MDP (a bug).
pub fn evaluate_infinite(
    prep: &Prepared,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &Gamma,
    guarantee: Guarantee,
    want_witness: bool,
) -> Result<Evaluation> {
    evaluate_with(
        prep,
        pair,
        absorbing,
        gamma,
        guarantee,
        want_witness,
        Method::ExactPolicyCertificate,
    )
}

/// [`evaluate_infinite`] with the solver's method chosen: the float method is only used to
/// *locate* changes on a grid, whose brackets are then solved exactly.
pub(crate) fn evaluate_with(
    prep: &Prepared,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &Gamma,
    guarantee: Guarantee,
    want_witness: bool,
    method: Method,
) -> Result<Evaluation> {
    let terminal = if absorbing.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(gamma, absorbing)
    };
    let values = vec![pair.other.clone(), pair.expert.clone()];
    let per: Vec<Result<(Mix, BigRational, BigRational, BigRational, Option<Witness>)>> = prep
        .dets
        .par_iter()
        .enumerate()
        .map(|(ci, d)| {
            let mut d = d.clone();
            d.reward_values = values.clone();
            let sol = solve::solve(&d, gamma, &terminal, method)
                .map_err(|e| Error::Other(format!("solver: {e}")))?;
            let out = outcomes::analyse(&d, &sol);
            let comp = &prep.mdp.components[ci];
            let mut mix = Mix::default();
            let (mut smin, mut smax) = (BigRational::zero(), BigRational::zero());
            let mut value = BigRational::zero();
            let mut witness = None;
            for (s, p) in &comp.initial {
                let s = *s as usize;
                if let Some(v) = sol.value(s) {
                    value += p * v;
                }
                if out.success_min[s] {
                    smin += p;
                }
                if out.success_max[s] {
                    smax += p;
                }
                match out.canonical[s] {
                    Outcome::Terminal(TerminalKind::Success) => mix.success += p,
                    Outcome::Terminal(TerminalKind::Failure) => mix.failure += p,
                    Outcome::Terminal(TerminalKind::Timeout) => mix.timeout += p,
                    Outcome::Loop { .. } => mix.looping += p,
                }
                let fails = !matches!(out.canonical[s], Outcome::Terminal(TerminalKind::Success));
                if want_witness && witness.is_none() && fails {
                    witness = Some(make_witness(
                        prep,
                        ci,
                        &d,
                        &sol.policy,
                        s,
                        p,
                        gamma,
                        &terminal,
                        guarantee,
                    ));
                }
            }
            Ok((mix, smin, smax, value, witness))
        })
        .collect();
    let mut ev = Evaluation {
        success_min: BigRational::zero(),
        success_max: BigRational::zero(),
        mix: Mix::default(),
        guarantee,
        witness: None,
        value: BigRational::zero(),
    };
    for r in per {
        let (mix, smin, smax, value, w) = r?;
        ev.value += value;
        ev.success_min += smin;
        ev.success_max += smax;
        ev.mix.success += mix.success;
        ev.mix.failure += mix.failure;
        ev.mix.looping += mix.looping;
        ev.mix.timeout += mix.timeout;
        if ev.witness.is_none() {
            ev.witness = w;
        }
    }
    Ok(ev)
}

#[allow(clippy::too_many_arguments)]
fn make_witness(
    prep: &Prepared,
    ci: usize,
    d: &DetMdp,
    policy: &[u8],
    s: usize,
    p: &BigRational,
    gamma: &BigRational,
    terminal: &TerminalValues,
    guarantee: Guarantee,
) -> Witness {
    let comp = &prep.mdp.components[ci];
    let t = outcomes::trajectory(d, s, policy);
    let expert_policy: Vec<u8> = d
        .expert
        .iter()
        .map(|&m| if m == 0 { 0 } else { m.trailing_zeros() as u8 })
        .collect();
    let e = outcomes::trajectory(d, s, &expert_policy);
    let wr = outcomes::trajectory_return(d, gamma, terminal, &t);
    let er = outcomes::trajectory_return(d, gamma, terminal, &e);
    let exact = guarantee == Guarantee::Exact;
    Witness {
        component: ci,
        initial_state: state_json(prep.mdp.spec, &comp.states[s]),
        probability: format(p),
        actions: action_names(&t.actions),
        cycle_start: t.cycle_start,
        end: match t.end {
            outcomes::End::Loop => "loop",
            outcomes::End::Terminal(TerminalKind::Failure) => "failure",
            outcomes::End::Terminal(TerminalKind::Timeout) => "timeout",
            outcomes::End::Terminal(TerminalKind::Success) => "success",
        }
        .to_string(),
        witness_return: to_f64(&wr),
        witness_return_exact: exact.then(|| format(&wr)),
        expert_actions: action_names(&e.actions),
        expert_return: to_f64(&er),
        expert_return_exact: exact.then(|| format(&er)),
    }
}
