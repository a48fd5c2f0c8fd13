//! `verify --reward-table`: the rows solved exactly under a user's per-pair table instead of
//! the oracle, reported in the same shapes (the guarantee is the table's: `exact` for kind
//! `reward`, `exact-for-doubles` for `d` and `logit`).
//!
//! The work is [`crate::rewards::table`] (reading, conversion) and
//! [`crate::pairsolve::per_pair`] (the solve over un-merged layouts); this file only turns the
//! answer into a verify [`Row`].
//!
//! # Complexity
//! One enumeration of the task's pairs, one read of the table, then per row O(n_pairs)
//! conversion plus one exact solve and one parametric analysis per distinct (component, reward
//! vector).

use super::evaluate::{action_names, state_json};
use super::options::{Options, TableSource};
use super::param::picture_of;
use super::prepare::{absorbing_reward, row_rewards};
use super::{Evaluation, Row, Witness};
use crate::envs::{EnvKind, EnvSpec};
use crate::error::{Error, Result};
use crate::mdp::pairs::Pairs;
use crate::pairsolve::per_pair::{self, PairWitness};
use crate::pairsolve::per_pair_gamma;
use crate::rational::{format, to_f64};
use crate::rewards::table::{read_lines, table_rewards};
use crate::solve::Guarantee;

/// Distinct rewards up to which a table's thresholds are computed by default.
pub const MAX_DEFAULT_VALUES: usize = 16;

/// Whether a table's thresholds in gamma are computed without `--thresholds`: when its
/// parametric analysis costs about what an oracle row's does, i.e. the table is colour-blind
/// (one problem per merged component, as the oracle's) with at most [`MAX_DEFAULT_VALUES`]
/// distinct rewards. A learned `D` is neither: every raw layout is its own problem and every
/// pair its own reward, and the analysis, still exact and complete, then takes minutes and
/// gigabytes on the largest task (README, performance table).
pub fn thresholds_by_default(distinct_rewards: usize, problems: usize, pairs: &Pairs) -> bool {
    distinct_rewards <= MAX_DEFAULT_VALUES && problems <= pairs.mdp.components.len()
}

/// The rows of `opts` for one task under `src`.
///
/// # Errors
/// The table's own errors (file, line, field, fix); a solver refusal as [`Error::Other`].
pub fn rows(opts: &Options, env: EnvKind, src: &TableSource) -> Result<Vec<Row>> {
    let spec = EnvSpec::new(env, opts.variant);
    // The table is read, and the first row's rewards formed, while the pairs are enumerated:
    // a table of this task has one line per pair, ids 0..n, so it is checked against its own
    // line count first and against the task's once the pairs are known. (Later rows are
    // formed one at a time: a row's exact rewards take about 60 MB on GoToDoor.)
    let (pairs, read) = rayon::join(
        || Pairs::build(spec),
        || {
            read_lines(&src.path, src.kind).map(|lines| match lines.dense() {
                Ok(t) => {
                    let first = opts.rewards.first().map(|&r| table_rewards(&t, r));
                    Ok((t, first))
                }
                Err(lines) => Err(lines),
            })
        },
    );
    let (table, mut first) = match read? {
        Ok((t, first)) if t.values.len() == pairs.n_pairs() => (t, first),
        Ok((t, _)) => (t.into_lines().validate(pairs.n_pairs())?, None),
        Err(lines) => (lines.validate(pairs.n_pairs())?, None),
    };
    opts.rewards
        .iter()
        .map(|&reward| {
            let rewards = match first.take() {
                Some(formed) => formed?,
                None => table_rewards(&table, reward)?,
            };
            // DAC's absorbing reward is not a pair's: the same default as the oracle rows.
            let absorbing = reward
                .absorbing()
                .then(|| row_rewards(reward, opts).map(|(p, _)| absorbing_reward(reward, &p, opts)))
                .transpose()?;
            let failed = |e: per_pair::PairSolveError| Error::Other(format!("{}: {e}", src.path.display()));
            let ev = per_pair::evaluate(&pairs, &rewards, &opts.gamma, absorbing.as_ref())
                .map_err(failed)?;
            // The certified solve already counted the distinct problems.
            let problems = ev.solves;
            let by_default = thresholds_by_default(rewards.values.len(), problems, &pairs);
            let (picture, thresholds_skipped) = if by_default || src.thresholds {
                let step =
                    per_pair_gamma::success_in_gamma(&pairs, &rewards, absorbing.as_ref())
                        .map_err(failed)?;
                // Two independent exact answers at the given gamma must agree.
                let at = step.value_at(&opts.gamma);
                if at.min != ev.success_min || at.max != ev.success_max {
                    return Err(Error::Other(format!(
                        "{} / {}: the parametric analysis and the certified solver disagree at gamma = {} under {} (a bug)",
                        env.gym_id(),
                        reward.name(),
                        format(&opts.gamma),
                        src.path.display()
                    )));
                }
                (Some(picture_of(step)), None)
            } else {
                let why = format!(
                    "not computed by default: {} distinct rewards over {problems} layout problems (more than {MAX_DEFAULT_VALUES} rewards or not colour-blind); --thresholds computes them exactly (slow on large tasks)",
                    rewards.values.len()
                );
                (None, Some(why))
            };
            Ok(Row {
                env,
                reward,
                initial_states: pairs.mdp.initial_states,
                states: pairs.n_states(),
                eval: Evaluation {
                    success_min: ev.success_min,
                    success_max: ev.success_max,
                    mix: ev.mix,
                    guarantee: Guarantee::Exact,
                    witness: ev.witness.map(|w| witness(&pairs, spec, &w)),
                    value: ev.value,
                },
                absorbing,
                picture,
                dac: None,
                guarantee_tag: Some(rewards.guarantee.name()),
                thresholds_skipped,
                equilibrium: None,
                env_name: None,
            })
        })
        .collect()
}

fn witness(pairs: &Pairs, spec: EnvSpec, w: &PairWitness) -> Witness {
    let p = &w.path;
    Witness {
        component: p.component,
        initial_state: state_json(spec, &pairs.states[p.state as usize]),
        probability: format(&p.probability),
        actions: action_names(&p.actions),
        cycle_start: p.cycle_start,
        end: p.end.to_string(),
        witness_return: to_f64(&w.witness_return),
        witness_return_exact: Some(format(&w.witness_return)),
        expert_actions: action_names(&w.expert_actions),
        expert_return: to_f64(&w.expert_return),
        expert_return_exact: Some(format(&w.expert_return)),
        trajectory_probability: None,
        states: None,
    }
}
