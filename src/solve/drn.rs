//! Export of deterministic MDP components to Storm's explicit DRN format.
//!
//! Conventions (`docs/storm.md`): `@type: MDP`, `@value_type: rational`, every number
//! an integer or `p/q` (a decimal would be read as exactly that decimal). DRN has one initial
//! state, so state 0 is a fresh `init` state with a single zero-reward action `start` that
//! goes to each real initial state with its exact probability; its optimal value is then
//! `gamma` times the probability-weighted mean start value. Then come the components' states
//! in order (component `c`, state `s` is DRN state `1 + sum_{c' < c} n_states(c') + s`), then
//! three absorbing terminal states labelled `success`, `failure`, `timeout`, each with one
//! self-loop action `stay` whose reward is the reward model's per-step terminal reward
//! (0, or DAC's absorbing reward). A transition into a terminal collects its own reward.
//!
//! # Complexity
//! O(total states * actions * reward models) time, O(1) auxiliary space beyond the merged
//! initial distribution.

use std::collections::BTreeMap;
use std::io::{self, Write};

use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::{DetMdp, Next, TerminalKind};

/// MiniGrid's action names, in action-index order.
pub const MINIGRID_ACTIONS: [&str; 7] = [
    "left", "right", "forward", "pickup", "drop", "toggle", "done",
];

/// One reward model: a name and, per component, the same transitions with this model's rewards.
#[derive(Clone, Debug)]
pub struct RewardModel<'a> {
    /// Storm reward-model name; must not contain `+`, `-` or whitespace (e.g. `const_positive`).
    pub name: &'a str,
    /// Same transitions as [`DrnModel::components`], rewards of this model.
    pub components: &'a [DetMdp],
    /// Per-step reward on each terminal's self-loop, indexed by [`TerminalKind::index`].
    pub terminal_reward: [BigRational; 3],
}

/// Everything written to one DRN file.
#[derive(Clone, Debug)]
pub struct DrnModel<'a> {
    /// The components (transitions; their rewards are not used, see `reward_models`).
    pub components: &'a [DetMdp],
    /// `(component, state, probability)`; probabilities positive and summing to exactly 1;
    /// repeated `(component, state)` pairs are merged.
    pub initial: &'a [(usize, u32, BigRational)],
    /// The reward models, at least one.
    pub reward_models: &'a [RewardModel<'a>],
    /// One name per action index (e.g. [`MINIGRID_ACTIONS`]); missing names become `a<i>`.
    pub action_names: &'a [&'a str],
}

/// Why a model could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DrnError {
    /// Writing failed.
    #[error("writing the DRN file failed: {0}")]
    Io(#[from] io::Error),
    /// A reward-model name Storm would misread.
    #[error("reward model name `{0}` must be non-empty without `+`, `-` or spaces (use e.g. `const_positive`)")]
    BadName(String),
    /// A reward model's component differs in shape or transitions from the model's.
    #[error("reward model `{model}`: component {component} does not have the same transitions")]
    Mismatch {
        /// Reward model name.
        model: String,
        /// Component index.
        component: usize,
    },
    /// An initial entry points outside the components or has a non-positive probability.
    #[error("initial entry {index} (component {component}, state {state}, probability {prob}) is invalid")]
    BadInitial {
        /// Position in `initial`.
        index: usize,
        /// Its component.
        component: usize,
        /// Its state.
        state: u32,
        /// Its probability.
        prob: BigRational,
    },
    /// The initial probabilities do not sum to 1.
    #[error("initial probabilities sum to {0}, not 1")]
    NotADistribution(BigRational),
}

/// Writes `model` to `out` in DRN format.
///
/// # Errors
/// See [`DrnError`]; nothing is written before the input is validated.
///
/// # Complexity
/// See the module docs.
pub fn write_drn<W: Write>(model: &DrnModel, out: W) -> Result<(), DrnError> {
    let init = validate(model)?;
    let mut w = io::BufWriter::new(out);
    let offsets = state_offsets(model.components);
    let n_real: usize = model.components.iter().map(|m| m.n_states).sum();
    let terminal_id = |k: TerminalKind| 1 + n_real + k.index();
    let n_choices: usize = 1
        + model
            .components
            .iter()
            .map(|m| m.n_states * m.n_actions)
            .sum::<usize>()
        + 3;
    let names: Vec<&str> = model.reward_models.iter().map(|r| r.name).collect();
    let zeros = vec!["0"; names.len()].join(", ");

    writeln!(
        w,
        "// rewardbias export: deterministic MiniGrid components, exact rationals"
    )?;
    writeln!(w, "@type: MDP")?;
    writeln!(w, "@value_type: rational")?;
    writeln!(w, "@parameters")?;
    writeln!(w)?;
    writeln!(w, "@reward_models")?;
    writeln!(w, "{}", names.join(" "))?;
    writeln!(w, "@nr_states")?;
    writeln!(w, "{}", n_real + 4)?;
    writeln!(w, "@nr_choices")?;
    writeln!(w, "{n_choices}")?;
    writeln!(w, "@model")?;

    writeln!(w, "state 0 init fresh_init")?;
    writeln!(w, "\taction start [{zeros}]")?;
    for ((c, s), p) in &init {
        writeln!(w, "\t\t{} : {}", offsets[*c] + *s as usize, p)?;
    }
    for (c, m) in model.components.iter().enumerate() {
        for s in 0..m.n_states {
            writeln!(w, "state {}", offsets[c] + s)?;
            for a in 0..m.n_actions {
                let name = model
                    .action_names
                    .get(a)
                    .map_or_else(|| format!("a{a}"), |n| n.to_string());
                let rewards: Vec<String> = model
                    .reward_models
                    .iter()
                    .map(|r| r.components[c].reward_value(s, a).to_string())
                    .collect();
                writeln!(w, "\taction {name} [{}]", rewards.join(", "))?;
                let target = match m.next(s, a) {
                    Next::State(t) => offsets[c] + t as usize,
                    Next::Terminal(k) => terminal_id(k),
                };
                writeln!(w, "\t\t{target} : 1")?;
            }
        }
    }
    for k in TerminalKind::ALL {
        let id = terminal_id(k);
        writeln!(w, "state {id} {}", k.name())?;
        let rewards: Vec<String> = model
            .reward_models
            .iter()
            .map(|r| r.terminal_reward[k.index()].to_string())
            .collect();
        writeln!(w, "\taction stay [{}]", rewards.join(", "))?;
        writeln!(w, "\t\t{id} : 1")?;
    }
    w.flush()?;
    Ok(())
}

/// The DRN id of each component's state 0 (component `c`, state `s` is DRN state
/// `offsets[c] + s`): the one numbering of the file, for anything that refers to its states.
pub fn state_offsets(components: &[DetMdp]) -> Vec<usize> {
    components
        .iter()
        .scan(1usize, |acc, m| {
            let o = *acc;
            *acc += m.n_states;
            Some(o)
        })
        .collect()
}

/// The initial distribution as the file's `start` action writes it: repeated
/// `(component, state)` pairs merged, in `(component, state)` order.
///
/// # Errors
/// See [`DrnError`].
pub fn merged_initial(model: &DrnModel) -> Result<BTreeMap<(usize, u32), BigRational>, DrnError> {
    validate(model)
}

/// Validates names, shapes and the initial distribution; returns the merged distribution.
fn validate(model: &DrnModel) -> Result<BTreeMap<(usize, u32), BigRational>, DrnError> {
    for r in model.reward_models {
        if r.name.is_empty()
            || r.name
                .contains(|ch: char| ch == '+' || ch == '-' || ch.is_whitespace())
        {
            return Err(DrnError::BadName(r.name.to_string()));
        }
        for (c, (m, rm)) in model.components.iter().zip(r.components).enumerate() {
            if m.n_states != rm.n_states
                || m.n_actions != rm.n_actions
                || m.next != rm.next
                || rm.validate().is_err()
            {
                return Err(DrnError::Mismatch {
                    model: r.name.to_string(),
                    component: c,
                });
            }
        }
        if r.components.len() != model.components.len() {
            return Err(DrnError::Mismatch {
                model: r.name.to_string(),
                component: r.components.len().min(model.components.len()),
            });
        }
    }
    let mut init: BTreeMap<(usize, u32), BigRational> = BTreeMap::new();
    let mut total = BigRational::zero();
    for (index, (c, s, p)) in model.initial.iter().enumerate() {
        let ok = *c < model.components.len()
            && (*s as usize) < model.components[*c].n_states
            && p.is_positive();
        if !ok {
            return Err(DrnError::BadInitial {
                index,
                component: *c,
                state: *s,
                prob: p.clone(),
            });
        }
        total += p;
        *init.entry((*c, *s)).or_insert_with(BigRational::zero) += p;
    }
    if !total.is_one() {
        return Err(DrnError::NotADistribution(total));
    }
    Ok(init)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rational::q;
    use std::str::FromStr;

    fn corridor(len: usize) -> DetMdp {
        // action 0: forward (reward index 1), action 1: stay (reward index 0)
        let mut next = Vec::new();
        for s in 0..len {
            next.push(if s + 1 == len {
                Next::Terminal(TerminalKind::Success)
            } else {
                Next::State(s as u32 + 1)
            });
            next.push(Next::State(s as u32));
        }
        DetMdp {
            n_states: len,
            n_actions: 2,
            next,
            reward: [1u16, 0].repeat(len),
            reward_values: vec![q(0, 1), q(1, 1)],
            expert: vec![1; len],
        }
    }

    #[test]
    fn structure_is_valid_drn() {
        let comps = vec![corridor(2), corridor(3)];
        let mut neg = comps.clone();
        for m in &mut neg {
            m.reward_values = vec![q(-1, 1), q(0, 1)];
        }
        let initial = vec![(0, 0, q(1, 3)), (1, 0, q(1, 2)), (1, 0, q(1, 6))];
        let models = vec![
            RewardModel {
                name: "positive",
                components: &comps,
                terminal_reward: [q(0, 1), q(0, 1), q(0, 1)],
            },
            RewardModel {
                name: "negative",
                components: &neg,
                terminal_reward: [q(0, 1), q(0, 1), q(1, 7)],
            },
        ];
        let model = DrnModel {
            components: &comps,
            initial: &initial,
            reward_models: &models,
            action_names: &["forward"],
        };
        let mut buf = Vec::new();
        write_drn(&model, &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let after = |tag: &str| lines[lines.iter().position(|l| *l == tag).unwrap() + 1];
        assert!(text.contains("@type: MDP\n@value_type: rational\n"));
        assert_eq!(after("@reward_models"), "positive negative");
        let n_states: usize = after("@nr_states").parse().unwrap();
        assert_eq!(n_states, 1 + 5 + 3);
        let n_choices: usize = after("@nr_choices").parse().unwrap();
        let states: Vec<&str> = lines
            .iter()
            .copied()
            .filter(|l| l.starts_with("state "))
            .collect();
        assert_eq!(states.len(), n_states);
        for (i, l) in states.iter().enumerate() {
            assert!(l.starts_with(&format!("state {i}")), "{l}");
        }
        assert!(states[0].contains("init"));
        // Each action's successor probabilities sum to exactly 1; targets are valid states.
        let mut actions = 0;
        let mut sum: Option<BigRational> = None;
        let check = |s: &mut Option<BigRational>| {
            if let Some(v) = s.take() {
                assert_eq!(v, q(1, 1));
            }
        };
        for l in &lines {
            if l.starts_with("\taction ") {
                check(&mut sum);
                actions += 1;
                assert_eq!(l.matches(',').count(), 1, "two rewards per action: {l}");
                sum = Some(q(0, 1));
            } else if let Some(rest) = l.strip_prefix("\t\t") {
                let (t, p) = rest.split_once(" : ").unwrap();
                assert!(t.parse::<usize>().unwrap() < n_states);
                *sum.as_mut().unwrap() += BigRational::from_str(p).unwrap();
            }
        }
        check(&mut sum);
        assert_eq!(actions, n_choices);
        // Duplicated initial entries were merged: 1/2 + 1/6 = 2/3.
        assert!(text.contains("\t\t3 : 2/3"), "{text}");
        assert!(text.contains("\taction a1 [0, -1]"));
    }

    #[test]
    fn rejects_bad_input() {
        let comps = vec![corridor(2)];
        let initial = vec![(0, 0, q(1, 2))];
        let models = vec![RewardModel {
            name: "const-positive",
            components: &comps,
            terminal_reward: [q(0, 1), q(0, 1), q(0, 1)],
        }];
        let model = DrnModel {
            components: &comps,
            initial: &initial,
            reward_models: &models,
            action_names: &[],
        };
        assert!(matches!(
            write_drn(&model, Vec::new()),
            Err(DrnError::BadName(_))
        ));
        let models = vec![RewardModel {
            name: "ok",
            components: &comps,
            terminal_reward: [q(0, 1), q(0, 1), q(0, 1)],
        }];
        let model = DrnModel {
            components: &comps,
            initial: &initial,
            reward_models: &models,
            action_names: &[],
        };
        assert!(matches!(
            write_drn(&model, Vec::new()),
            Err(DrnError::NotADistribution(_))
        ));
    }
}
