//! How a vector env's envs observe: which of the observation modes of `envs::obs` each task
//! uses when a thousand envs are stepped in turn on one thread (measured choices, figures
//! in `docs/performance.md`).

use rewardbias::envs::EnvKind;

/// Envs per thread from which observations without occlusion are computed from the grid
/// directly (`Env::set_direct_see_through_obs`): each env's prepared grid no longer stays in
/// the core's caches until its next turn. Set from `cargo bench --bench vec_obs_bench --
/// --num-envs N` (one thread, steps per CPU second, this 2-core machine): Empty and
/// DistShift1 gain from the prepared grid at 32 to 512 envs (1.1x to 1.5x) and lose at 1024
/// (direct 1.1x and 1.4x faster).
pub(super) const DIRECT_SEE_THROUGH_FROM: usize = 768;

/// Whether a vector env computes observations without occlusion directly: the others from
/// [`DIRECT_SEE_THROUGH_FROM`] envs per thread (GoToDoor is overlaid, [`obs_mode`]).
fn direct_see_through(envs_per_thread: usize) -> bool {
    envs_per_thread >= DIRECT_SEE_THROUGH_FROM
}

/// Sets how the vector env's envs observe. GoToDoor (a new layout every few steps, on four
/// room plans): a shared image of the plan with the doors written over it
/// (`Env::set_overlay_see_through_obs`); `cargo bench --bench vec_obs_bench -- --calls 320
/// [--direct | --overlay] gotodoor`, 1024 envs, one thread: 788 -> 626 instructions per step
/// (cachegrind). RedBlueDoors (64 distinct grids, occlusion): prepared grids shared by the
/// thread's envs (`Env::set_shared_obs`), which stay in the core's caches where a thousand
/// envs' own do not (`-- --calls 320 [--shared] redbluedoors`: 23.9 -> 10.4 last-level
/// misses per step with this core's 512 KB L2). Tasks with occlusion otherwise keep each
/// env's own prepared grid (1.1x to 1.4x faster than direct at 1024 envs). Figures with
/// Python: the README.
pub(super) fn obs_mode(e: &mut rewardbias::envs::Env, kind: EnvKind, envs_per_thread: usize) {
    match kind {
        EnvKind::GoToDoor => e.set_overlay_see_through_obs(true),
        EnvKind::RedBlueDoors => e.set_shared_obs(true),
        _ => e.set_direct_see_through_obs(direct_see_through(envs_per_thread)),
    }
}
