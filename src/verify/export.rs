//! The exported model: a task's exact MDP with one reward model per reward row, in Storm's
//! DRN format (see `solve::drn` and `docs/storm.md`).

use num_rational::BigRational;

use super::{absorbing_reward, prepare, row_rewards, Options};
use crate::envs::{EnvKind, EnvSpec};
use crate::error::{Error, Result};
use crate::rational::format;
use crate::solve::drn::{write_drn, DrnModel, RewardModel, MINIGRID_ACTIONS};
use crate::solve::DetMdp;

/// The DRN text of `env` with a reward model per row of `opts.rewards`.
pub fn drn(opts: &Options, env: EnvKind) -> Result<String> {
    let prep = prepare(EnvSpec::new(env, opts.variant), opts.expert);
    let mut per_row: Vec<(String, Vec<DetMdp>, [BigRational; 3])> = Vec::new();
    for &row in &opts.rewards {
        let (pair, _) = row_rewards(row, opts)?;
        let abs = absorbing_reward(row, &pair, opts);
        let dets = prep
            .dets
            .iter()
            .map(|d| {
                let mut d = d.clone();
                d.reward_values = vec![pair.other.clone(), pair.expert.clone()];
                d
            })
            .collect();
        // Storm names may not contain '-' or '+'.
        per_row.push((
            row.name().replace('-', "_"),
            dets,
            [abs.clone(), abs.clone(), abs],
        ));
    }
    let models: Vec<RewardModel> = per_row
        .iter()
        .map(|(n, d, t)| RewardModel {
            name: n,
            components: d,
            terminal_reward: t.clone(),
        })
        .collect();
    let initial: Vec<(usize, u32, BigRational)> = prep
        .mdp
        .components
        .iter()
        .enumerate()
        .flat_map(|(c, comp)| comp.initial.iter().map(move |(s, p)| (c, *s, p.clone())))
        .collect();
    let model = DrnModel {
        components: &prep.dets,
        initial: &initial,
        reward_models: &models,
        action_names: &MINIGRID_ACTIONS,
    };
    let mut out = Vec::new();
    let g = format(&opts.gamma);
    let header = format!(
        "// rewardbias export: {} ({} variant), oracle discriminator R = {}, expert {}\n\
         // check a reward model with Storm: R{{\"{}\"}}max=? [ Cdiscount={} ] (value of the initial state = gamma * mean start value)\n",
        env.gym_id(),
        opts.variant.name(),
        format(&opts.scale),
        opts.expert.name(),
        per_row.first().map_or("positive", |r| r.0.as_str()),
        g
    );
    out.extend_from_slice(header.as_bytes());
    write_drn(&model, &mut out).map_err(|e| Error::Other(format!("export: {e}")))?;
    String::from_utf8(out).map_err(|e| Error::Other(format!("export: {e}")))
}
