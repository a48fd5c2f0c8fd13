//! The expert demonstrations: the planner is the exact shortest-path expert with the
//! `--expert first` tie-break (checked against the enumerated MDP), every episode succeeds,
//! and the JSONL file round-trips and rejects what disagrees with the env.

use std::path::Path;

use rewardbias::envs::{Action, EnvKind, EnvSpec, Variant};
use rewardbias::error::Error;
use rewardbias::gail::minigrid::demos::{self, DemoEpisode, DEMO_SEED_BASE};
use rewardbias::gail::minigrid::FeatureMap;
use rewardbias::mdp::{builder, expert, Transition};

fn paper(kind: EnvKind) -> EnvSpec {
    EnvSpec::new(kind, Variant::Paper)
}

/// From every initial state of every component (at most `per_env` of them per env), the
/// planner's path has the MDP's shortest length and takes, at each state, the lowest action of
/// the component's shortest-path mask.
#[test]
fn planner_is_the_shortest_path_expert_with_first_tie_break() {
    for kind in EnvKind::ALL {
        let spec = paper(kind);
        let mdp = builder::build(spec);
        let mut checked = 0;
        for c in &mdp.components {
            for &(init, _) in c.initial.iter().take(8) {
                let path = expert::shortest_actions(spec, &c.states[init as usize])
                    .expect("success is reachable from every initial state");
                assert_eq!(path.len() as u32, c.dist[init as usize], "{kind}: length");
                let mut s = init as usize;
                for (t, &a) in path.iter().enumerate() {
                    let mask = c.shortest[s];
                    assert_eq!(
                        a as u32,
                        mask.trailing_zeros(),
                        "{kind}: step {t} is not the lowest optimal action"
                    );
                    match c.next(s, a as usize) {
                        Transition::State(j) => s = j as usize,
                        Transition::Success => assert_eq!(t + 1, path.len()),
                        Transition::Failure => panic!("{kind}: the plan fails"),
                    }
                }
                checked += 1;
            }
        }
        assert!(checked > 0);
    }
}

#[test]
fn expert_episodes_succeed_from_consecutive_seeds() {
    for kind in EnvKind::ALL {
        let spec = paper(kind);
        let eps = demos::expert_episodes(spec, 50);
        assert_eq!(eps.len(), 50);
        for (i, ep) in eps.iter().enumerate() {
            assert_eq!(ep.seed, DEMO_SEED_BASE + i as u64);
            assert!(ep.env_return > 0.0, "{kind} seed {}: no success", ep.seed);
            assert_eq!(ep.obs.len(), ep.actions.len());
            assert!(ep.actions.len() < spec.max_steps() as usize);
        }
        // The text round trip replays and checks every episode.
        let text = demos::to_jsonl(&eps);
        assert_eq!(text.lines().count(), 50);
        let back = demos::parse_jsonl(Path::new("mem.jsonl"), &text).unwrap();
        assert_eq!(back, eps);
    }
}

#[test]
fn jsonl_file_round_trip_and_format() {
    let spec = paper(EnvKind::DoorKey);
    let eps = demos::expert_episodes(spec, 5);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("learn_demos");
    let path = dir.join("doorkey.jsonl");
    demos::write_jsonl(&path, &eps).unwrap();
    assert_eq!(demos::read_jsonl(&path).unwrap(), eps);
    let line = std::fs::read_to_string(&path).unwrap();
    let first = line.lines().next().unwrap();
    assert!(
        first.starts_with(r#"{"env":"doorkey","variant":"paper","seed":1000000,"actions":["#),
        "{first}"
    );
    let v: serde_json::Value = serde_json::from_str(first).unwrap();
    let obs0 = v["obs"][0].as_str().unwrap();
    assert_eq!(obs0.len(), 6 * 6 * 3);
    assert!(obs0.chars().all(|c| c.is_ascii_hexdigit()));
}

fn malformed(text: &str) -> (usize, String) {
    match demos::parse_jsonl(Path::new("bad.jsonl"), text) {
        Err(Error::Malformed { line, field, .. }) => (line, field),
        other => panic!("expected a malformed-file error, got {other:?}"),
    }
}

#[test]
fn jsonl_rejects_episodes_that_disagree_with_the_env() {
    let spec = paper(EnvKind::Empty);
    let eps = demos::expert_episodes(spec, 2);
    let good = demos::to_jsonl(&eps);
    let mut lines: Vec<String> = good.lines().map(String::from).collect();

    // A wrong action on line 2.
    let mut bad: DemoEpisode = eps[1].clone();
    bad.actions[0] = (bad.actions[0] + 1) % 3;
    lines[1] = serde_json::to_string(&bad).unwrap();
    let (line, field) = malformed(&lines.join("\n"));
    assert_eq!(line, 2);
    assert!(
        field.starts_with("obs[") || field.starts_with("actions["),
        "{field}"
    );

    // A wrong return.
    let mut bad = eps[0].clone();
    bad.env_return += 0.5;
    assert_eq!(
        malformed(&serde_json::to_string(&bad).unwrap()),
        (1, "return".into())
    );

    // An action index out of range, and an unknown field.
    let mut bad = eps[0].clone();
    bad.actions[0] = 9;
    assert_eq!(
        malformed(&serde_json::to_string(&bad).unwrap()),
        (1, "actions[0]".into())
    );
    let (_, field) = malformed(&good.replacen("\"seed\"", "\"sed\"", 1));
    assert_eq!(field, "<line>");
}

#[test]
fn demos_become_feature_pairs_of_the_env_map() {
    let spec = paper(EnvKind::DoorKey);
    let eps = demos::expert_episodes(spec, 20);
    let map = FeatureMap::for_spec(spec);
    let d = demos::to_demos(&eps, &map);
    assert_eq!(d.n_episodes(), 20);
    assert_eq!(d.len(), eps.iter().map(|e| e.actions.len()).sum::<usize>());
    d.validate(map.n_features()).unwrap();
    // Pair 0 is the first state of episode 0 with its action.
    let mut f = Vec::new();
    map.features(&eps[0].states()[0], &mut f);
    assert_eq!(d.features(0), f.as_slice());
    assert_eq!(d.action(0), eps[0].actions[0]);
    assert!(Action::from_index(d.action(0)).is_some());
}
