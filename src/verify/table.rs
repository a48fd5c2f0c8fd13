//! `verify --reward-table`: the rows solved exactly under a user's per-pair table instead of
//! the oracle, reported in the same shapes (the guarantee is the table's: `exact` for kind
//! `reward`, `exact-for-doubles` for `d` and `logit`).
//!
//! The work is [`crate::rewards::table`] (reading, conversion) and
//! [`crate::solve::per_pair`] (the solve over un-merged layouts); this file only turns the
//! answer into a verify [`Row`].
//!
//! # Complexity
//! One enumeration of the task's pairs, one read of the table, then per row O(n_pairs)
//! conversion plus one exact solve per distinct (component, reward vector).

use super::evaluate::{action_names, state_json};
use super::options::{Options, TableSource};
use super::prepare::{absorbing_reward, row_rewards};
use super::{Evaluation, Row, Witness};
use crate::envs::{EnvKind, EnvSpec};
use crate::error::{Error, Result};
use crate::mdp::pairs::Pairs;
use crate::rational::{format, to_f64};
use crate::rewards::table::{read_table, table_rewards};
use crate::solve::per_pair::{self, PairWitness};
use crate::solve::Guarantee;

/// The rows of `opts` for one task under `src`.
///
/// # Errors
/// The table's own errors (file, line, field, fix); a solver refusal as [`Error::Other`].
pub fn rows(opts: &Options, env: EnvKind, src: &TableSource) -> Result<Vec<Row>> {
    let spec = EnvSpec::new(env, opts.variant);
    let pairs = Pairs::build(spec);
    let table = read_table(&src.path, src.kind, pairs.n_pairs())?;
    opts.rewards
        .iter()
        .map(|&reward| {
            let rewards = table_rewards(&table, reward)?;
            // DAC's absorbing reward is not a pair's: the same default as the oracle rows.
            let absorbing = reward
                .absorbing()
                .then(|| row_rewards(reward, opts).map(|(p, _)| absorbing_reward(reward, &p, opts)))
                .transpose()?;
            let ev = per_pair::evaluate(&pairs, &rewards, &opts.gamma, absorbing.as_ref())
                .map_err(|e| Error::Other(format!("{}: {e}", src.path.display())))?;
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
                picture: None,
                dac: None,
                guarantee_tag: Some(rewards.guarantee.name()),
            })
        })
        .collect()
}

fn witness(pairs: &Pairs, spec: EnvSpec, w: &PairWitness) -> Witness {
    Witness {
        component: w.component,
        initial_state: state_json(spec, &pairs.states[w.state as usize]),
        probability: format(&w.probability),
        actions: action_names(&w.actions),
        cycle_start: w.cycle_start,
        end: w.end.to_string(),
        witness_return: to_f64(&w.witness_return),
        witness_return_exact: Some(format(&w.witness_return)),
        expert_actions: action_names(&w.expert_actions),
        expert_return: to_f64(&w.expert_return),
        expert_return_exact: Some(format(&w.expert_return)),
    }
}
