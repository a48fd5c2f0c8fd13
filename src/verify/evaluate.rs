//! Evaluation of one row at one discount factor: every component solved exactly, the
//! success of the optimal policies weighted over the initial states, and a witness where the
//! canonical optimal policy does not succeed.

use num_rational::BigRational;
use num_traits::Zero;
use rayon::prelude::*;

use super::solvable::Solvable;
use crate::envs::{Action, EnvSpec};
use crate::error::{Error, Result};
use crate::pairsolve::per_pair::{first_expert_policy, Tally};
use crate::pairsolve::rewarded::{self, Solved};
use crate::rational::{format, to_f64, Gamma};
use crate::rewards::RewardPair;
use crate::solve::{outcomes, DetMdp, Guarantee, Method, TerminalKind, TerminalValues};

/// One outcome mix, as exact probabilities (the solver's type: one owner).
pub use crate::pairsolve::per_pair::OutcomeMix as Mix;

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
    /// A stochastic MDP's witness only: the trajectory's exact probability given its initial
    /// state (the returns are then the two policies' expected returns from it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_probability: Option<String>,
    /// A stochastic MDP's witness only: the states the trajectory visits, as labelled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub states: Option<Vec<serde_json::Value>>,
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

pub(crate) fn action_names(actions: &[u8]) -> Vec<String> {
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
pub fn evaluate_infinite<P: Solvable + ?Sized>(
    prep: &P,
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
pub(crate) fn evaluate_with<P: Solvable + ?Sized>(
    prep: &P,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &Gamma,
    guarantee: Guarantee,
    want_witness: bool,
    method: Method,
) -> Result<Evaluation> {
    let terminal = terminal_values(absorbing, gamma);
    let values = vec![pair.other.clone(), pair.expert.clone()];
    let per: Vec<Result<(Tally, Option<Witness>)>> = prep
        .dets()
        .par_iter()
        .enumerate()
        .map(|(ci, d)| {
            let Solved { det: d, sol, out } =
                rewarded::solve_rewarded(d, values.clone(), gamma, &terminal, method)
                    .map_err(|e| Error::Other(format!("solver: {e}")))?;
            let mut tally = Tally::default();
            let mut witness = None;
            for (s, p) in prep.initial(ci) {
                let s = *s as usize;
                let fails = tally.add(&out, &sol, s, p);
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
            Ok((tally, witness))
        })
        .collect();
    let mut total = Tally::default();
    let mut witness = None;
    for r in per {
        let (t, w) = r?;
        total.merge(t);
        if witness.is_none() {
            witness = w;
        }
    }
    let (mix, success_min, success_max, value) = total.finish();
    let ev = Evaluation {
        success_min,
        success_max,
        mix,
        guarantee,
        witness,
        value,
    };
    Ok(ev)
}

/// The terminal values of a row whose absorbing state pays `absorbing` per step (0: none).
pub(crate) fn terminal_values(absorbing: &BigRational, gamma: &Gamma) -> TerminalValues {
    if absorbing.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(gamma, absorbing)
    }
}

#[allow(clippy::too_many_arguments)]
fn make_witness<P: Solvable + ?Sized>(
    prep: &P,
    ci: usize,
    d: &DetMdp,
    policy: &[u8],
    s: usize,
    p: &BigRational,
    gamma: &BigRational,
    terminal: &TerminalValues,
    guarantee: Guarantee,
) -> Witness {
    let t = outcomes::trajectory(d, s, policy);
    let e = outcomes::trajectory(d, s, &first_expert_policy(d));
    let wr = outcomes::trajectory_return(d, gamma, terminal, &t);
    let er = outcomes::trajectory_return(d, gamma, terminal, &e);
    let exact = guarantee == Guarantee::Exact;
    Witness {
        component: ci,
        initial_state: prep.state_label(ci, s),
        probability: format(p),
        actions: prep.action_names(&t.actions),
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
        expert_actions: prep.action_names(&e.actions),
        expert_return: to_f64(&er),
        expert_return_exact: exact.then(|| format(&er)),
        trajectory_probability: None,
        states: None,
    }
}
