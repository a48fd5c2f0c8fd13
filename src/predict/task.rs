//! A MiniGrid task as game MDPs: its real reachable states and pairs ([`Pairs`]), the
//! expert's action per state (the planner's: the lowest-index action on a shortest path,
//! [`Pairs::first_expert`], which is what `gail::minigrid::demos` plays), the learner's
//! feature map (plus its DAC absorbing input, index `n_features`, always allocated as the
//! learner does), and for the tabular class a quotient where it is exact.
//!
//! **The tabular quotient.** A tabular game treats every real pair on its own, so real
//! layouts that differ only by a renaming of colours (one merged component of the builder)
//! play identical games when they have the same initial distribution over the component's
//! states and share no real state with another layout: the renaming maps one's states,
//! transitions, expert actions and initial probabilities onto the other's. The tabular game
//! then runs on the components, each state standing for `multiplicity` real states (the
//! discriminator's per-pair gradient divided by it, [`super::disc`]). [`Task::build`] checks
//! both conditions and falls back to the real states otherwise (DoorKey: layouts share the
//! states after the key is picked up). The linear class always plays on the real states
//! (its features tell colours apart).
//!
//! # Complexity
//! [`Pairs::build`] plus O(|pairs|) for the tables and O(|pairs| · active features) for the
//! features.

use num_traits::ToPrimitive;

use super::disc::Class;
use super::mdp::{GameMdp, END};
use crate::envs::EnvSpec;
use crate::error::{Error, Result};
use crate::gail::minigrid::FeatureMap;
use crate::mdp::pairs::Pairs;
use crate::mdp::Transition;

/// A task's game MDPs.
pub struct Task {
    /// The task.
    pub spec: EnvSpec,
    /// Its real pairs.
    pub pairs: Pairs,
    /// The real-state MDP with the learner's features.
    pub real: GameMdp,
    /// The tabular quotient and, per real state, its quotient state (`None`: not exact here,
    /// the tabular game uses `real`).
    pub quotient: Option<(GameMdp, Vec<u32>)>,
    /// The learner's feature count (the absorbing input's index).
    pub n_features: usize,
}

fn to_f64(p: &num_rational::BigRational) -> f64 {
    p.to_f64().unwrap_or(f64::NAN)
}

fn err(e: super::mdp::MdpError) -> Error {
    Error::Other(format!("the task's game MDP is inconsistent (a bug): {e}"))
}

impl Task {
    /// Builds the task's MDPs (module docs).
    ///
    /// # Errors
    /// Only on an internal inconsistency.
    pub fn build(spec: EnvSpec) -> Result<Task> {
        let pairs = Pairs::build(spec);
        let map = FeatureMap::for_spec(spec);
        let n_features = map.n_features();
        let features = map.features_of_all(&pairs.states);
        let (next, success) = tables(&pairs.next);
        let real = GameMdp::new(
            7,
            next,
            success,
            pairs.initial_p.iter().map(to_f64).collect(),
            spec.max_steps(),
            (0..pairs.n_states() as u32)
                .map(|s| pairs.first_expert(s).map(|a| a as u8))
                .collect(),
            features,
            n_features + 1,
        )
        .map_err(err)?;
        let quotient = quotient(&pairs)?;
        Ok(Task {
            spec,
            pairs,
            real,
            quotient,
            n_features,
        })
    }

    /// The MDP the game of `class` plays on, with the DAC absorbing state when `absorbing`,
    /// and the map from real states to its states.
    pub fn mdp(&self, class: Class, absorbing: bool) -> (GameMdp, Option<&[u32]>) {
        let (m, map) = match (class, &self.quotient) {
            (Class::Tabular, Some((q, map))) => (q, Some(map.as_slice())),
            _ => (&self.real, None),
        };
        let m = if absorbing {
            m.with_absorbing(self.n_features as u32)
        } else {
            m.clone()
        };
        (m, map)
    }
}

fn tables(next: &[Transition]) -> (Vec<u32>, Vec<bool>) {
    next.iter()
        .map(|t| match *t {
            Transition::State(j) => (j, false),
            Transition::Success => (END, true),
            Transition::Failure => (END, false),
        })
        .unzip()
}

/// The tabular quotient over the builder's components, when exact (module docs).
fn quotient(pairs: &Pairs) -> Result<Option<(GameMdp, Vec<u32>)>> {
    let mdp = &pairs.mdp;
    let n = pairs.n_states();
    // Each real state in exactly one layout, and every layout covering its whole component.
    let mut owner = vec![0u8; n];
    for lay in &pairs.layouts {
        for &g in &lay.global {
            if g == u32::MAX {
                return Ok(None);
            }
            owner[g as usize] = owner[g as usize].saturating_add(1);
        }
    }
    if owner.iter().any(|&c| c != 1) {
        return Ok(None);
    }
    let mut first: Vec<Option<usize>> = vec![None; mdp.components.len()];
    let mut count = vec![0usize; mdp.components.len()];
    for (i, lay) in pairs.layouts.iter().enumerate() {
        count[lay.component] += 1;
        match first[lay.component] {
            None => first[lay.component] = Some(i),
            Some(j) if pairs.layouts[j].initial == lay.initial => {}
            Some(_) => return Ok(None),
        }
    }
    let mut offset = Vec::with_capacity(mdp.components.len());
    let mut total = 0u32;
    for c in &mdp.components {
        offset.push(total);
        total += c.len() as u32;
    }
    if total as usize == n {
        // Nothing merged: the quotient is the real MDP renumbered.
        return Ok(None);
    }
    let (mut next, mut success, mut initial, mut expert, mut mult) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (ci, c) in mdp.components.iter().enumerate() {
        let (nx, sc) = tables(&c.next);
        next.extend(
            nx.into_iter()
                .map(|t| if t == END { END } else { t + offset[ci] }),
        );
        success.extend(sc);
        let mut p0 = vec![0.0; c.len()];
        for (s, p) in &c.initial {
            p0[*s as usize] = to_f64(p);
        }
        initial.extend(p0);
        expert.extend(
            c.shortest
                .iter()
                .map(|&m| (m != 0).then(|| m.trailing_zeros() as u8)),
        );
        mult.extend(std::iter::repeat_n(count[ci] as f64, c.len()));
    }
    let mut map = vec![0u32; n];
    for lay in &pairs.layouts {
        for (l, &g) in lay.global.iter().enumerate() {
            map[g as usize] = offset[lay.component] + l as u32;
        }
    }
    let ns = total as usize;
    let mut q = GameMdp::new(
        7,
        next,
        success,
        initial,
        pairs.spec().max_steps(),
        expert,
        vec![Vec::new(); ns],
        0,
    )
    .map_err(err)?;
    q.multiplicity = mult;
    Ok(Some((q, map)))
}
