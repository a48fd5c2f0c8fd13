//! [`Env`]: a task's state with the reference's layout RNG and the env's observation cache.

use super::rng::NumpyRng;
use super::{layout, obs, Action, EnvSpec, EnvState, StepOutcome};

/// A MiniGrid environment: a spec, its current state and the layout RNG.
#[derive(Clone, Debug)]
pub struct Env {
    /// Task and rules.
    pub spec: EnvSpec,
    /// The current state.
    pub state: EnvState,
    rng: NumpyRng,
    /// The observation cache of this env (see [`obs`]).
    obs_cache: obs::EnvCache,
}

impl Env {
    /// A new env, reset with seed 0 (so it is in a valid state from the start).
    pub fn new(spec: EnvSpec) -> Env {
        let mut rng = NumpyRng::new(0);
        let state = layout::generate(spec.kind, spec.variant, &mut rng);
        Env {
            spec,
            state,
            rng,
            obs_cache: obs::EnvCache::new(),
        }
    }

    /// An env placed in a given state (for replaying a recorded trace).
    pub fn from_state(spec: EnvSpec, state: EnvState) -> Env {
        Env {
            spec,
            state,
            rng: NumpyRng::new(0),
            obs_cache: obs::EnvCache::new(),
        }
    }

    /// `reset(seed=seed)`: a fresh RNG from `seed`, or the current stream continued for
    /// `None`, exactly as gymnasium does.
    pub fn reset(&mut self, seed: Option<u64>) {
        if let Some(s) = seed {
            self.rng = NumpyRng::new(s);
        }
        layout::generate_into(
            self.spec.kind,
            self.spec.variant,
            &mut self.rng,
            &mut self.state,
        );
    }

    /// The layout RNG's numpy state ([`NumpyRng::numpy_state`]), for a Python env that keeps
    /// gymnasium's `np_random` on the same stream as the reference's.
    pub fn rng_state(&self) -> (u128, u128, Option<u32>) {
        self.rng.numpy_state()
    }

    /// Continues the layout RNG from a numpy `PCG64` state; `false` (and nothing changed) for
    /// an even increment, which numpy never has.
    pub fn set_rng_state(&mut self, state: u128, inc: u128, buffered: Option<u32>) -> bool {
        match NumpyRng::from_numpy_state(state, inc, buffered) {
            Some(r) => {
                self.rng = r;
                true
            }
            None => false,
        }
    }

    /// Applies an action.
    #[inline]
    pub fn step(&mut self, action: Action) -> StepOutcome {
        let (out, changed) = self.state.step_noting(self.spec, action);
        self.after_step(changed);
        out
    }

    /// [`Env::step`] for a caller that passes the env's spec as a constant (a loop
    /// specialised per task, as the vector env's is, or one inside [`EnvSpec::specialise`]),
    /// so that the task's rules fold in and the step is inlined; any other spec is ignored
    /// (the env steps by its own).
    #[inline(always)]
    pub fn step_as(&mut self, spec: EnvSpec, action: Action) -> StepOutcome {
        if spec == self.spec {
            let (out, changed) = self.state.step_noting_as(spec.kind, spec.variant, action);
            self.after_step(changed);
            out
        } else {
            self.step(action)
        }
    }

    /// After a step: the cell it changed (only pickup, drop and toggle change one, the one in
    /// front of the agent) goes to the observation cache at once. Why: otherwise the next
    /// observation finds the grid unlike the prepared one and scans every cell for the change
    /// (`Cache::refresh`), about a tenth of a DoorKey step.
    #[inline(always)]
    fn after_step(&mut self, changed: Option<usize>) {
        if let Some(i) = changed {
            self.obs_cache.cell_changed(&self.state.grid, i);
        }
    }

    /// The egocentric observation image, byte `(vx * 7 + vy) * 3 + c` (numpy's C order).
    #[inline]
    pub fn obs_image(&self, out: &mut [u8; obs::OBS_LEN]) {
        obs::egocentric_cached(
            &self.obs_cache,
            &self.state,
            self.spec.kind.see_through_walls(),
            out,
        )
    }

    /// [`Env::obs_image`] for a caller that passes the env's spec as a constant (see
    /// [`Env::step_as`]), so that whether the task occludes folds in; any other spec is
    /// ignored.
    #[inline(always)]
    pub fn obs_image_as(&self, spec: EnvSpec, out: &mut [u8; obs::OBS_LEN]) {
        if spec == self.spec {
            obs::egocentric_cached(
                &self.obs_cache,
                &self.state,
                spec.kind.see_through_walls(),
                out,
            )
        } else {
            self.obs_image(out)
        }
    }

    /// With `on`, observations of tasks without occlusion (Empty, DistShift, GoToDoor) are
    /// always computed from the grid directly instead of from this env's prepared copy of it:
    /// the same bytes, faster when many envs are stepped in turn (a vector env), slower for
    /// one env stepped alone (see `obs::EnvCache::set_direct_see_through`). Off by default.
    pub fn set_direct_see_through_obs(&mut self, on: bool) {
        self.obs_cache.set_direct_see_through(on);
    }

    /// With `on`, this env's observations read prepared grids from a table shared by the
    /// envs of the calling thread that have this mode on, instead of this env's own prepared
    /// grid: the same bytes, faster for many envs of a task with few distinct grids stepped in
    /// turn (RedBlueDoors in a vector env; see `obs::EnvCache::set_shared`). Off by default.
    pub fn set_shared_obs(&mut self, on: bool) {
        self.obs_cache.set_shared(on);
    }

    /// With `on`, observations of tasks without occlusion are a prepared image of the grid's
    /// walls, shared by the envs of the calling thread, with the grid's other objects written
    /// over it: the same bytes, faster for many envs of a task with few wall plans and a new
    /// layout every few steps (GoToDoor in a vector env; see
    /// `obs::EnvCache::set_overlay_see_through`). Off by default.
    pub fn set_overlay_see_through_obs(&mut self, on: bool) {
        self.obs_cache.set_overlay_see_through(on);
    }

    /// The mission string.
    pub fn mission(&self) -> String {
        self.state.mission(self.spec.kind)
    }
}
