//! The paper's theoretical claims (`docs/protocol.md` §6), checked on the real MDPs.
//!
//! The paper argues with particular deviation families (an alternating loop after `p - 1`
//! expert steps; an early non-expert termination). The optimal policy of the real MDP is the
//! best of *all* policies, so each claim is decided by solving the MDP exactly and reading what
//! the optimal policies do, with a witness trajectory when they contradict the claim.
//!
//! | claim | decided by |
//! |---|---|
//! | 1. positive reward: survival bias iff γ ≥ (√5−1)/2 | every γ where the positive row's success changes; confirmed iff the only change is 1 → 0 inside an interval containing (√5−1)/2 |
//! | 2. neutral: the loop never beats the expert | the neutral row succeeds from every initial state at every γ searched |
//! | 3. neutral: no early non-expert termination beats the expert | no optimal policy of the neutral row ends in failure, at the γ values checked |
//! | 4. negative: may prefer a faster non-goal termination | some discriminator of the negative family (oracle, D = 0.5, or imperfect) makes failure optimal |
//! | 5. DAC: the absorbing reward does not tell terminals apart | some absorbing reward makes the optimal policy end in failure, while the success interval shows what it would take |

use num_rational::BigRational;
use num_traits::{One, Zero};
use serde::{Deserialize, Serialize};

use super::{
    evaluate_infinite, prepare, row_rewards, verdict_thresholds, Evaluation, Options, Prepared,
    Threshold, Witness,
};
use crate::envs::{EnvKind, EnvSpec};
use crate::error::{Error, Result};
use crate::mdp::Transition;
use crate::rational::{format, q, to_f64, Gamma};
use crate::rewards::{RewardFn, RewardPair};
use crate::solve::Guarantee;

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
}

impl Verdict {
    /// `confirmed`, `refuted` or `not applicable`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Confirmed => "confirmed",
            Verdict::Refuted => "refuted",
            Verdict::NotApplicable => "not applicable",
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
    /// `exact` when every solve behind the verdict was certified.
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

/// Short statements of the claims.
pub const CLAIMS: [&str; 5] = [
    "positive reward -log(1-D): the alternating loop beats the expert iff gamma >= (sqrt(5)-1)/2",
    "neutral reward log D - log(1-D): the alternating loop never beats the expert",
    "neutral reward: no early termination with a non-expert last action beats the expert",
    "negative reward log D: an agent may prefer a faster non-goal termination",
    "DAC: a learned absorbing reward does not tell terminal states apart",
];

const PROOFS: [&str; 5] = [
    "proofs/claim1-positive-survival.md",
    "proofs/claim2-neutral-loop.md",
    "proofs/claim3-neutral-termination.md",
    "proofs/claim4-negative-termination.md",
    "proofs/claim5-dac-absorbing.md",
];

/// The γ values at which the termination claims are checked: a spread over (0, 1) and the
/// values practitioners use.
fn check_gammas(run: &Gamma) -> Vec<Gamma> {
    let fixed = (1..10)
        .map(|k| q(k, 10))
        .chain([q(95, 100), q(99, 100), q(999, 1000)]);
    let mut v: Vec<Gamma> = fixed
        .map(|g| Gamma::new(g).expect("constants in (0, 1)"))
        .collect();
    v.push(run.clone());
    v.sort();
    v.dedup();
    v
}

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

fn describe(t: &[Threshold]) -> String {
    if t.is_empty() {
        return "no change of the verdict in (0, 1)".into();
    }
    t.iter()
        .map(|t| {
            format!(
                "success {:.3}->{:.3} at gamma in [{:.7}, {:.7}]",
                t.success_below, t.success_above, t.lo, t.hi
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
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

fn claim1(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    let t = verdict_thresholds(prep, RewardFn::Positive, opts)?;
    let golden_in = |c: &Threshold| {
        let lo = crate::rational::parse(&c.lo_exact).expect("our own output");
        let hi = crate::rational::parse(&c.hi_exact).expect("our own output");
        !crate::solve::thresholds::beats_golden(&lo) && crate::solve::thresholds::beats_golden(&hi)
    };
    let ok = t.len() == 1
        && golden_in(&t[0])
        && t[0].success_below == 1.0
        && t[0].success_max_above == 0.0;
    let mut witness = None;
    if !ok {
        // Show the behaviour at a gamma where it contradicts the claim: just above the first
        // change if that lies below the golden ratio, else just below the golden ratio.
        let g = match t.first() {
            Some(c) if c.hi < crate::solve::golden_threshold() => {
                // Halfway between the measured change and the paper's threshold, so the
                // witness's advantage over the expert is visible, not a near-tie.
                let hi = crate::rational::parse(&c.hi_exact).expect("our own output");
                (hi + q(618, 1000)) / q(2, 1)
            }
            _ => q(6180, 10000),
        };
        let g = Gamma::new(g).map_err(|e| Error::Other(format!("claim 1: {e}")))?;
        witness = eval(prep, RewardFn::Positive, opts, &g)?.witness;
    }
    let evidence = format!(
        "{} (paper: {:.7})",
        describe(&t),
        crate::solve::golden_threshold()
    );
    Ok(decided(1, prep, ok, "exact", evidence, witness))
}

fn claim2(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    let t = verdict_thresholds(prep, RewardFn::Neutral, opts)?;
    let at_run = eval(prep, RewardFn::Neutral, opts, &opts.gamma)?;
    let ok = t.is_empty() && at_run.success_min.is_one();
    let evidence = format!(
        "{}; at gamma = {}: success {:.3}, loops {:.3}",
        describe(&t),
        format(&opts.gamma),
        to_f64(&at_run.success_min),
        to_f64(&at_run.mix.looping)
    );
    let witness = if ok { None } else { at_run.witness };
    Ok(decided(2, prep, ok, "exact", evidence, witness))
}

/// The first γ of `gammas` at which the row's canonical optimal policy ends in failure.
fn first_failure(
    prep: &Prepared,
    pair: &RewardPair<BigRational>,
    absorbing: &BigRational,
    gammas: &[Gamma],
    g: Guarantee,
) -> Result<Option<(Gamma, Evaluation)>> {
    for gamma in gammas {
        let e = evaluate_infinite(prep, pair, absorbing, gamma, g, false)?;
        if !e.mix.failure.is_zero() {
            // Recompute with the witness of a failing start.
            let mut w = evaluate_infinite(prep, pair, absorbing, gamma, g, true)?;
            if w.witness.as_ref().is_some_and(|x| x.end != "failure") {
                // The first non-success start loops; keep the numbers, drop the misleading
                // witness (the failure mix is the evidence).
                w.witness = None;
            }
            return Ok(Some((gamma.clone(), w)));
        }
    }
    Ok(None)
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

const NO_FAILURE: &str = "the task has no failure terminal (success is its only way to end)";

fn claim3(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    if !has_failure(prep) {
        return Ok(not_applicable(3, prep, NO_FAILURE));
    }
    let (pair, g) = row_rewards(RewardFn::Neutral, opts)?;
    let gammas = check_gammas(&opts.gamma);
    let found = first_failure(prep, &pair, &BigRational::zero(), &gammas, g)?;
    let row = |verdict, evidence, witness| {
        decided(
            3,
            prep,
            verdict == Verdict::Confirmed,
            "exact",
            evidence,
            witness,
        )
    };
    Ok(match found {
        None => row(
            Verdict::Confirmed,
            format!(
                "no optimal policy ends in failure at gamma in {{{}}}",
                list(&gammas)
            ),
            None,
        ),
        Some((gamma, e)) => row(
            Verdict::Refuted,
            format!(
                "at gamma = {}: {:.3} of starts end in failure",
                format(&gamma),
                to_f64(&e.mix.failure)
            ),
            e.witness,
        ),
    })
}

fn list(g: &[Gamma]) -> String {
    g.iter().map(|g| format(g)).collect::<Vec<_>>().join(", ")
}

fn claim4(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    if !has_failure(prep) {
        return Ok(not_applicable(4, prep, NO_FAILURE));
    }
    let gammas = check_gammas(&opts.gamma);
    let mut notes = Vec::new();
    let mut witness = None;
    let mut confirmed = false;
    // The negative family: the oracle, D = 0.5 everywhere, and an imperfect discriminator.
    let eps = q(1, 4);
    let families: [(&str, RewardFn, Option<BigRational>); 3] = [
        ("oracle log D (0 / -R)", RewardFn::Negative, None),
        ("log 0.5 (D = 0.5)", RewardFn::ConstNegative, None),
        ("log D with eps = 1/4", RewardFn::Negative, Some(eps)),
    ];
    let mut guarantee = "exact";
    let mut confirmed_exactly = false;
    for (name, row, e) in families {
        let mut o = opts.clone();
        o.eps = e;
        let (pair, g) = row_rewards(row, &o)?;
        if g != Guarantee::Exact {
            guarantee = "float";
        }
        match first_failure(prep, &pair, &BigRational::zero(), &gammas, g)? {
            None => notes.push(format!("{name}: never ends in failure")),
            Some((gamma, ev)) => {
                confirmed = true;
                confirmed_exactly |= g == Guarantee::Exact;
                notes.push(format!(
                    "{name}: {:.3} of starts end in failure at gamma = {}",
                    to_f64(&ev.mix.failure),
                    format(&gamma)
                ));
                if witness.is_none() {
                    witness = ev.witness;
                }
            }
        }
    }
    let guarantee = if confirmed_exactly {
        "exact"
    } else {
        guarantee
    };
    Ok(decided(
        4,
        prep,
        confirmed,
        guarantee,
        notes.join("; "),
        witness,
    ))
}

fn claim5(prep: &Prepared, opts: &Options) -> Result<ClaimRow> {
    let (scan, witness) = super::dac_scan(prep, opts)?;
    let ivs = if scan.success_intervals.is_empty() {
        "none".to_string()
    } else {
        scan.success_intervals
            .iter()
            .map(|i| format!("[{:.6}, {:.6}]", i.from, i.to))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let evidence = format!(
        "at gamma = {}, absorbing reward per step scanned over {}: every start succeeds for r_abs in {}; first failure at r_abs = {}",
        format(&opts.gamma),
        scan.scanned,
        ivs,
        scan.first_failure.map_or("none".to_string(), |f| format!("{f:.6}"))
    );
    if !has_failure(prep) {
        let mut r = not_applicable(5, prep, NO_FAILURE);
        r.evidence = format!("{NO_FAILURE}; {evidence}");
        return Ok(r);
    }
    let confirmed = scan.first_failure.is_some();
    Ok(decided(5, prep, confirmed, "exact", evidence, witness))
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

/// The claims table in Markdown (for RESULTS.md).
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
