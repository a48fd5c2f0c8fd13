//! [`TrackedEnv`]: an [`Env`] whose state only its own `step` and `reset` change, so that its
//! observation cache is told which cell a step may have changed instead of comparing the whole
//! grid with its prepared copy on every observation.
//!
//! Why: a vector env steps a thousand envs in turn, and by an env's next turn its grid and the
//! prepared copy have left the core's caches; comparing them read both again every step. A
//! step changes at most the cell in front of the agent, and only when it picks up, drops or
//! toggles (`EnvState::step`), so that cell is all there is to check. `Env` itself cannot do
//! this: its `state` is public, and whoever changes it would leave the cache stale. The
//! observations are the same bytes (a proptest in `tests/all/env_props.rs` steps both side by
//! side); `EnvState::step` and `Env::reset` are untouched, so everything else (the training
//! among it) is too.

use super::obs::{self, Changed, OBS_LEN};
use super::{Action, Env, EnvSpec, EnvState, StepOutcome};

/// An env that owns its state: read it with [`TrackedEnv::state`], change it only by
/// [`TrackedEnv::step`] and [`TrackedEnv::reset`].
#[derive(Clone, Debug)]
pub struct TrackedEnv {
    env: Env,
    /// What changed in the grid since the last observation.
    changed: Changed,
}

impl TrackedEnv {
    /// [`Env::new`].
    pub fn new(spec: EnvSpec) -> TrackedEnv {
        TrackedEnv {
            env: Env::new(spec),
            changed: Changed::Unknown,
        }
    }

    /// The env (read only).
    pub fn env(&self) -> &Env {
        &self.env
    }

    /// The current state.
    #[inline]
    pub fn state(&self) -> &EnvState {
        &self.env.state
    }

    /// [`Env::reset`].
    pub fn reset(&mut self, seed: Option<u64>) {
        self.env.reset(seed);
        self.changed = Changed::Unknown;
    }

    /// [`Env::step`], noting the one cell it may change.
    #[inline]
    pub fn step(&mut self, action: Action) -> StepOutcome {
        if matches!(action, Action::Pickup | Action::Drop | Action::Toggle) {
            let s = &self.env.state;
            let (fx, fy) = s.front_pos();
            let (w, h) = (s.grid.width, s.grid.height);
            // A front cell outside the grid reads as a wall, which no action changes.
            if fx >= 0 && fy >= 0 && (fx as usize) < w && (fy as usize) < h {
                self.changed = self.changed.and_cell(fy as usize * w + fx as usize);
            }
        }
        self.env.step(action)
    }

    /// [`Env::obs_image`].
    #[inline]
    pub fn obs_image(&mut self, out: &mut [u8; OBS_LEN]) {
        obs::egocentric_tracked(
            &self.env.obs_cache,
            &self.env.state,
            self.env.spec.kind.see_through_walls(),
            self.changed,
            out,
        );
        self.changed = Changed::Nothing;
    }

    /// [`Env::set_direct_see_through_obs`].
    pub fn set_direct_see_through_obs(&mut self, on: bool) {
        self.env.set_direct_see_through_obs(on);
        self.changed = Changed::Unknown;
    }
}
