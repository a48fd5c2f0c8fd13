//! The enumerated MDPs agree with the simulator and with the exact initial distribution.

use num_rational::BigRational;
use num_traits::One;
use rewardbias::envs::{Action, EnvKind, EnvSpec, Variant};
use rewardbias::mdp::{builder, Transition};

fn specs() -> Vec<EnvSpec> {
    let mut v = Vec::new();
    for k in EnvKind::ALL {
        for var in [Variant::Paper, Variant::Reference] {
            v.push(EnvSpec::new(k, var));
        }
    }
    v
}

#[test]
fn initial_probabilities_sum_to_one_and_success_is_reachable() {
    for spec in specs() {
        let t = std::time::Instant::now();
        let m = builder::build(spec);
        let total: BigRational = m
            .components
            .iter()
            .flat_map(|c| c.initial.iter().map(|(_, p)| p.clone()))
            .sum();
        assert!(
            total.is_one(),
            "{spec:?}: initial probabilities sum to {total}"
        );
        for c in &m.components {
            for (s, _) in &c.initial {
                assert!(
                    c.dist[*s as usize] != u32::MAX,
                    "{spec:?}: an initial state cannot reach success"
                );
            }
        }
        eprintln!(
            "{:?} {:?}: {} initial states, {} components, {} states, {:?}",
            spec.kind,
            spec.variant,
            m.initial_states,
            m.components.len(),
            m.n_states(),
            t.elapsed()
        );
    }
}

#[test]
fn transitions_match_the_simulator() {
    for spec in specs() {
        let m = builder::build(spec);
        for c in m.components.iter().take(3) {
            for (s, st) in c.states.iter().enumerate() {
                for a in Action::ALL {
                    let mut x = st.clone();
                    let out = x.step(spec, a);
                    x.step_count = 0;
                    match c.next(s, a as usize) {
                        Transition::State(j) => {
                            assert!(!out.terminated);
                            assert_eq!(c.states[j as usize], x);
                        }
                        Transition::Success => assert!(out.terminated && out.reward > 0.0),
                        Transition::Failure => assert!(out.terminated && out.reward == 0.0),
                    }
                }
            }
        }
    }
}
