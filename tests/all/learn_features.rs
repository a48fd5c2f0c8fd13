//! The feature map of the MiniGrid learner: indices in range without duplicates on random
//! states of every env, the exact reductions (only never- or always-active virtual features
//! are dropped), the active-count budget, and independence of the reward row.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rewardbias::envs::{Action, Env, EnvKind, EnvSpec, EnvState, Variant};
use rewardbias::gail::minigrid::{FeatureMap, RunSpec, SeedUse};
use rewardbias::gail::{GailConfig, LearnEnv};
use rewardbias::rewards::RewardFn;

/// States met by uniformly random play from random seeds (plus every reset state).
fn random_states(spec: EnvSpec, n: usize, seed: u64) -> Vec<EnvState> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut env = Env::new(spec);
    env.reset(Some(rng.gen()));
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        out.push(env.state.clone());
        let o = env.step(Action::from_index(rng.gen_range(0..7)).unwrap());
        if o.terminated || o.truncated {
            env.reset(Some(rng.gen()));
        }
    }
    out
}

#[test]
fn indices_in_range_without_duplicates_and_reductions_exact() {
    for kind in EnvKind::ALL {
        let spec = EnvSpec::new(kind, Variant::Paper);
        let map = FeatureMap::for_spec(spec);
        let n = map.n_features();
        let constant = map.constant_indices();
        let mut f = Vec::new();
        for s in random_states(spec, 20_000, 7) {
            f.clear();
            map.features(&s, &mut f);
            assert!(!f.is_empty());
            assert!(
                f.iter().all(|&i| (i as usize) < n),
                "{kind}: index out of range"
            );
            let mut sorted = f.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), f.len(), "{kind}: duplicate index");
            // Every active virtual feature is kept or was dropped as always active, and
            // every always-active one is indeed active.
            let v = map.virtual_indices(&s);
            for &i in &v {
                assert!(
                    map.index_of(i).is_some() || constant.binary_search(&i).is_ok(),
                    "{kind}: virtual feature {i} (group {}) was dropped as never active",
                    map.group_of(i)
                );
            }
            for c in constant {
                assert!(v.contains(c), "{kind}: 'constant' feature {c} inactive");
            }
            // The kept ones, in order, are exactly the emitted features.
            let kept: Vec<u32> = v.iter().filter_map(|&i| map.index_of(i)).collect();
            assert_eq!(kept, f);
        }
    }
}

#[test]
fn sizes_and_active_counts_within_budget() {
    for kind in EnvKind::ALL {
        let map = FeatureMap::for_spec(EnvSpec::new(kind, Variant::Paper));
        let s = map.summary();
        eprintln!("{s:?}");
        assert_eq!(s.group_sizes.iter().sum::<usize>(), s.n_features);
        assert!(
            s.group_sizes.iter().all(|&g| g > 0),
            "{kind}: an empty group"
        );
        assert!(
            s.active_max <= 60,
            "{kind}: {} active features",
            s.active_max
        );
        assert!(s.n_features <= 2_000, "{kind}: {} features", s.n_features);
    }
}

#[test]
fn the_map_is_deterministic() {
    let spec = EnvSpec::new(EnvKind::RedBlueDoors, Variant::Paper);
    let (a, b) = (FeatureMap::new(spec), FeatureMap::new(spec));
    assert_eq!(a.summary(), b.summary());
    let (mut fa, mut fb) = (Vec::new(), Vec::new());
    for s in random_states(spec, 2_000, 3) {
        fa.clear();
        fb.clear();
        a.features(&s, &mut fa);
        b.features(&s, &mut fb);
        assert_eq!(fa, fb);
    }
}

/// The env every run builds has the same features whatever its reward row.
#[test]
fn features_do_not_depend_on_the_reward_row() {
    for kind in [EnvKind::DoorKey, EnvKind::GoToDoor] {
        let run = |reward| RunSpec {
            env: kind,
            variant: Variant::Paper,
            reward,
            seed: 1,
            config: GailConfig::default(),
            demo_episodes: 10,
            eval_episodes: vec![1],
        };
        let rows: Vec<Option<RewardFn>> = std::iter::once(None)
            .chain(RewardFn::all().into_iter().map(Some))
            .collect();
        let reference = run(None).learn_env(SeedUse::Train);
        for r in rows {
            for seeds in [SeedUse::Train, SeedUse::Eval] {
                let mut env = run(r).learn_env(seeds);
                let mut ref_env = reference.clone();
                assert_eq!(env.n_features(), ref_env.n_features());
                let mut rng = ChaCha8Rng::seed_from_u64(5);
                for ep in 0..5u64 {
                    env.env.reset(Some(ep));
                    ref_env.env.reset(Some(ep));
                    for _ in 0..50 {
                        let (mut a, mut b) = (Vec::new(), Vec::new());
                        env.features(&mut a);
                        ref_env.features(&mut b);
                        assert_eq!(a, b, "{kind} {r:?}");
                        let act = rng.gen_range(0..7);
                        if env.step(act).1 {
                            break;
                        }
                        ref_env.step(act);
                    }
                }
            }
        }
    }
}

#[test]
fn egocentric_offsets_follow_the_agent_frame() {
    // Empty: the goal is at (4, 4). From (4, 2) it is 2 ahead facing south and 2 to the right
    // facing east; from (2, 4) it is 2 ahead facing east and 2 to the right facing north.
    let spec = EnvSpec::new(EnvKind::Empty, Variant::Paper);
    let map = FeatureMap::for_spec(spec);
    let mut env = Env::new(spec);
    env.reset(Some(0));
    let at = |pos: (u8, u8), dir: u8| {
        let mut s = env.state.clone();
        s.agent_pos = pos;
        s.agent_dir = dir;
        map.virtual_indices(&s)
            .into_iter()
            .filter(|&v| map.group_of(v) == 1)
            .collect::<Vec<_>>()
    };
    assert_eq!(at((4, 2), 1), at((2, 4), 0), "two ahead");
    assert_ne!(at((4, 2), 0), at((2, 4), 0));
    assert_eq!(at((4, 2), 0), at((2, 4), 3), "two to the right");
}

/// `features` scans only the cells some reachable state needs (it skips cells that are a
/// wall, or nothing at all, in every reachable state): its output must be, in order, the
/// kept features of the full scan (`virtual_indices`), on random states and on the terminal
/// states random play ends in, of every env in both variants.
#[test]
fn features_equal_the_full_scan() {
    for variant in [Variant::Paper, Variant::Reference] {
        for kind in EnvKind::ALL {
            let spec = EnvSpec::new(kind, variant);
            let map = FeatureMap::for_spec(spec);
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let mut env = Env::new(spec);
            env.reset(Some(rng.gen()));
            let (mut checked, mut terminal) = (0, 0);
            let mut f = Vec::new();
            // The scan's features and the full scan's kept ones, for the state now.
            let mut both = |env: &Env| {
                f.clear();
                map.features(&env.state, &mut f);
                let full: Vec<u32> = map
                    .virtual_indices(&env.state)
                    .into_iter()
                    .filter_map(|v| map.index_of(v))
                    .collect();
                (f.clone(), full)
            };
            while checked < 20_000 {
                let (scan, full) = both(&env);
                assert_eq!(scan, full, "{kind} {variant:?}: state {:?}", env.state);
                checked += 1;
                let o = env.step(Action::from_index(rng.gen_range(0..7)).unwrap());
                if o.terminated || o.truncated {
                    terminal += usize::from(o.terminated);
                    let (scan, full) = both(&env);
                    assert_eq!(scan, full, "{kind} {variant:?}: terminal state");
                    env.reset(Some(rng.gen()));
                }
            }
            assert!(
                terminal > 0 || kind == EnvKind::RedBlueDoors,
                "{kind}: no terminal state met"
            );
        }
    }
}
