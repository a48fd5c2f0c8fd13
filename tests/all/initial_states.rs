//! The exact support of `reset` (`envs::initial_states`): for every task and variant the
//! probabilities are exact and sum to exactly 1, the support has the known size, its states are
//! distinct, every seeded `reset` lands in it, and the probabilities are the right ones where
//! they can be checked independently (Empty by sampling, DoorKey by its two wall positions).

use std::collections::{BTreeMap, HashMap, HashSet};
use std::hash::{DefaultHasher, Hash, Hasher};

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::One;

use rewardbias::envs::grid::obj;
use rewardbias::envs::initial_states::{for_each_initial_state, initial_states};
use rewardbias::envs::{Env, EnvKind, EnvSpec, EnvState, Variant};

const VARIANTS: [Variant; 2] = [Variant::Paper, Variant::Reference];

/// Seeds checked to land in the support.
const SEEDS: u64 = 2000;

/// The support sizes: the reference ones are minigrid 3.2.0's (the figures); the
/// paper's fork differs only in GoToDoor (fixed room, red target among distinct colours).
fn expected_size(spec: EnvSpec) -> usize {
    match (spec.kind, spec.variant) {
        (EnvKind::Empty, _) => 60,
        (EnvKind::DoorKey, _) => 816,
        (EnvKind::DistShift1, _) => 1,
        (EnvKind::GoToDoor, Variant::Reference) => 2_079_360,
        (EnvKind::GoToDoor, Variant::Paper) => 245_760,
        (EnvKind::RedBlueDoors, _) => 1024,
    }
}

/// A 128-bit fingerprint of a state (two differently keyed 64-bit hashes), so that the
/// 2 million GoToDoor states fit in a set; a collision among them has probability ~1e-26.
fn fingerprint(s: &EnvState) -> u128 {
    let mut a = DefaultHasher::new();
    s.hash(&mut a);
    let mut b = DefaultHasher::new();
    0xfeed_beef_u64.hash(&mut b);
    s.hash(&mut b);
    (a.finish() as u128) << 64 | b.finish() as u128
}

/// Everything one pass over a support yields.
struct Summary {
    size: usize,
    /// How many states have probability `1 / d`, by `d`.
    by_denominator: BTreeMap<u64, u64>,
    /// Fingerprints of the states.
    states: HashSet<u128>,
}

fn summarise(spec: EnvSpec) -> Summary {
    let mut s = Summary {
        size: 0,
        by_denominator: BTreeMap::new(),
        states: HashSet::with_capacity(expected_size(spec)),
    };
    for_each_initial_state(spec, |st| {
        s.size += 1;
        assert!(st.denominator > 0);
        *s.by_denominator.entry(st.denominator).or_default() += 1;
        s.states.insert(fingerprint(&st.state));
    });
    s
}

/// `sum over d of count(d) / d`, exactly.
fn total_probability(by_denominator: &BTreeMap<u64, u64>) -> BigRational {
    by_denominator
        .iter()
        .map(|(&d, &n)| BigRational::new(BigInt::from(n), BigInt::from(d)))
        .sum()
}

fn check_support(spec: EnvSpec) {
    let s = summarise(spec);
    let name = format!("{} {}", spec.kind.gym_id(), spec.variant.name());
    assert_eq!(s.size, expected_size(spec), "{name}: support size");
    assert_eq!(
        s.states.len(),
        s.size,
        "{name}: the states are not all distinct"
    );
    assert_eq!(
        total_probability(&s.by_denominator),
        BigRational::one(),
        "{name}: the probabilities do not sum to exactly 1"
    );
    let mut env = Env::new(spec);
    for seed in 0..SEEDS {
        env.reset(Some(seed));
        assert!(
            s.states.contains(&fingerprint(&env.state)),
            "{name}: reset(seed={seed}) is not in the support"
        );
    }
}

#[test]
fn empty_support() {
    for v in VARIANTS {
        check_support(EnvSpec::new(EnvKind::Empty, v));
    }
}

#[test]
fn doorkey_support() {
    for v in VARIANTS {
        check_support(EnvSpec::new(EnvKind::DoorKey, v));
    }
}

#[test]
fn distshift1_support() {
    for v in VARIANTS {
        check_support(EnvSpec::new(EnvKind::DistShift1, v));
    }
}

#[test]
fn gotodoor_paper_support() {
    check_support(EnvSpec::new(EnvKind::GoToDoor, Variant::Paper));
}

/// The big one: 2,079,360 states, checked through fingerprints.
#[test]
fn gotodoor_reference_support() {
    check_support(EnvSpec::new(EnvKind::GoToDoor, Variant::Reference));
}

#[test]
fn redbluedoors_support() {
    for v in VARIANTS {
        check_support(EnvSpec::new(EnvKind::RedBlueDoors, v));
    }
}

/// The small supports also hold as full states (no fingerprints): distinct, exact sum.
#[test]
fn small_supports_as_states() {
    for kind in [
        EnvKind::Empty,
        EnvKind::DoorKey,
        EnvKind::DistShift1,
        EnvKind::RedBlueDoors,
    ] {
        for v in VARIANTS {
            let all = initial_states(EnvSpec::new(kind, v));
            let distinct: HashSet<&EnvState> = all.iter().map(|s| &s.state).collect();
            assert_eq!(distinct.len(), all.len(), "{kind} {}", v.name());
            let total: BigRational = all.iter().map(|s| s.probability()).sum();
            assert_eq!(total, BigRational::one(), "{kind} {}", v.name());
        }
    }
}

/// Empty-Random: 60 states (15 cells x 4 directions), all with probability 1/60, and 20,000
/// seeded resets spread over them as a uniform draw would (a chi-square far looser than any
/// real deviation would pass; the seeds are fixed, so the test cannot flake).
#[test]
fn empty_is_uniform_and_seeds_agree() {
    let spec = EnvSpec::new(EnvKind::Empty, Variant::Reference);
    let all = initial_states(spec);
    assert_eq!(all.len(), 60);
    assert!(all.iter().all(|s| s.denominator == 60));
    let index: HashMap<&EnvState, usize> =
        all.iter().enumerate().map(|(i, s)| (&s.state, i)).collect();
    let n = 20_000u64;
    let mut counts = vec![0u64; all.len()];
    let mut env = Env::new(spec);
    for seed in 0..n {
        env.reset(Some(seed));
        counts[index[&env.state]] += 1;
    }
    let expected = n as f64 / 60.0;
    let chi2: f64 = counts
        .iter()
        .map(|&c| (c as f64 - expected).powi(2) / expected)
        .sum();
    // 59 degrees of freedom: mean 59, standard deviation ~10.9; 200 is ~13 deviations out.
    assert!(
        chi2 < 200.0,
        "chi-square {chi2:.1} over 59 degrees of freedom"
    );
    assert!(counts.iter().all(|&c| c > 0), "a state never drawn");
}

/// DoorKey-6x6: the wall is at x = 2 or 3 (probability 1/2 each); then the agent's cell, its
/// direction, the door's row and the key's cell are uniform. With the wall at 2 the left room
/// is the 4 cells of column 1 (agent 4, key 3 left, direction 4, door row 3: 1/2 * 1/144 =
/// 1/288); at 3 it is 8 cells (agent 8, key 7, direction 4, door 3: 1/2 * 1/672 = 1/1344).
#[test]
fn doorkey_probabilities_by_wall_position() {
    for v in VARIANTS {
        let all = initial_states(EnvSpec::new(EnvKind::DoorKey, v));
        let mut by_split = BTreeMap::new();
        for s in &all {
            let g = &s.state.grid;
            let split = (2..=3)
                .find(|&x| (0..g.height).all(|y| matches!(g.get(x, y).kind, obj::WALL | obj::DOOR)))
                .expect("a wall column at x = 2 or 3");
            let want = if split == 2 { 288 } else { 1344 };
            assert_eq!(s.denominator, want, "split {split}");
            *by_split.entry(split).or_insert(0) += 1;
        }
        assert_eq!(by_split[&2], 144);
        assert_eq!(by_split[&3], 672);
    }
}
