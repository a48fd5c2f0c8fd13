//! A stochastic file's rows over gamma: every threshold, exactly
//! ([`crate::solve::stochastic::gamma`]), per independent component (the file's `components`
//! blocks, or its weakly connected components), summed, in the report's [`GammaPicture`].
//!
//! # Complexity
//! One sweep per component with an initial state (see the solver); the sum is one merge.

use num_rational::BigRational;
use rayon::prelude::*;

use super::FileMdp;
use crate::solve::step_fn::{StepFn, SuccessRange};
use crate::solve::stochastic::gamma::{analyse_gamma, MAX_STATES};
use crate::solve::stochastic::StochMdp;
use crate::solve::Next;
use crate::verify::param::picture_of;
use crate::verify::GammaPicture;

/// The picture of a row, or why it has none (its `thresholds_skipped`).
pub type Picture = Result<GammaPicture, String>;

/// Component id of every state: the file's blocks, or the weakly connected components.
fn component_ids(file: &FileMdp, m: &StochMdp) -> (Vec<u32>, usize) {
    super::det::component_ids_of(m.n_states(), file.components.as_deref(), |s, edge| {
        for k in m.pairs(s) {
            for (t, _) in m.outcomes(k) {
                if let Next::State(j) = t {
                    edge(*j);
                }
            }
        }
    })
}

/// `m` restricted to the states `states` (closed under transitions), renumbered.
fn restrict(m: &StochMdp, states: &[u32], local: &[u32]) -> StochMdp {
    let mut out = StochMdp {
        start: vec![0],
        out: vec![0],
        outcomes: Vec::new(),
        reward: Vec::new(),
        reward_values: m.reward_values.clone(),
    };
    for &s in states {
        for k in m.pairs(s as usize) {
            for (t, p) in m.outcomes(k) {
                let t = match t {
                    Next::State(j) => Next::State(local[*j as usize]),
                    t => *t,
                };
                out.outcomes.push((t, p.clone()));
            }
            out.out.push(out.outcomes.len() as u32);
            out.reward.push(m.reward[k]);
        }
        out.start.push(out.reward.len() as u32);
    }
    out
}

/// The row's success over gamma for the rewards of `m` (the file as solver input) with
/// terminals worth `absorbing / (1 - gamma)`.
///
/// # Errors
/// A component over the sweep's size limit (the message is the row's `thresholds_skipped`),
/// or a solver failure (`Err` too, with "a bug" in it).
pub fn picture(file: &FileMdp, m: &StochMdp, absorbing: &BigRational) -> Picture {
    let (comp, count) = component_ids(file, m);
    let mut states: Vec<Vec<u32>> = vec![Vec::new(); count];
    let mut local = vec![0u32; m.n_states()];
    for (s, &c) in comp.iter().enumerate() {
        local[s] = states[c as usize].len() as u32;
        states[c as usize].push(s as u32);
    }
    let mut initial: Vec<Vec<(u32, BigRational)>> = vec![Vec::new(); count];
    for (s, p) in &file.initial {
        initial[comp[*s as usize] as usize].push((local[*s as usize], p.clone()));
    }
    let keep: Vec<usize> = (0..count).filter(|&c| !initial[c].is_empty()).collect();
    if let Some(&c) = keep.iter().find(|&&c| states[c].len() > MAX_STATES) {
        return Err(format!(
            "not computed: a component of {} states is over the exact sweep's limit of {MAX_STATES} states for stochastic MDPs (docs/mdp-format.md); sweep --gamma-grid instead",
            states[c].len()
        ));
    }
    let parts: Vec<Result<StepFn<SuccessRange>, String>> = keep
        .par_iter()
        .map(|&c| {
            let sub = restrict(m, &states[c], &local);
            analyse_gamma(&sub, absorbing, &initial[c]).map(|(step, _)| step)
        })
        .collect();
    let parts = parts
        .into_iter()
        .collect::<Result<Vec<_>, String>>()
        .map_err(|e| format!("the sweep in gamma failed: {e} (a bug)"))?;
    Ok(picture_of(StepFn::sum(&parts)))
}
