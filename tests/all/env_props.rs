//! Invariants of the five tasks in both variants, on random seeds and random action sequences:
//! where the agent can stand, step counting, truncation, the reward formula, the observation's
//! shape, codes and agent cell, determinism per seed, that `step` never panics, and that the
//! fast observation (`obs::egocentric`, with its per-thread prepared grid) equals a direct
//! transcription of the reference (`docs/minigrid.md` §5) on reachable and on arbitrary states.

use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

use rewardbias::envs::grid::{color, door, obj};
use rewardbias::envs::obs::{egocentric, OBS_LEN, VIEW};
use rewardbias::envs::{Action, Cell, Env, EnvKind, EnvSpec, EnvState, StepOutcome, Variant};

const _: () = assert!(OBS_LEN == 147 && VIEW * VIEW * 3 == OBS_LEN);

fn all_specs() -> Vec<EnvSpec> {
    EnvKind::ALL
        .into_iter()
        .flat_map(|k| [Variant::Paper, Variant::Reference].map(|v| EnvSpec::new(k, v)))
        .collect()
}

fn spec() -> impl Strategy<Value = EnvSpec> {
    prop::sample::select(all_specs())
}

fn actions(max: usize) -> impl Strategy<Value = Vec<Action>> {
    prop::collection::vec((0..Action::COUNT).prop_map(|i| Action::ALL[i]), 0..max)
}

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    }
}

/// The reference's `gen_obs` image: the library's direct transcription of `docs/minigrid.md` §5
/// (the same oracle `envs::obs`'s unit tests use), without any of the fast path's tricks.
fn reference_image(s: &EnvState, see_through_walls: bool) -> [u8; OBS_LEN] {
    let mut out = [0u8; OBS_LEN];
    rewardbias::envs::obs::scalar::egocentric(s, see_through_walls, &mut out);
    out
}

/// The checks made on every state of a trajectory.
fn check_state(env: &Env) -> Result<(), TestCaseError> {
    let s = &env.state;
    let (w, h) = env.spec.grid_size();
    prop_assert_eq!((s.grid.width, s.grid.height), (w, h));
    prop_assert_eq!(s.grid.cells.len(), w * h);
    // The agent stands on the grid, never in a wall or a closed or locked door.
    let (x, y) = (s.agent_pos.0 as usize, s.agent_pos.1 as usize);
    prop_assert!(
        x < w && y < h,
        "agent at {:?} outside {}x{}",
        s.agent_pos,
        w,
        h
    );
    let under = s.grid.get(x, y);
    prop_assert!(under.can_overlap(), "agent on {:?}", under);
    prop_assert!(under.kind != obj::WALL);
    prop_assert!(!(under.kind == obj::DOOR && under.state != door::OPEN));
    // The direction the observation reports is `agent_dir`, one of the four.
    prop_assert!(s.agent_dir < 4);
    // The image: 147 bytes of valid codes; the agent is never drawn; its cell shows what it
    // carries, or empty.
    let mut img = [0u8; OBS_LEN];
    env.obs_image(&mut img);
    for (k, t) in img.chunks_exact(3).enumerate() {
        let c = Cell::decode([t[0], t[1], t[2]]);
        prop_assert!(c.is_some(), "cell {} codes {:?} out of range", k, t);
        prop_assert!(t[0] != obj::AGENT && t[1] <= color::GREY && t[2] <= door::LOCKED);
    }
    let agent_cell = &img[(3 * VIEW + 6) * 3..][..3];
    prop_assert_eq!(agent_cell, &s.carrying.unwrap_or(Cell::EMPTY).encode()[..]);
    // The fast observation is the reference's.
    let want = reference_image(s, env.spec.kind.see_through_walls());
    prop_assert_eq!(img.to_vec(), want.to_vec(), "state {:?}", s);
    Ok(())
}

/// The checks made on every step: `before` is the step count before it.
fn check_step(env: &Env, before: u32, out: &StepOutcome) -> Result<(), TestCaseError> {
    let s = &env.state;
    let max = env.spec.max_steps();
    prop_assert_eq!(s.step_count, before + 1);
    prop_assert_eq!(out.truncated, s.step_count >= max);
    if out.reward != 0.0 {
        // Python's `1 - 0.9 * (self.step_count / self.max_steps)`, to the bit.
        let success = 1.0 - 0.9 * (s.step_count as f64 / max as f64);
        prop_assert_eq!(out.reward.to_bits(), success.to_bits());
        prop_assert!(out.reward > 0.0);
        prop_assert!(out.terminated, "reward {} without termination", out.reward);
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(1000))]

    /// Random episodes (a finished one resets from the continued stream, as between episodes):
    /// every state and every step satisfies the invariants.
    #[test]
    fn invariants_along_random_trajectories(
        spec in spec(),
        seed in 0u64..1 << 32,
        actions in actions(600),
    ) {
        let mut env = Env::new(spec);
        env.reset(Some(seed));
        prop_assert_eq!(env.state.step_count, 0);
        check_state(&env)?;
        for a in actions {
            let before = env.state.step_count;
            let out = env.step(a);
            check_step(&env, before, &out)?;
            check_state(&env)?;
            if out.terminated || out.truncated {
                env.reset(None);
                prop_assert_eq!(env.state.step_count, 0);
                check_state(&env)?;
            }
        }
    }

    /// The same seed gives the same layout and, under the same actions, the same trajectory,
    /// observations and later resets.
    #[test]
    fn same_seed_same_trajectory(spec in spec(), seed in 0u64..1 << 32, actions in actions(400)) {
        let (mut a, mut b) = (Env::new(spec), Env::new(spec));
        a.reset(Some(seed));
        b.step(Action::Forward); // b's history differs before the reset
        b.reset(Some(seed));
        prop_assert_eq!(&a.state, &b.state);
        let (mut ia, mut ib) = ([0u8; OBS_LEN], [0u8; OBS_LEN]);
        for act in actions {
            let (oa, ob) = (a.step(act), b.step(act));
            prop_assert_eq!(oa.reward.to_bits(), ob.reward.to_bits());
            prop_assert_eq!((oa.terminated, oa.truncated), (ob.terminated, ob.truncated));
            prop_assert_eq!(&a.state, &b.state);
            a.obs_image(&mut ia);
            b.obs_image(&mut ib);
            prop_assert_eq!(ia.to_vec(), ib.to_vec());
            if oa.terminated || oa.truncated {
                a.reset(None);
                b.reset(None);
                prop_assert_eq!(&a.state, &b.state);
            }
        }
    }

    /// `EnvState::step` never panics, whatever the actions, and goes on stepping past the end
    /// of an episode (truncation stays on once reached); the observation never panics either.
    /// Every second case resets when an episode ends, the others step on past the end (see
    /// [`gotodoor_reference_step_in_an_outer_doorway`]).
    #[test]
    fn step_never_panics(spec in spec(), seed in 0u64..1 << 32, actions in actions(1200)) {
        let past_the_end = seed % 2 == 0;
        let mut env = Env::new(spec);
        env.reset(Some(seed));
        let mut img = [0u8; OBS_LEN];
        for a in actions {
            let out = env.state.step(spec, a);
            prop_assert_eq!(out.truncated, env.state.step_count >= spec.max_steps());
            env.obs_image(&mut img);
            if out.terminated && !past_the_end {
                env.reset(None);
            }
        }
    }
}

/// Regression (found by `step_never_panics`, whose regression file keeps the case): in
/// GoToDoor-reference `toggle` opens the door in front and ends the episode. Stepping on after
/// that, the agent can walk into the open door, which lies on the grid's edge, and the cell in
/// front of it is then outside the grid. The reference fails a bounds assertion there; we read
/// outside cells as walls, so stepping on is total and the agent stays put.
#[test]
fn gotodoor_reference_step_in_an_outer_doorway() {
    let spec = EnvSpec::new(EnvKind::GoToDoor, Variant::Reference);
    let mut env = Env::new(spec);
    env.reset(Some(0));
    let s = &mut env.state;
    let x = (0..s.grid.width)
        .find(|&x| s.grid.get(x, 0).kind == obj::DOOR)
        .expect("the top wall's door");
    let c = s.grid.get(x, 0);
    s.grid.set(x, 0, Cell::door(c.color, door::OPEN));
    s.agent_pos = (x as u8, 0);
    s.agent_dir = 3; // facing up, out of the grid
    let before = s.grid.clone();
    for a in Action::ALL {
        s.step(spec, a);
        s.agent_dir = 3;
    }
    assert_eq!(
        env.state.agent_pos,
        (x as u8, 0),
        "forward into the outside is blocked"
    );
    assert_eq!(
        env.state.grid, before,
        "nothing outside can be picked up, dropped on or toggled"
    );
    let mut img = [0u8; OBS_LEN];
    env.obs_image(&mut img);
}

/// Any cell the generators or the dynamics can produce, and a few they cannot.
fn any_cell() -> impl Strategy<Value = Cell> {
    prop_oneof![
        4 => Just(Cell::EMPTY),
        3 => Just(Cell::WALL),
        1 => Just(Cell::GOAL),
        1 => Just(Cell::LAVA),
        1 => (0u8..6).prop_map(Cell::key),
        2 => (0u8..6, 0u8..3).prop_map(|(c, s)| Cell::door(c, s)),
        1 => (3u8..8, 0u8..6).prop_map(|(k, c)| Cell { kind: k, color: c, state: 0 }),
    ]
}

proptest! {
    #![proptest_config(config(3000))]

    /// Arbitrary states built from a task's layout: cells overwritten at random, the agent put
    /// anywhere on the grid (also on walls, next to the edge) facing any way, carrying
    /// anything. Each is observed with and without occlusion, twice, and interleaved with the
    /// untouched layout, so both the direct and the prepared path of the fast observation are
    /// compared with the reference.
    #[test]
    fn fast_obs_equals_reference_on_random_states(
        spec in spec(),
        seed in 0u64..1 << 32,
        edits in prop::collection::vec((any::<prop::sample::Index>(), any_cell()), 0..12),
        pos in (any::<prop::sample::Index>(), any::<prop::sample::Index>()),
        dir in 0u8..4,
        carrying in prop::option::of(any_cell()),
    ) {
        let mut env = Env::new(spec);
        env.reset(Some(seed));
        let layout = env.state.clone();
        let mut s = layout.clone();
        let n = s.grid.cells.len();
        for (i, c) in edits {
            s.grid.cells[i.index(n)] = c;
        }
        s.agent_pos = (pos.0.index(s.grid.width) as u8, pos.1.index(s.grid.height) as u8);
        s.agent_dir = dir;
        s.carrying = carrying;
        for see_through in [false, true] {
            for state in [&s, &s, &layout, &s, &layout, &layout] {
                let mut got = [0u8; OBS_LEN];
                egocentric(state, see_through, &mut got);
                let want = reference_image(state, see_through);
                prop_assert_eq!(got.to_vec(), want.to_vec(), "state {:?}", state);
            }
        }
    }
}

/// docs/minigrid.md §5 test vectors: DistShift1's first observation, and DoorKey-6x6
/// `reset(seed=0)` with its occlusion.
#[test]
fn spec_test_vectors() {
    let mut env = Env::new(EnvSpec::new(EnvKind::DistShift1, Variant::Reference));
    env.reset(Some(0));
    let mut img = [0u8; OBS_LEN];
    env.obs_image(&mut img);
    let ch = |img: &[u8; OBS_LEN], c: usize, vy: usize| -> Vec<u8> {
        (0..VIEW).map(|vx| img[(vx * VIEW + vy) * 3 + c]).collect()
    };
    let types: [[u8; 7]; 7] = [
        [2, 2, 2, 8, 1, 1, 1],
        [2, 2, 2, 1, 1, 1, 1],
        [2, 2, 2, 9, 9, 1, 1],
        [2, 2, 2, 9, 9, 1, 1],
        [2, 2, 2, 9, 9, 1, 1],
        [2, 2, 2, 1, 1, 1, 1],
        [2, 2, 2, 1, 1, 1, 1],
    ];
    for (vy, row) in types.iter().enumerate() {
        assert_eq!(ch(&img, 0, vy), row.to_vec(), "DistShift1 type row vy={vy}");
        assert!(ch(&img, 2, vy).iter().all(|&b| b == 0));
    }
    assert_eq!(ch(&img, 1, 0), vec![5, 5, 5, 1, 0, 0, 0]);

    let mut env = Env::new(EnvSpec::new(EnvKind::DoorKey, Variant::Reference));
    env.reset(Some(0));
    assert_eq!((env.state.agent_pos, env.state.agent_dir), ((1, 3), 1));
    env.obs_image(&mut img);
    for vy in 0..4 {
        assert_eq!(ch(&img, 0, vy), vec![0; 7], "DoorKey row vy={vy} is unseen");
    }
    assert_eq!(ch(&img, 0, 4), vec![0, 2, 2, 2, 2, 0, 0]);
    assert_eq!(ch(&img, 0, 5), vec![0, 2, 1, 1, 2, 0, 0]);
    assert_eq!(ch(&img, 0, 6), vec![0, 2, 5, 1, 2, 0, 0]);
    assert_eq!(ch(&img, 1, 6), vec![0, 5, 4, 0, 5, 0, 0]);
}

/// Several envs stepped in turn on one thread (each observation sees another grid than the
/// last): observations still equal the reference.
#[test]
fn interleaved_envs_observe_correctly() {
    let mut envs: Vec<Env> = all_specs()
        .into_iter()
        .enumerate()
        .map(|(i, spec)| {
            let mut e = Env::new(spec);
            e.reset(Some(i as u64));
            e
        })
        .collect();
    let mut img = [0u8; OBS_LEN];
    for t in 0..3000usize {
        let k = (t * 7 + t / 13) % envs.len();
        let e = &mut envs[k];
        let out = e.step(Action::ALL[(t * 5 + k) % Action::COUNT]);
        if out.terminated || out.truncated {
            e.reset(None);
        }
        e.obs_image(&mut img);
        assert_eq!(
            img.to_vec(),
            reference_image(&e.state, e.spec.kind.see_through_walls()).to_vec(),
            "{} step {t}",
            e.spec.kind
        );
    }
}

/// Where an edit of the state goes in [`env_cache_follows_steps_and_outside_edits`].
#[derive(Clone, Copy, Debug)]
enum Edit {
    BeforeStep,
    AfterStep,
}

proptest! {
    #![proptest_config(config(400))]

    /// An env's own observation cache, which a step that changes a cell patches at once
    /// (`Env::step`), through such steps and through edits of `env.state.grid` by the caller
    /// before or after a step (which only the observation's comparison of the whole grid can
    /// see), by the general entry points and by the per-spec ones (`Env::step_as`,
    /// `Env::obs_image_as` inside `EnvSpec::specialise`): every observation equals the
    /// reference.
    #[test]
    fn env_cache_follows_steps_and_outside_edits(
        spec in spec(),
        seed in 0u64..1 << 32,
        script in prop::collection::vec(
            (
                // Pickup, drop and toggle (the actions that change cells) twice as often.
                prop_oneof![4 => 0usize..7, 3 => 3usize..6],
                prop::option::weighted(
                    0.08,
                    (
                        prop_oneof![Just(Edit::BeforeStep), Just(Edit::AfterStep)],
                        any::<prop::sample::Index>(),
                        any_cell(),
                    ),
                ),
            ),
            1..400,
        ),
    ) {
        let mut env = Env::new(spec);
        env.reset(Some(seed));
        let mut img = [0u8; OBS_LEN];
        for (t, (a, edit)) in script.into_iter().enumerate() {
            let edit_now = |env: &mut Env, when: fn(Edit) -> bool| {
                if let Some((e, i, c)) = edit {
                    if when(e) {
                        let n = env.state.grid.cells.len();
                        env.state.grid.cells[i.index(n)] = c;
                    }
                }
            };
            edit_now(&mut env, |e| matches!(e, Edit::BeforeStep));
            let action = Action::ALL[a];
            let out = if t % 2 == 0 {
                env.step(action)
            } else {
                spec.specialise(|s| env.step_as(s, action))
            };
            edit_now(&mut env, |e| matches!(e, Edit::AfterStep));
            if out.terminated || out.truncated {
                env.reset(None);
            }
            if t % 3 == 0 {
                env.obs_image(&mut img);
            } else {
                spec.specialise(|s| env.obs_image_as(s, &mut img));
            }
            let want = reference_image(&env.state, spec.kind.see_through_walls());
            prop_assert_eq!(img.to_vec(), want.to_vec(), "step {} of {:?}", t, spec);
        }
    }
}
