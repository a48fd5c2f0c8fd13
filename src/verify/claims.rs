//! The paper's theoretical claims (`docs/protocol.md` §6), checked on the real MDPs.
//!
//! The paper argues with particular deviation families (an alternating loop after `p - 1`
//! expert steps; an early non-expert termination). The optimal policy of the real MDP is the
//! best of *all* policies, so each claim is decided by solving the MDP exactly and reading what
//! the optimal policies do, with a witness trajectory when they contradict the claim.
//!
//! | claim | decided by |
//! |---|---|
//! | 1. positive reward: survival bias iff γ ≥ (√5−1)/2 | the complete, exact set of γ in (0, 1) where the positive row's success changes; confirmed iff it is one change, 1 → 0, exactly at the root of γ² + γ − 1 |
//! | 2. neutral: the loop never beats the expert | the complete set of changes of the neutral row is empty and every start succeeds |
//! | 3. neutral: no early non-expert termination beats the expert | a lemma for every γ (below) whose premises are checked on each MDP by code, plus the exact solve at the run's γ |
//! | 4. negative: may prefer a faster non-goal termination | each discriminator of the negative family (oracle, D = 0.5, eps = 1/4) solved at the run's γ |
//! | 5. DAC: the absorbing reward does not tell terminals apart | the exact windows of absorbing rewards with full success, and a failure witness outside them |
//!
//! **Claim 3's lemma.** With neutral rewards (R on expert actions, −R elsewhere) and terminals
//! worth 0: if every state from which success is reachable has an expert action, every expert
//! action leads to success or to such a state, no other state has one, and every start has one,
//! then following expert actions earns R per step, so V*(s) ≥ 0 wherever an expert action
//! exists and Q*(s, a_E) = R + γ V*(s') ≥ R. A non-expert action into failure has Q = −R, and
//! one into the region where success is unreachable (only −R rewards) has Q ≤ −R; both lose for
//! every γ in (0, 1). So from every start no optimal policy ever leaves the region where
//! success is reachable, in particular never ends in failure.

use num_rational::BigRational;
use num_traits::{One, Zero};
use serde::{Deserialize, Serialize};

use super::{
    evaluate_infinite, gamma_picture, prepare, row_rewards, Evaluation, GammaPicture, Options,
    Prepared, Witness,
};
use crate::envs::{EnvKind, EnvSpec};
use crate::error::{Error, Result};
use crate::mdp::Transition;
use crate::rational::{format, q, to_f64, Gamma};
use crate::rewards::RewardFn;
use crate::solve::step_fn::SuccessRange;
use crate::solve::{DetMdp, Guarantee, Next, TerminalKind};

pub mod command;
mod narrow;
pub use narrow::markdown_narrow;

/// A claim's verdict on one task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The real MDP behaves as the claim says.
    Confirmed,
    /// The real MDP contradicts it; see the witness.
    Refuted,
    /// The task lacks what the claim is about (e.g. no failure terminal).
    NotApplicable,
    /// The model makes the statement true whatever the task (claim 5: one absorbing value
    /// after every terminal).
    HoldsByConstruction,
}

impl Verdict {
    /// `confirmed`, `refuted` or `not applicable`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Confirmed => "confirmed",
            Verdict::Refuted => "refuted",
            Verdict::NotApplicable => "not applicable",
            Verdict::HoldsByConstruction => "holds by construction",
        }
    }
}

/// One claim on one task: one element of `claims --format json`, which `rewardbias report`
/// reads back with this same type.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ClaimRow {
    /// 1..=5, as numbered in `docs/protocol.md` §6.
    pub claim: u8,
    /// gymnasium id.
    pub env: String,
    /// The verdict.
    pub verdict: Verdict,
    /// What the verdict rests on: `proof (premises checked)` (a proof in `proofs/` for every
    /// gamma, its premises checked on this MDP), `exact, every gamma` (a complete parametric
    /// computation in gamma), `exact at gamma = g` / `float at gamma = g` (a computation at the
    /// run's gamma alone), `by construction`.
    pub guarantee: String,
    /// What was measured, in words and numbers.
    pub evidence: String,
    /// The trajectory that shows it, where one exists.
    #[serde(default)]
    pub witness: Option<Witness>,
    /// The `proofs/` file that discusses the claim.
    #[serde(default)]
    pub proof: String,
}

/// The claims, each as the statement that is decided on a task (the paper's wording in
/// `docs/protocol.md` §6).
pub const CLAIMS: [&str; 5] = [
    "positive reward -log(1-D), oracle discriminator, infinite horizon: the optimal success changes exactly once for gamma in (0, 1), from every start succeeding to none, at gamma = (sqrt(5)-1)/2 (the paper: the alternating loop beats the expert iff gamma >= (sqrt(5)-1)/2)",
    "neutral reward log D - log(1-D), oracle discriminator, infinite horizon: every optimal policy succeeds from every start for every gamma in (0, 1) (the paper: the alternating loop never beats the expert)",
    "neutral reward, oracle discriminator, infinite horizon: no optimal policy ends in a failure terminal, for every gamma in (0, 1) (the paper: no early termination with a non-expert last action beats the expert)",
    "negative reward log D, infinite horizon, at the run's gamma: under at least one of the discriminators checked (the oracle, D = 0.5, eps = 1/4) an optimal policy ends in a failure terminal from some start (the paper: an agent may prefer a faster non-goal termination)",
    "DAC: the learned absorbing state pays the same value after every terminal, success or failure (the paper: a learned absorbing reward does not tell terminal states apart); evidence: the exact absorbing-reward windows at the run's gamma",
];

const PROOFS: [&str; 5] = [
    "proofs/claim1-positive-survival.md",
    "proofs/claim2-neutral-loop.md",
    "proofs/claim3-neutral-termination.md",
    "proofs/claim4-negative-termination.md",
    "proofs/claim5-dac-absorbing.md",
];

fn has_failure(prep: &Prepared) -> bool {
    prep.mdp
        .components
        .iter()
        .any(|c| c.next.iter().any(|t| *t == Transition::Failure))
}

fn eval(prep: &Prepared, row: RewardFn, opts: &Options, gamma: &Gamma) -> Result<Evaluation> {
    let (pair, g) = row_rewards(row, opts)?;
    let abs = super::absorbing_reward(row, &pair, opts);
    evaluate_infinite(prep, &pair, &abs, gamma, g, true)
}

/// A confirmed-or-refuted row of `claim` on `prep`'s task.
fn decided(
    claim: u8,
    prep: &Prepared,
    confirmed: bool,
    guarantee: &'static str,
    evidence: String,
    witness: Option<Witness>,
) -> ClaimRow {
    ClaimRow {
        claim,
        env: prep.mdp.spec.kind.gym_id().to_string(),
        verdict: if confirmed {
            Verdict::Confirmed
        } else {
            Verdict::Refuted
        },
        guarantee: guarantee.to_string(),
        evidence,
        witness,
        proof: PROOFS[claim as usize - 1].to_string(),
    }
}

fn not_applicable(claim: u8, prep: &Prepared, why: &str) -> ClaimRow {
    ClaimRow {
        claim,
        env: prep.mdp.spec.kind.gym_id().to_string(),
        verdict: Verdict::NotApplicable,
        guarantee: "exact".to_string(),
        evidence: why.to_string(),
        witness: None,
        proof: PROOFS[claim as usize - 1].to_string(),
    }
}

/// The guarantee of a complete parametric computation in gamma.
const EVERY_GAMMA: &str = "exact, every gamma";

const NO_FAILURE: &str = "the task has no failure terminal (success is its only way to end)";

/// The row's complete picture in gamma, with oracle rewards (terminals worth 0).
fn picture(prep: &Prepared, row: RewardFn, opts: &Options) -> Result<GammaPicture> {
    let (pair, _) = row_rewards(row, opts)?;
    gamma_picture(prep, &pair, &BigRational::zero())
}

/// The changes in words: `0.618033988750 (root of -1 + g + g^2): success 1 -> 0`.
fn describe(p: &GammaPicture) -> String {
    let range = |r: &super::param::Success| {
        if r.min_exact == r.max_exact {
            r.min_exact.clone()
        } else {
            format!("{}..{}", r.min_exact, r.max_exact)
        }
    };
    let changes = if p.thresholds.is_empty() {
        "no change of the success in (0, 1)".to_string()
    } else {
        let list: Vec<String> = p
            .thresholds
            .iter()
            .map(|t| {
                format!(
                    "gamma* = {}{}: success {} -> {}",
                    t.decimal,
                    if t.is_paper_threshold {
                        " (= (sqrt5-1)/2)"
                    } else {
                        ""
                    },
                    range(&t.success_below),
                    range(&t.success_above)
                )
            })
            .collect();
        format!(
            "{} change(s) in (0, 1), complete: {}",
            p.thresholds.len(),
            list.join("; ")
        )
    };
    let b = &p.blackwell;
    let bw = if b.success_min_exact == b.success_max_exact {
        b.success_min_exact.clone()
    } else {
        format!("{}..{}", b.success_min_exact, b.success_max_exact)
    };
    format!("{changes}; Blackwell (every gamma above the last change): success {bw}")
}

/// A rational strictly inside piece `i` of the picture (between thresholds `i - 1` and `i`).
fn inside_piece(p: &GammaPicture, i: usize) -> BigRational {
    let lo = if i == 0 {
        BigRational::zero()
    } else {
        crate::rational::parse(&p.thresholds[i - 1].interval[1]).expect("our own output")
    };
    let hi = if i == p.thresholds.len() {
        BigRational::one()
    } else {
        crate::rational::parse(&p.thresholds[i].interval[0]).expect("our own output")
    };
    (lo + hi) / q(2, 1)
}

fn claim1(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    let p = picture(prep, RewardFn::Positive, opts)?;
    let all = |v: &SuccessRange, x: bool| {
        if x {
            v.min.is_one()
        } else {
            v.max.is_zero()
        }
    };
    let ok = p.thresholds.len() == 1
        && p.thresholds[0].is_paper_threshold
        && all(&p.step.between[0], true)
        && all(&p.step.between[1], false);
    let mut witness = None;
    let mut evidence = describe(&p);
    if !ok {
        // The first open interval of gamma where success differs from the claim's prediction
        // (1 below the golden ratio, 0 above), at a rational inside it on the wrong side.
        let golden = crate::solve::thresholds::beats_golden;
        let bad = (0..p.step.between.len()).find_map(|i| {
            let x = inside_piece(&p, i);
            let v = &p.step.between[i];
            (!all(v, !golden(&x))).then_some((x, v.clone()))
        });
        if let Some((x, v)) = bad {
            let g = Gamma::new(x).map_err(|e| Error::Other(format!("claim 1: {e}")))?;
            evidence = format!(
                "{evidence}; at gamma = {:.6} the paper predicts success {} but every optimal policy succeeds from {:.3} of starts and the best from {:.3}",
                to_f64(&g),
                if golden(&g) { 0 } else { 1 },
                to_f64(&v.min),
                to_f64(&v.max)
            );
            witness = eval(prep, RewardFn::Positive, opts, &g)?.witness;
        }
    }
    Ok(decided(1, prep, ok, EVERY_GAMMA, evidence, witness))
}

fn claim2(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    let p = picture(prep, RewardFn::Neutral, opts)?;
    let ok = p.thresholds.is_empty() && p.step.between[0].min.is_one();
    let witness = if ok {
        None
    } else {
        let x = inside_piece(
            &p,
            p.step
                .between
                .iter()
                .position(|v| !v.min.is_one())
                .unwrap_or(0),
        );
        let g = Gamma::new(x).map_err(|e| Error::Other(format!("claim 2: {e}")))?;
        eval(prep, RewardFn::Neutral, opts, &g)?.witness
    };
    Ok(decided(2, prep, ok, EVERY_GAMMA, describe(&p), witness))
}

/// Success-reachability per state: some path of actions reaches the success terminal.
fn success_reachable(d: &DetMdp) -> Vec<bool> {
    let n = d.n_states;
    let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut ok = vec![false; n];
    let mut stack = Vec::new();
    for s in 0..n {
        for a in 0..d.n_actions {
            match d.next(s, a) {
                Next::State(j) => preds[j as usize].push(s as u32),
                Next::Terminal(TerminalKind::Success) if !ok[s] => {
                    ok[s] = true;
                    stack.push(s);
                }
                Next::Terminal(_) => {}
            }
        }
    }
    while let Some(s) = stack.pop() {
        for &p in &preds[s] {
            if !ok[p as usize] {
                ok[p as usize] = true;
                stack.push(p as usize);
            }
        }
    }
    ok
}

/// The first premise of claim 3's lemma that fails on a component, in words.
fn lemma3_violation(d: &DetMdp, initial: &[(u32, BigRational)]) -> Option<String> {
    let reach = success_reachable(d);
    for s in 0..d.n_states {
        let has = d.expert[s] != 0;
        if has != reach[s] {
            return Some(format!(
                "state {s}: success {} reachable but it {} an expert action",
                if reach[s] { "is" } else { "is not" },
                if has { "has" } else { "lacks" }
            ));
        }
        for a in 0..d.n_actions {
            if d.expert[s] >> a & 1 == 0 {
                continue;
            }
            match d.next(s, a) {
                Next::Terminal(TerminalKind::Success) => {}
                Next::State(j) if d.expert[j as usize] != 0 => {}
                _ => {
                    return Some(format!(
                        "state {s}: expert action {a} leads neither to success nor to a state with an expert action"
                    ))
                }
            }
        }
    }
    initial
        .iter()
        .find(|(s, _)| d.expert[*s as usize] == 0)
        .map(|(s, _)| format!("initial state {s} has no expert action"))
}

fn claim3(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    if !has_failure(prep) {
        return Ok(not_applicable(3, prep, NO_FAILURE));
    }
    let violation = prep
        .dets
        .iter()
        .zip(&prep.mdp.components)
        .enumerate()
        .find_map(|(i, (d, c))| {
            lemma3_violation(d, &c.initial).map(|v| format!("component {i}, {v}"))
        });
    let at_run = eval(prep, RewardFn::Neutral, opts, &opts.gamma)?;
    let ok = violation.is_none() && at_run.mix.failure.is_zero();
    let evidence = match &violation {
        None => format!(
            "proved for every gamma in (0, 1): the lemma's premises hold on all {} components (an expert action exactly where success is reachable, each leading to success or to a state with one, every start with one); at gamma = {} the exact solve agrees: {:.3} of starts end in failure",
            prep.dets.len(),
            format(&opts.gamma),
            to_f64(&at_run.mix.failure)
        ),
        Some(v) => format!(
            "the lemma does not apply ({v}); at gamma = {}: {:.3} of starts end in failure",
            format(&opts.gamma),
            to_f64(&at_run.mix.failure)
        ),
    };
    let witness = if ok { None } else { at_run.witness };
    let mut row = decided(3, prep, ok, "exact", evidence, witness);
    row.guarantee = match violation {
        None => "proof (premises checked)".to_string(),
        Some(_) => format!("exact at gamma = {}", format(&opts.gamma)),
    };
    Ok(row)
}

fn claim4(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    if !has_failure(prep) {
        return Ok(not_applicable(4, prep, NO_FAILURE));
    }
    // The negative family at the run's gamma (the paper's): the oracle, D = 0.5 everywhere, and
    // an imperfect discriminator.
    let families: [(&str, RewardFn, Option<BigRational>); 3] = [
        ("the oracle (0 / -R)", RewardFn::Negative, None),
        ("D = 0.5", RewardFn::ConstNegative, None),
        ("eps = 1/4", RewardFn::Negative, Some(q(1, 4))),
    ];
    let (mut yes, mut no, mut notes) = (Vec::new(), Vec::new(), Vec::new());
    let mut witness = None;
    let mut guarantee = "exact";
    for (name, row, e) in families {
        let mut o = opts.clone();
        o.eps = e;
        let (pair, g) = row_rewards(row, &o)?;
        let ev = evaluate_infinite(prep, &pair, &BigRational::zero(), &opts.gamma, g, true)?;
        let fails = !ev.mix.failure.is_zero();
        let exactness = if g == Guarantee::Exact {
            "exact"
        } else {
            "exact for its f64 rewards"
        };
        notes.push(format!(
            "{name}: {:.3} of starts end in failure ({exactness})",
            to_f64(&ev.mix.failure)
        ));
        if fails {
            yes.push(name);
            if witness.is_none() {
                witness = ev.witness.filter(|w| w.end == "failure");
                if g != Guarantee::Exact {
                    guarantee = "float";
                }
            }
        } else {
            no.push(name);
        }
    }
    let label = match (yes.is_empty(), no.is_empty()) {
        (false, false) => format!(
            "confirmed for {}, false under {}",
            yes.join(" / for "),
            no.join(", ")
        ),
        (false, true) => "confirmed for every discriminator checked".to_string(),
        _ => "false for every discriminator checked".to_string(),
    };
    let evidence = format!(
        "{label}; at gamma = {}: {}",
        format(&opts.gamma),
        notes.join("; ")
    );
    let mut row = decided(4, prep, !yes.is_empty(), guarantee, evidence, witness);
    row.guarantee = format!("{guarantee} at gamma = {}", format(&opts.gamma));
    Ok(row)
}

fn claim5(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    let (pair, g) = row_rewards(RewardFn::Dac, opts)?;
    let scan = super::dac_windows(prep, &pair, &opts.gamma)?;
    let ivs = if scan.success_windows.is_empty() {
        "none".to_string()
    } else {
        scan.success_windows
            .iter()
            .map(|w| w.text(None))
            .collect::<Vec<_>>()
            .join(" ")
    };
    // A failure witness just outside a window (a quarter of R past its end, clear of the tie),
    // or at +-2R when nothing succeeds everywhere.
    let quarter = &opts.scale * q(1, 4);
    let mut candidates = Vec::new();
    for w in &scan.windows {
        if let Some(h) = &w.hi {
            candidates.push(h + &quarter);
        }
        if let Some(l) = &w.lo {
            candidates.push(l - &quarter);
        }
    }
    candidates.push(&opts.scale * q(2, 1));
    candidates.push(&opts.scale * q(-2, 1));
    let mut failure = None;
    for r in candidates {
        let ev = evaluate_infinite(prep, &pair, &r, &opts.gamma, g, true)?;
        if !ev.mix.failure.is_zero() {
            failure = Some((r, ev));
            break;
        }
    }
    let evidence = format!(
        "the model gives every terminal, success or failure, the same absorbing value r_abs/(1-gamma), so the claim holds by construction here; at gamma = {}, over every real r_abs, every start succeeds exactly for r_abs in {ivs}{}",
        format(&opts.gamma),
        failure.as_ref().map_or(String::new(), |(r, ev)| format!(
            "; at r_abs = {}: {:.3} of starts end in failure",
            format(r),
            to_f64(&ev.mix.failure)
        ))
    );
    let evidence = if has_failure(prep) {
        evidence
    } else {
        format!("{NO_FAILURE}; {evidence}")
    };
    let witness = failure.and_then(|(_, ev)| ev.witness.filter(|w| w.end == "failure"));
    let mut row = decided(5, prep, true, "by construction", evidence, witness);
    row.verdict = Verdict::HoldsByConstruction;
    Ok(row)
}

/// Every claim on every task of `opts.envs`.
pub fn check_all(opts: &Options, mut progress: impl FnMut(&str)) -> Result<Vec<ClaimRow>> {
    let mut rows = Vec::new();
    for &env in &opts.envs {
        progress(env.gym_id());
        let prep = prepare(EnvSpec::new(env, opts.variant), opts.expert);
        rows.push(claim1(&prep, opts)?);
        rows.push(claim2(&prep, opts)?);
        rows.push(claim3(&prep, opts)?);
        rows.push(claim4(&prep, opts)?);
        rows.push(claim5(&prep, opts)?);
    }
    Ok(rows)
}

/// The claims table in Markdown, one line per claim and task with every column (`claims
/// --wide`; the default is [`markdown_narrow`]).
pub fn markdown(rows: &[ClaimRow], opts: &Options) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "Variant `{}`, oracle discriminator with R = {}, expert `{}`, checks at gamma = {} unless stated.\n\n",
        opts.variant.name(),
        format(&opts.scale),
        opts.expert.name(),
        format(&opts.gamma)
    ));
    for (i, c) in CLAIMS.iter().enumerate() {
        s.push_str(&format!("{}. {c}\n", i + 1));
    }
    s.push_str(
        "\n| claim | env | verdict | guarantee | evidence | witness |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let w = r.witness.as_ref().map_or("—".to_string(), |w| {
            format!(
                "{} after `{}` (return {:.4} vs expert {:.4})",
                w.end,
                w.actions_text(),
                w.witness_return,
                w.expert_return
            )
        });
        s.push_str(&format!(
            "| {} | {} | **{}** | {} | {} | {} |\n",
            r.claim,
            r.env
                .trim_start_matches("MiniGrid-")
                .trim_end_matches("-v0"),
            r.verdict.name(),
            r.guarantee,
            r.evidence,
            w
        ));
    }
    s
}

/// The rows as `claims --format json` writes them (read back by `rewardbias report`).
pub fn json(rows: &[ClaimRow]) -> String {
    serde_json::to_string_pretty(rows).expect("rows serialise") + "\n"
}

/// Which tasks have a failure terminal (for documentation and tests).
pub fn failure_tasks(opts: &Options) -> Vec<EnvKind> {
    opts.envs
        .iter()
        .copied()
        .filter(|&k| has_failure(&prepare(EnvSpec::new(k, opts.variant), opts.expert)))
        .collect()
}
