//! The fast observation against the reference transcription ([`super::scalar`]): the bit
//! sweep exhaustively and on random windows, whole observations on random grids and poses,
//! the caches through sequences of changes, and the cache's byte helpers.

use super::super::grid::{door, Grid};
use super::bytes::{changed_cells, same_bytes};
use super::sweep::{row_passes, ABOVE};
use super::*;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;

/// The whole sweep through [`ABOVE`]: `transparent` and the result hold view row `vy = j`
/// in bits `7j..7j+7` (bit `vx` of the row).
fn sweep_rows(transparent: u64) -> u64 {
    let mut visible = 0u64;
    let mut m = 1u32 << 3;
    for j in (0..VIEW).rev() {
        let t = (transparent >> (7 * j)) as u32 & 0x7f;
        let above = ABOVE[(t << 7 | m) as usize] as u32;
        visible |= ((m | above) as u64) << (7 * j);
        m = above;
    }
    visible
}

#[test]
fn a_row_ends_visible_on_m_or_above() {
    for t in 0..128u8 {
        for m in 0..128u8 {
            let (row, above) = row_passes(t, m);
            assert_eq!(row, m | above, "t={t:#09b} m={m:#09b}");
            assert_eq!(ABOVE[(t as usize) << 7 | m as usize], above);
        }
    }
}

/// The table sweep equals the scalar sweep on the 7x7 transparency pattern `bits`.
fn sweep_matches(bits: u64) {
    let mut sb = [false; VIEW * VIEW];
    for vx in 0..VIEW {
        for vy in 0..VIEW {
            sb[vx * VIEW + vy] = bits >> (7 * vy + vx) & 1 == 1;
        }
    }
    let want = scalar::visibility(&sb);
    let got = sweep_rows(bits);
    for vx in 0..VIEW {
        for vy in 0..VIEW {
            assert_eq!(
                got >> (7 * vy + vx) & 1 == 1,
                want[vx * VIEW + vy],
                "pattern {bits:#x}, cell ({vx}, {vy})"
            );
        }
    }
}

#[test]
fn sweep_fully_open_and_closed() {
    sweep_matches(0);
    sweep_matches((1 << 49) - 1);
    // Every single row pattern in the agent's row, the rest open.
    for m in 0..128u64 {
        sweep_matches(((1 << 42) - 1) | m << 42);
        sweep_matches(m << 42);
    }
}

fn random_cell() -> impl Strategy<Value = Cell> {
    prop_oneof![
        4 => Just(Cell::EMPTY),
        3 => Just(Cell::WALL),
        1 => Just(Cell::GOAL),
        1 => Just(Cell::LAVA),
        1 => Just(Cell::key(4)),
        2 => (0u8..6, 0u8..3).prop_map(|(c, s)| Cell::door(c, s)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 4096,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    })]

    /// Random windows, biased towards mostly-open rows so the sweep gets far.
    #[test]
    fn sweep_equals_scalar(bits in any::<u64>(), open in any::<u64>(), dense in any::<bool>()) {
        let bits = if dense { bits | open } else { bits };
        sweep_matches(bits & ((1 << 49) - 1));
    }

    /// The whole fast observation equals the transcription on random grids, poses and
    /// carried objects, including agents near or beyond the edge of the grid.
    #[test]
    fn egocentric_equals_scalar(
        w in 1usize..13,
        h in 1usize..13,
        cells in proptest::collection::vec(random_cell(), 144),
        x in 0u8..14,
        y in 0u8..14,
        dir in 0u8..4,
        carrying in proptest::option::of(random_cell()),
        see_through in any::<bool>(),
    ) {
        let mut g = Grid::new(w, h);
        g.cells.copy_from_slice(&cells[..w * h]);
        let mut s = EnvState::blank(g);
        s.agent_pos = (x, y);
        s.agent_dir = dir;
        s.carrying = carrying;
        let mut want = [0u8; OBS_LEN];
        let mut got = [0u8; OBS_LEN];
        scalar::egocentric(&s, see_through, &mut want);
        egocentric(&s, see_through, &mut got);
        prop_assert_eq!(want.to_vec(), got.to_vec());
    }
}

/// What a sequence of calls does to the grid and the agent.
#[derive(Clone, Debug)]
enum Op {
    /// Set one cell (a step's pickup, drop or toggle).
    Set(usize, Cell),
    /// Set a handful of cells (a new episode of the same task).
    SetMany(Vec<(usize, Cell)>),
    /// Move and turn the agent.
    Pose(u8, u8, u8),
    /// Swap in the other grid (another env on the same thread), possibly of another size.
    Swap,
    /// Change nothing.
    Same,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        3 => (0usize..144, random_cell()).prop_map(|(i, c)| Op::Set(i, c)),
        1 => proptest::collection::vec((0usize..144, random_cell()), 2..12).prop_map(Op::SetMany),
        3 => (0u8..13, 0u8..13, 0u8..4).prop_map(|(x, y, d)| Op::Pose(x, y, d)),
        1 => Just(Op::Swap),
        2 => Just(Op::Same),
    ]
}

fn grid_of(w: usize, h: usize, cells: &[Cell]) -> Grid {
    let mut g = Grid::new(w, h);
    g.cells.copy_from_slice(&cells[..w * h]);
    g
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    })]

    /// Call after call on grids that change by a cell, by many, or are swapped for another
    /// one: every observation equals the transcription. Each state is observed once, a
    /// few times or many times in a row, so the direct path, the patched prepared grid
    /// and the rebuilt one all serve.
    #[test]
    fn cached_path_follows_every_change(
        sizes in ((1usize..13, 1usize..13), (1usize..13, 1usize..13)),
        cells in (proptest::collection::vec(random_cell(), 144), proptest::collection::vec(random_cell(), 144)),
        ops in proptest::collection::vec(op(), 1..40),
        carrying in proptest::option::of(random_cell()),
        see_through in any::<bool>(),
        repeats in prop_oneof![Just(1usize), Just(2), Just(3), Just(40)],
    ) {
        let mut grids = [grid_of(sizes.0 .0, sizes.0 .1, &cells.0), grid_of(sizes.1 .0, sizes.1 .1, &cells.1)];
        let mut s = EnvState::blank(grids[0].clone());
        s.carrying = carrying;
        for op in ops {
            match op {
                Op::Set(i, c) => {
                    let n = s.grid.cells.len();
                    s.grid.cells[i % n] = c;
                }
                Op::SetMany(v) => {
                    let n = s.grid.cells.len();
                    for (i, c) in v {
                        s.grid.cells[i % n] = c;
                    }
                }
                Op::Pose(x, y, d) => {
                    s.agent_pos = (x, y);
                    s.agent_dir = d;
                }
                Op::Swap => {
                    std::mem::swap(&mut grids[0], &mut s.grid);
                    grids.swap(0, 1);
                }
                Op::Same => {}
            }
            let mut want = [0u8; OBS_LEN];
            scalar::egocentric(&s, see_through, &mut want);
            // Enough calls for the cache to take the grid on even from scratch (a rebuild
            // costs one patch per cell, a direct call PATCHES_PER_DIRECT of them).
            for _ in 0..repeats {
                let mut got = [0u8; OBS_LEN];
                egocentric(&s, see_through, &mut got);
                prop_assert_eq!(want.to_vec(), got.to_vec(), "state {:?}", s);
            }
        }
    }
}

#[test]
fn changed_cells_finds_every_difference() {
    let a: Vec<u8> = (0..108).map(|i| i as u8).collect();
    for i in 0..36 {
        for j in i..36 {
            let mut b = a.clone();
            b[3 * i + 2] ^= 1;
            b[3 * j] ^= 1;
            let (found, n) = changed_cells::<4>(&a, &b, 4);
            let want: Vec<usize> = if i == j { vec![i] } else { vec![i, j] };
            assert_eq!(&found[..n], &want[..]);
        }
    }
    let b = vec![0u8; 108];
    assert_eq!(changed_cells::<4>(&a, &b, 4).1, 5);
    assert_eq!(changed_cells::<4>(&a, &b, 2).1, 3);
    assert_eq!(changed_cells::<4>(&a, &a, 4).1, 0);
}

#[test]
fn same_bytes_at_every_size() {
    for n in 0..250 {
        let a: Vec<u8> = (0..n).map(|i| (i * 7) as u8).collect();
        assert!(same_bytes(&a, &a.clone()));
        for k in 0..n {
            let mut b = a.clone();
            b[k] ^= 0x80;
            assert!(!same_bytes(&a, &b), "n={n} k={k}");
        }
        assert!(!same_bytes(&a, &a[..n.saturating_sub(1)]) || n == 0);
    }
}

#[test]
fn doorkey_reset_seed0_test_vector() {
    // docs/minigrid.md §5: type channel rows vy = 4..6 of DoorKey-6x6 reset(seed=0).
    let mut g = Grid::new(6, 6);
    g.wall_rect(0, 0, 6, 6);
    for y in 0..6 {
        g.set(3, y, Cell::WALL);
    }
    g.set(3, 1, Cell::door(4, door::LOCKED));
    g.set(2, 3, Cell::key(4));
    g.set(4, 4, Cell::GOAL);
    let mut s = EnvState::blank(g);
    s.agent_pos = (1, 3);
    s.agent_dir = 1;
    let mut img = [0u8; OBS_LEN];
    egocentric(&s, false, &mut img);
    let kind = |vx: usize, vy: usize| img[(vx * 7 + vy) * 3];
    let rows: [[u8; 7]; 3] = [
        [0, 2, 2, 2, 2, 0, 0],
        [0, 2, 1, 1, 2, 0, 0],
        [0, 2, 5, 1, 2, 0, 0],
    ];
    for (r, want) in rows.iter().enumerate() {
        let got: Vec<u8> = (0..7).map(|vx| kind(vx, 4 + r)).collect();
        assert_eq!(&got[..], &want[..], "row vy={}", 4 + r);
    }
    for vy in 0..4 {
        assert!((0..7).all(|vx| kind(vx, vy) == 0));
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 1024,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    })]

    /// An env's cache in either mode (the prepared grid allowed or, without occlusion, always
    /// the direct path) gives the transcription's bytes, call after call on one grid.
    #[test]
    fn env_cache_modes_equal_scalar(
        w in 1usize..13,
        h in 1usize..13,
        cells in proptest::collection::vec(random_cell(), 144),
        poses in proptest::collection::vec((0u8..14, 0u8..14, 0u8..4), 1..30),
        see_through in any::<bool>(),
        direct in any::<bool>(),
        shared in any::<bool>(),
        overlay in any::<bool>(),
    ) {
        let mut s = EnvState::blank(grid_of(w, h, &cells));
        let cache = EnvCache::new();
        cache.set_direct_see_through(direct);
        cache.set_shared(shared);
        cache.set_overlay_see_through(overlay);
        let cache = if direct { cache.clone() } else { cache };
        prop_assert_eq!(cache.0.borrow().direct_see_through, direct);
        prop_assert_eq!(cache.0.borrow().shared, shared);
        prop_assert_eq!(cache.0.borrow().overlay_see_through, overlay);
        for (x, y, d) in poses {
            s.agent_pos = (x, y);
            s.agent_dir = d;
            let mut want = [0u8; OBS_LEN];
            let mut got = [0u8; OBS_LEN];
            scalar::egocentric(&s, see_through, &mut want);
            egocentric_cached(&cache, &s, see_through, &mut got);
            prop_assert_eq!(want.to_vec(), got.to_vec());
        }
    }
}

/// The remembered sweeps are tagged with a generation of 15 bits; once transparency has
/// changed more often than that, they are forgotten, never mistaken for current ones. A door
/// in front of the agent opened and closed past the limit, observed after every change.
#[test]
fn remembered_sweeps_survive_the_generation_wrap() {
    let mut g = Grid::new(7, 7);
    for x in 0..7 {
        g.set(x, 0, Cell::WALL);
        g.set(x, 6, Cell::WALL);
    }
    let mut s = EnvState::blank(g);
    s.agent_pos = (3, 5);
    s.agent_dir = 3; // up: the door at (3, 3) is two cells ahead
    let cache = EnvCache::new();
    let limit = super::prepared::GENERATIONS as usize;
    for k in 0..limit + 5 {
        let state = if k % 2 == 0 { door::OPEN } else { door::CLOSED };
        s.grid.set(3, 3, Cell::door(0, state));
        let (mut want, mut got) = ([0u8; OBS_LEN], [0u8; OBS_LEN]);
        scalar::egocentric(&s, false, &mut want);
        egocentric_cached(&cache, &s, false, &mut got);
        assert_eq!(want, got, "change {k}");
    }
}

/// `op` applied to env `k` of `states` (a swap takes the next env's grid), the agent's
/// coordinates taken modulo `side`.
fn apply_to(states: &mut [EnvState], k: usize, op: Op, side: u8) {
    let n_envs = states.len();
    let s = &mut states[k];
    let n = s.grid.cells.len();
    match op {
        Op::Set(i, c) => s.grid.cells[i % n] = c,
        Op::SetMany(v) => {
            for (i, c) in v {
                s.grid.cells[i % n] = c;
            }
        }
        Op::Pose(x, y, d) => {
            s.agent_pos = (x % side, y % side);
            s.agent_dir = d;
        }
        Op::Swap => {
            let g = states[(k + 1) % n_envs].grid.clone();
            states[k].grid = g;
        }
        Op::Same => {}
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    })]

    /// Several envs sharing the thread's prepared grids, stepped in turn, their grids
    /// changing by a cell or swapped between them: every observation equals the
    /// transcription (a slot another env's grid replaced is never used for this one).
    #[test]
    fn shared_grids_follow_every_change(
        w in 1usize..13,
        h in 1usize..13,
        cells in proptest::collection::vec(random_cell(), 144),
        ops in proptest::collection::vec((0usize..4, op()), 1..80),
        see_through in any::<bool>(),
    ) {
        let mut states: Vec<EnvState> = (0..4).map(|_| EnvState::blank(grid_of(w, h, &cells))).collect();
        let caches: Vec<EnvCache> = (0..4).map(|_| { let c = EnvCache::new(); c.set_shared(true); c }).collect();
        for (k, op) in ops {
            apply_to(&mut states, k, op, 13);
            let s = &states[k];
            let mut want = [0u8; OBS_LEN];
            scalar::egocentric(s, see_through, &mut want);
            for _ in 0..2 {
                let mut got = [0u8; OBS_LEN];
                egocentric_cached(&caches[k], s, see_through, &mut got);
                prop_assert_eq!(want.to_vec(), got.to_vec(), "state {:?}", s);
            }
        }
    }
}

/// Mostly walls and empty cells, now and then an object (an overlaid grid's kind).
fn sparse_cell() -> impl Strategy<Value = Cell> {
    prop_oneof![
        12 => Just(Cell::EMPTY),
        8 => Just(Cell::WALL),
        1 => random_cell(),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("regressions"))),
        ..ProptestConfig::default()
    })]

    /// Envs with overlaid observations, stepped in turn on grids that change by a cell, by
    /// many or are swapped between them (up to 8x8, so some have too many cells or objects
    /// and fall back): every observation equals the transcription, with or without
    /// occlusion (which the overlay leaves to the other paths).
    #[test]
    fn overlaid_grids_follow_every_change(
        w in 1usize..9,
        h in 1usize..9,
        cells in proptest::collection::vec(sparse_cell(), 144),
        ops in proptest::collection::vec((0usize..3, op()), 1..60),
        see_through in any::<bool>(),
        carrying in proptest::option::of(random_cell()),
    ) {
        let mut states: Vec<EnvState> = (0..3).map(|_| EnvState::blank(grid_of(w, h, &cells))).collect();
        for s in &mut states {
            s.carrying = carrying;
        }
        let caches: Vec<EnvCache> = (0..3).map(|_| { let c = EnvCache::new(); c.set_overlay_see_through(true); c }).collect();
        for (k, op) in ops {
            apply_to(&mut states, k, op, 9);
            let s = &states[k];
            let mut want = [0u8; OBS_LEN];
            scalar::egocentric(s, see_through, &mut want);
            let mut got = [0u8; OBS_LEN];
            egocentric_cached(&caches[k], s, see_through, &mut got);
            prop_assert_eq!(want.to_vec(), got.to_vec(), "state {:?}", s);
        }
    }

    /// The vector byte comparison equals the byte-by-byte one.
    #[test]
    fn byte_matches_equal_bytewise(bytes in proptest::collection::vec(prop_oneof![Just(0u8), Just(1), Just(2), Just(5), any::<u8>()], 0..=126)) {
        let (e, w) = super::overlay::byte_matches(&bytes);
        for (b, &x) in bytes.iter().enumerate() {
            prop_assert_eq!(e >> b & 1 == 1, x == Cell::EMPTY.encode()[b % 3], "byte {}", b);
            prop_assert_eq!(w >> b & 1 == 1, x == Cell::WALL.encode()[b % 3], "byte {}", b);
        }
    }
}
