//! The exported model: a task's exact MDP with one reward model per reward row, in Storm's
//! DRN format (see `solve::drn` and `docs/storm.md`), and optionally a side file with
//! rewardbias's exact optimal value of every initial state of that file, per reward model, for
//! a checker that compares state by state (`tests/python/test_storm.py`).
//!
//! # Complexity
//! The file: O(states * actions * rows). The values: one certified exact solve per row and
//! component (what `verify` runs at one gamma), rows and components in parallel.

pub mod command;

use std::collections::BTreeMap;

use num_rational::BigRational;
use rayon::prelude::*;

use super::evaluate::terminal_values;
use super::{absorbing_reward, prepare, row_rewards, Options};
use crate::envs::{EnvKind, EnvSpec};
use crate::error::{Error, Result};
use crate::rational::format;
use crate::rewards::RewardFn;
use crate::solve::drn::{
    merged_initial, state_offsets, write_drn, DrnModel, RewardModel, MINIGRID_ACTIONS,
};
use crate::solve::{self, DetMdp, Guarantee, Method};

/// What `export` writes: the DRN text and, when asked for, the values side file (JSON).
pub struct Exported {
    /// The DRN file.
    pub drn: String,
    /// The side file (see [`export`]).
    pub values: Option<String>,
}

/// The DRN text of `env` with a reward model per row of `opts.rewards`.
pub fn drn(opts: &Options, env: EnvKind) -> Result<String> {
    Ok(export(opts, env, false)?.drn)
}

/// [`drn`], and with `with_values` the side file: per reward model (file order), the exact
/// optimal value at `opts.gamma` of every initial DRN state (the targets of state 0's `start`
/// action, with their probabilities), and their probability-weighted sum, which is `verify`'s
/// `initial_value_exact` for the row (Storm's value of state 0 is gamma times it).
pub fn export(opts: &Options, env: EnvKind, with_values: bool) -> Result<Exported> {
    let prep = prepare(EnvSpec::new(env, opts.variant), opts.expert);
    let mut per_row: Vec<(RewardFn, String, Vec<DetMdp>, BigRational)> = Vec::new();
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
        per_row.push((row, row.name().replace('-', "_"), dets, abs));
    }
    let models: Vec<RewardModel> = per_row
        .iter()
        .map(|(_, n, d, abs)| RewardModel {
            name: n,
            components: d,
            terminal_reward: [abs.clone(), abs.clone(), abs.clone()],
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
        per_row.first().map_or("positive", |r| r.1.as_str()),
        g
    );
    out.extend_from_slice(header.as_bytes());
    write_drn(&model, &mut out).map_err(|e| Error::Other(format!("export: {e}")))?;
    let drn = String::from_utf8(out).map_err(|e| Error::Other(format!("export: {e}")))?;
    let values = if with_values {
        let init = merged_initial(&model).map_err(|e| Error::Other(format!("export: {e}")))?;
        Some(values_json(opts, env, &per_row, &prep.dets, &init)?)
    } else {
        None
    };
    Ok(Exported { drn, values })
}

/// The side file of [`export`].
fn values_json(
    opts: &Options,
    env: EnvKind,
    per_row: &[(RewardFn, String, Vec<DetMdp>, BigRational)],
    components: &[DetMdp],
    init: &BTreeMap<(usize, u32), BigRational>,
) -> Result<String> {
    let offsets = state_offsets(components);
    let jobs: Vec<(usize, usize)> = (0..per_row.len())
        .flat_map(|r| (0..components.len()).map(move |c| (r, c)))
        .collect();
    // Same solver, method and terminal values as `verify`'s infinite-horizon rows; jobs are
    // collected in order, so the file does not depend on the thread count.
    let solved: Vec<Result<solve::ExactValues>> = jobs
        .par_iter()
        .map(|&(r, c)| {
            let (row, _, dets, abs) = &per_row[r];
            let terminal = terminal_values(abs, &opts.gamma);
            let sol = solve::solve(
                &dets[c],
                &opts.gamma,
                &terminal,
                Method::ExactPolicyCertificate,
            )
            .map_err(|e| Error::Other(format!("export --values: {}: solver: {e}", row.name())))?;
            match (sol.guarantee, sol.exact) {
                (Guarantee::Exact, Some(v)) => Ok(v),
                _ => Err(Error::Other(format!(
                    "export --values: {} component {c}: no exact values (a bug)",
                    row.name()
                ))),
            }
        })
        .collect();
    let mut solved = solved.into_iter();
    let mut rows = Vec::new();
    for (row, name, _, abs) in per_row {
        let values: Vec<solve::ExactValues> = solved
            .by_ref()
            .take(components.len())
            .collect::<Result<_>>()?;
        let mut total = BigRational::from_integer(0.into());
        let starts: Vec<serde_json::Value> = init
            .iter()
            .map(|(&(c, s), p)| {
                let v = values[c].get(s as usize);
                total += p * &v;
                serde_json::json!({
                    "state": offsets[c] + s as usize,
                    "probability": format(p),
                    "value": format(&v),
                })
            })
            .collect();
        rows.push(serde_json::json!({
            "model": name,
            "reward": row.name(),
            "absorbing": row.absorbing().then(|| format(abs)),
            "initial_value_exact": format(&total),
            "initial_values_exact": starts,
        }));
    }
    let doc = serde_json::json!({
        "env": env.gym_id(),
        "variant": opts.variant.name(),
        "expert": opts.expert.name(),
        "gamma": format(&opts.gamma),
        "guarantee": "exact",
        "models": rows,
    });
    Ok(serde_json::to_string_pretty(&doc).expect("the values serialise") + "\n")
}
