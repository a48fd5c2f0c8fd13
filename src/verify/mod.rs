//! `rewardbias verify`: what does an agent that maximises each GAIL reward actually do?
//!
//! For every task and reward row: build the task's exact MDP ([`crate::mdp`]), give each
//! state-action pair the oracle (or imperfect) discriminator's reward ([`crate::rewards`]),
//! solve it with certified exact values ([`crate::solve`]), and report the
//! initial-probability-weighted success of the optimal policies, the outcome mix of the
//! canonical one, a witness trajectory where it goes wrong, and optionally the discount
//! factors where the verdict changes.
//!
//! Guarantees: in the infinite-horizon analysis every number is exact (BigRational values
//! checked by the certificate) for rational rewards; with `--eps` the log-based rewards are the
//! f64 values of their formulas (exact rationals of those doubles), reported as `float`. The
//! finite (`episode`/`N`) horizon is solved by f64 backward induction and reported as `float`.

pub mod claims;
pub mod export;
pub mod finite;
pub mod output;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, ToPrimitive, Zero};
use rayon::prelude::*;

use crate::envs::{Action, EnvKind, EnvSpec, Variant};
use crate::error::{Error, Result};
use crate::mdp::{builder, Component, TaskMdp, Transition};
use crate::rewards::{RewardFn, RewardPair};
use crate::solve::{
    self, outcomes, thresholds, DetMdp, Guarantee, Method, Next, Outcome, TerminalKind,
    TerminalValues,
};

/// How long an episode lasts in the analysis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Horizon {
    /// Discounted, infinite horizon, time not part of the state (the paper's analysis).
    Infinite,
    /// The task's `max_steps`, with time in the state; truncation ends the episode.
    Episode,
    /// A fixed number of steps, with time in the state.
    Steps(u32),
}

impl Horizon {
    /// `infinite`, `episode` or the number.
    pub fn name(self) -> String {
        match self {
            Horizon::Infinite => "infinite".into(),
            Horizon::Episode => "episode".into(),
            Horizon::Steps(n) => n.to_string(),
        }
    }
}

/// Which actions the oracle discriminator calls expert.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExpertMode {
    /// The lowest-index action among the shortest-path actions (the planner's tie-break).
    First,
    /// Every action on some shortest path.
    All,
}

impl ExpertMode {
    /// `first` or `all`.
    pub fn name(self) -> &'static str {
        match self {
            ExpertMode::First => "first",
            ExpertMode::All => "all",
        }
    }
}

/// Validated options of one verify run.
#[derive(Clone, Debug)]
pub struct Options {
    /// Discount factor in (0, 1).
    pub gamma: BigRational,
    /// Tasks, in output order.
    pub envs: Vec<EnvKind>,
    /// Reward rows, in output order.
    pub rewards: Vec<RewardFn>,
    /// Rules.
    pub variant: Variant,
    /// Horizon semantics.
    pub horizon: Horizon,
    /// Expert tie-break.
    pub expert: ExpertMode,
    /// The oracle's reward magnitude R (and the constant rows' c).
    pub scale: BigRational,
    /// Imperfect discriminator: D = 1 - eps on expert actions, eps elsewhere.
    pub eps: Option<BigRational>,
    /// DAC's absorbing-state reward per step (default: the expert reward, as an oracle that
    /// recognises the expert's padded absorbing states would pay).
    pub dac_absorbing: Option<BigRational>,
    /// Also search the discount factors where the verdict changes.
    pub thresholds: bool,
}

impl Options {
    /// The defaults of `rewardbias verify`: all tasks, all rows, paper variant, infinite
    /// horizon, first-action expert, R = 1.
    pub fn new(gamma: BigRational) -> Options {
        Options {
            gamma,
            envs: EnvKind::ALL.to_vec(),
            rewards: RewardFn::all().to_vec(),
            variant: Variant::Paper,
            horizon: Horizon::Infinite,
            expert: ExpertMode::First,
            scale: BigRational::one(),
            eps: None,
            dac_absorbing: None,
            thresholds: false,
        }
    }
}

/// A task's MDP with each component turned into a solver input (reward indices: 1 = expert
/// action, 0 = any other), built once and shared by every reward row.
pub struct Prepared {
    /// The enumerated MDP.
    pub mdp: TaskMdp,
    /// One solver input per component; `reward_values` is filled per row.
    pub dets: Vec<DetMdp>,
}

/// Enumerates `spec` and marks the expert actions.
pub fn prepare(spec: EnvSpec, expert: ExpertMode) -> Prepared {
    let mdp = builder::build(spec);
    let dets = mdp
        .components
        .par_iter()
        .map(|c| det_of(c, expert))
        .collect();
    Prepared { mdp, dets }
}

fn det_of(c: &Component, mode: ExpertMode) -> DetMdp {
    let expert: Vec<u8> = c
        .shortest
        .iter()
        .map(|&m| match mode {
            ExpertMode::All => m,
            ExpertMode::First if m == 0 => 0,
            ExpertMode::First => 1 << m.trailing_zeros(),
        })
        .collect();
    let next = c
        .next
        .iter()
        .map(|t| match *t {
            Transition::State(j) => Next::State(j),
            Transition::Success => Next::Terminal(TerminalKind::Success),
            Transition::Failure => Next::Terminal(TerminalKind::Failure),
        })
        .collect();
    let reward = (0..c.len() * 7)
        .map(|k| (expert[k / 7] >> (k % 7) & 1) as u16)
        .collect();
    DetMdp {
        n_states: c.len(),
        n_actions: 7,
        next,
        reward,
        reward_values: vec![BigRational::zero(), BigRational::zero()],
        expert,
    }
}

/// The exact rewards a row's discriminator pays, and what they are known to be.
pub fn row_rewards(row: RewardFn, opts: &Options) -> Result<(RewardPair<BigRational>, Guarantee)> {
    match &opts.eps {
        None => row
            .oracle(&opts.scale)
            .map(|p| (p, Guarantee::Exact))
            .map_err(|e| Error::Usage(e.to_string())),
        Some(eps) => {
            let p = row
                .imperfect(eps)
                .map_err(|e| Error::Usage(e.to_string()))?;
            let g = if p.expert.guarantee == Guarantee::Exact
                && p.other.guarantee == Guarantee::Exact
            {
                Guarantee::Exact
            } else {
                Guarantee::Float
            };
            let scale = &opts.scale;
            Ok((
                RewardPair {
                    expert: &p.expert.value * scale,
                    other: &p.other.value * scale,
                },
                g,
            ))
        }
    }
}

/// The per-step reward of DAC's absorbing state for this run (0 for every other row).
pub fn absorbing_reward(
    row: RewardFn,
    pair: &RewardPair<BigRational>,
    opts: &Options,
) -> BigRational {
    if row != RewardFn::Dac {
        return BigRational::zero();
    }
    opts.dac_absorbing
        .clone()
        .unwrap_or_else(|| pair.expert.clone())
}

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
#[derive(Clone, Debug, serde::Serialize)]
pub struct Witness {
    /// The component (initial layout class) it starts in.
    pub component: usize,
    /// The initial state, as `states` prints it.
    pub initial_state: serde_json::Value,
    /// Its probability under `reset` (summed over colour-equivalent layouts).
    pub probability: String,
    /// The optimal policy's actions.
    pub actions: Vec<&'static str>,
    /// For a loop: the index in `actions` where the repeating cycle begins.
    pub cycle_start: Option<usize>,
    /// `loop`, `failure` or `timeout`.
    pub end: &'static str,
    /// The witness's discounted return under the row's reward.
    pub witness_return: f64,
    /// Exactly (null when not exact).
    pub witness_return_exact: Option<String>,
    /// The expert's actions from the same state.
    pub expert_actions: Vec<&'static str>,
    /// The expert's discounted return under the row's reward.
    pub expert_return: f64,
    /// Exactly (null when not exact).
    pub expert_return_exact: Option<String>,
}

impl Witness {
    /// The actions as words, with the repeating cycle of a loop bracketed:
    /// `forward right [cycle: left forward left ]`.
    pub fn actions_text(&self) -> String {
        let mut a = self.actions.clone();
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

/// An exact rational as `a/b` (or `a`).
pub fn ratio_string(q: &BigRational) -> String {
    if q.denom().is_one() {
        q.numer().to_string()
    } else {
        format!("{}/{}", q.numer(), q.denom())
    }
}

/// A rational to the nearest f64.
pub fn to_f64(q: &BigRational) -> f64 {
    q.to_f64().unwrap_or(f64::NAN)
}

fn action_names(actions: &[u8]) -> Vec<&'static str> {
    actions
        .iter()
        .map(|&a| Action::ALL[a as usize].name())
        .collect()
}

/// The initial state as the `states` command prints it.
pub fn state_json(spec: EnvSpec, s: &crate::envs::EnvState) -> serde_json::Value {
    serde_json::json!({
        "grid": s.grid.encode_xy(),
        "agent_pos": [s.agent_pos.0, s.agent_pos.1],
        "agent_dir": s.agent_dir,
        "mission": s.mission(spec.kind),
    })
}

/// Solves every component of `prep` at `gamma` with the given rewards, exactly.
///
/// # Errors
/// Only for an invalid gamma (checked by the caller) or a malformed MDP (a bug).
pub fn evaluate_infinite(
    prep: &Prepared,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &BigRational,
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
fn evaluate_with(
    prep: &Prepared,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gamma: &BigRational,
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
        probability: ratio_string(p),
        actions: action_names(&t.actions),
        cycle_start: t.cycle_start,
        end: match t.end {
            outcomes::End::Loop => "loop",
            outcomes::End::Terminal(TerminalKind::Failure) => "failure",
            outcomes::End::Terminal(TerminalKind::Timeout) => "timeout",
            outcomes::End::Terminal(TerminalKind::Success) => "success",
        },
        witness_return: to_f64(&wr),
        witness_return_exact: exact.then(|| ratio_string(&wr)),
        expert_actions: action_names(&e.actions),
        expert_return: to_f64(&er),
        expert_return_exact: exact.then(|| ratio_string(&er)),
    }
}

/// Every change of `f_exact` over `points`: the grid is evaluated with the fast `f_float`, and
/// each neighbouring pair where it changes is re-solved exactly at both ends and bisected
/// exactly to width `tol`, so every reported interval is certified. A change the float grid
/// does not see (a near-tie the float solver breaks the wrong way at both neighbours) is missed,
/// the same limitation as two changes between neighbouring grid points.
fn certified_changes<T, F, G>(
    points: &[BigRational],
    f_float: F,
    f_exact: G,
    tol: &BigRational,
) -> Vec<thresholds::ChangePoint<T>>
where
    T: PartialEq + Clone + Send + Sync,
    F: Fn(&BigRational) -> T + Sync,
    G: Fn(&BigRational) -> T + Sync,
{
    let vals: Vec<T> = points.par_iter().map(&f_float).collect();
    let spans: Vec<usize> = (1..points.len())
        .filter(|&i| vals[i - 1] != vals[i])
        .collect();
    spans
        .par_iter()
        .map(|&i| thresholds::find_changes(&points[i - 1..=i], &f_exact, tol))
        .collect::<Vec<_>>()
        .into_iter()
        .flatten()
        .collect()
}

/// One change of the verdict in gamma.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Threshold {
    /// Lower end of the certified interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Lower end, exactly.
    pub lo_exact: String,
    /// Upper end, exactly.
    pub hi_exact: String,
    /// Weighted success of the worst optimal policy at `lo`.
    pub success_below: f64,
    /// ... and at `hi`.
    pub success_above: f64,
    /// Weighted success of the best optimal policy at `lo`.
    pub success_max_below: f64,
    /// ... and at `hi`.
    pub success_max_above: f64,
}

/// Every gamma in (0, 1) where the row's (success_min, success_max) changes, each as a
/// certified interval of width at most 1e-6 (both ends solved exactly).
pub fn find_thresholds(prep: &Prepared, row: RewardFn, opts: &Options) -> Result<Vec<Threshold>> {
    let (pair, g) = row_rewards(row, opts)?;
    let absorbing = absorbing_reward(row, &pair, opts);
    let f = |gamma: &BigRational, method: Method| -> (BigRational, BigRational) {
        match evaluate_with(prep, &pair, &absorbing, gamma, g, false, method) {
            Ok(e) => (e.success_min, e.success_max),
            // A solver failure here is a bug; make it visible as an impossible value.
            Err(_) => (-BigRational::one(), -BigRational::one()),
        }
    };
    let cfg = thresholds::ThresholdConfig::default();
    let cps = certified_changes(
        &cfg.points(),
        |g| f(g, Method::FloatPolicyIteration),
        |g| f(g, Method::ExactPolicyCertificate),
        &cfg.tol,
    );
    Ok(cps
        .into_iter()
        .map(|c| Threshold {
            lo: to_f64(&c.lo),
            hi: to_f64(&c.hi),
            lo_exact: ratio_string(&c.lo),
            hi_exact: ratio_string(&c.hi),
            success_below: to_f64(&c.success_below.0),
            success_above: to_f64(&c.success_above.0),
            success_max_below: to_f64(&c.success_below.1),
            success_max_above: to_f64(&c.success_above.1),
        })
        .collect())
}

/// A run of absorbing rewards over which every start succeeds: `from` and `to` are
/// certified success points (solved exactly); the true ends lie within 1e-6 outside them,
/// or at the scanned range's ends.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DacInterval {
    /// Lowest certified absorbing reward of the run.
    pub from: f64,
    /// Highest certified absorbing reward of the run.
    pub to: f64,
    /// `from`, exactly.
    pub from_exact: String,
    /// `to`, exactly.
    pub to_exact: String,
}

/// DAC's success as a function of its absorbing reward per step, at the run's gamma.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DacScan {
    /// The scanned range, in words.
    pub scanned: String,
    /// Runs of absorbing rewards where every optimal policy succeeds from every start.
    pub success_intervals: Vec<DacInterval>,
    /// The smallest absorbing reward (within 1e-6, from above) at which some start ends in
    /// failure under the canonical optimal policy.
    pub first_failure: Option<f64>,
}

/// Scans DAC's absorbing reward over `[-2R, 2R]` (grid `R/8`, then exact bisection of every
/// change to width 1e-6), and returns the success runs and a failure witness if any.
pub fn dac_scan(prep: &Prepared, opts: &Options) -> Result<(DacScan, Option<Witness>)> {
    let (pair, g) = row_rewards(RewardFn::Dac, opts)?;
    let q = |n: i64, d: i64| BigRational::new(n.into(), d.into());
    let pts: Vec<BigRational> = (-16..=16).map(|k| &opts.scale * q(k, 8)).collect();
    let fm = |r: &BigRational, method: Method| match evaluate_with(
        prep,
        &pair,
        r,
        &opts.gamma,
        g,
        false,
        method,
    ) {
        Ok(e) => (e.success_min.is_one(), !e.mix.failure.is_zero()),
        Err(_) => (false, false),
    };
    let f = |r: &BigRational| fm(r, Method::ExactPolicyCertificate);
    let tol = q(1, 1_000_000);
    let changes = certified_changes(&pts, |r| fm(r, Method::FloatPolicyIteration), f, &tol);
    // Walk the range: a success run starts at the range start or at a change's `hi`, and ends
    // at a change's `lo` or the range end.
    let mut ivs = Vec::new();
    let first = pts[0].clone();
    let last = pts[pts.len() - 1].clone();
    let mut state = f(&first);
    let mut run_from = state.0.then(|| first.clone());
    let mut first_failure = state.1.then(|| first.clone());
    for c in &changes {
        if state.0 && !c.success_above.0 {
            let from = run_from.take().unwrap_or_else(|| first.clone());
            ivs.push((from, c.lo.clone()));
        }
        if !state.0 && c.success_above.0 {
            run_from = Some(c.hi.clone());
        }
        if first_failure.is_none() && c.success_above.1 {
            first_failure = Some(c.hi.clone());
        }
        state = c.success_above;
    }
    if let Some(from) = run_from {
        ivs.push((from, last.clone()));
    }
    // Show the failure a quarter of R past its onset, where it is clear, not a near-tie.
    let witness = match &first_failure {
        Some(r) => {
            let r = (r + &opts.scale * q(1, 4)).min(last.clone());
            evaluate_infinite(prep, &pair, &r, &opts.gamma, g, true)?.witness
        }
        None => None,
    };
    let scan = DacScan {
        scanned: format!("[-2R, 2R] with R = {}", ratio_string(&opts.scale)),
        success_intervals: ivs
            .into_iter()
            .map(|(a, b)| DacInterval {
                from: to_f64(&a),
                to: to_f64(&b),
                from_exact: ratio_string(&a),
                to_exact: ratio_string(&b),
            })
            .collect(),
        first_failure: first_failure.as_ref().map(to_f64),
    };
    Ok((scan, witness))
}

/// One output row: a task and a reward function.
#[derive(Clone, Debug)]
pub struct Row {
    /// Task.
    pub env: EnvKind,
    /// Reward row.
    pub reward: RewardFn,
    /// Distinct initial states of `reset`.
    pub initial_states: usize,
    /// States in the MDP (all components).
    pub states: usize,
    /// The evaluation at the run's gamma.
    pub eval: Evaluation,
    /// DAC's absorbing reward per step used for this row (DAC only).
    pub absorbing: Option<BigRational>,
    /// Verdict changes in gamma (with `--thresholds`).
    pub thresholds: Vec<Threshold>,
    /// DAC only: success as a function of the absorbing reward.
    pub dac: Option<DacScan>,
}

/// The whole report of one verify run.
#[derive(Clone, Debug)]
pub struct Report {
    /// The options it ran with.
    pub opts: Options,
    /// One row per task x reward, tasks outer.
    pub rows: Vec<Row>,
}

/// Runs the analysis.
///
/// # Errors
/// [`Error::Usage`] for a reward without a finite oracle (FAIRL without `--eps`) or an
/// invalid eps.
pub fn run(opts: &Options, progress: impl Fn(&str) + Sync) -> Result<Report> {
    solve::check_gamma(&opts.gamma).map_err(|e| Error::Usage(e.to_string()))?;
    // Rows are independent: every (task, reward) pair is one job, run in parallel and
    // collected in input order, so the report does not depend on the thread count.
    let preps: Vec<Prepared> = opts
        .envs
        .par_iter()
        .map(|&env| {
            progress(&format!("{}: enumerating", env.gym_id()));
            prepare(EnvSpec::new(env, opts.variant), opts.expert)
        })
        .collect();
    let jobs: Vec<(usize, RewardFn)> = (0..opts.envs.len())
        .flat_map(|e| opts.rewards.iter().map(move |&r| (e, r)))
        // FAIRL has no finite oracle; it is analysed only with --eps.
        .filter(|&(_, r)| r != RewardFn::Fairl || opts.eps.is_some())
        .collect();
    let rows: Vec<Result<Row>> = jobs
        .par_iter()
        .map(|&(e, reward)| {
            let (env, prep) = (opts.envs[e], &preps[e]);
            progress(&format!("{}: {}", env.gym_id(), reward.name()));
            let max_steps = EnvSpec::new(env, opts.variant).max_steps();
            let (pair, g) = row_rewards(reward, opts)?;
            let absorbing = absorbing_reward(reward, &pair, opts);
            let eval = match opts.horizon {
                Horizon::Infinite => {
                    evaluate_infinite(prep, &pair, &absorbing, &opts.gamma, g, true)?
                }
                Horizon::Episode => {
                    finite::evaluate(prep, &pair, &absorbing, &opts.gamma, max_steps)
                }
                Horizon::Steps(n) => finite::evaluate(prep, &pair, &absorbing, &opts.gamma, n),
            };
            let thresholds = if opts.thresholds && opts.horizon == Horizon::Infinite {
                find_thresholds(prep, reward, opts)?
            } else {
                Vec::new()
            };
            let dac = match (reward, opts.horizon) {
                (RewardFn::Dac, Horizon::Infinite) => Some(dac_scan(prep, opts)?.0),
                _ => None,
            };
            Ok(Row {
                env,
                reward,
                initial_states: prep.mdp.initial_states,
                states: prep.mdp.n_states(),
                eval,
                absorbing: (reward == RewardFn::Dac).then_some(absorbing),
                thresholds,
                dac,
            })
        })
        .collect();
    Ok(Report {
        opts: opts.clone(),
        rows: rows.into_iter().collect::<Result<Vec<Row>>>()?,
    })
}

/// Parses a discount factor or other rational: a decimal (`0.99`, exact: 99/100) or `a/b`.
pub fn parse_rational(s: &str) -> Option<BigRational> {
    let s = s.trim();
    if let Some((a, b)) = s.split_once('/') {
        let a: BigInt = a.trim().parse().ok()?;
        let b: BigInt = b.trim().parse().ok()?;
        if b.is_zero() {
            return None;
        }
        return Some(BigRational::new(a, b));
    }
    let (neg, body) = match s.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, s.strip_prefix('+').unwrap_or(s)),
    };
    let (int, frac) = body.split_once('.').unwrap_or((body, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    if !int.chars().all(|c| c.is_ascii_digit()) || !frac.chars().all(|c| c.is_ascii_digit()) {
        return None;
    }
    let digits = format!("{int}{frac}");
    let n: BigInt = if digits.is_empty() {
        BigInt::zero()
    } else {
        digits.parse().ok()?
    };
    let d = num_traits::pow(BigInt::from(10), frac.len());
    let q = BigRational::new(n, d);
    Some(if neg { -q } else { q })
}
