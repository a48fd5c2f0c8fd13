//! One env for Python: `reset`, `step` and the observation in one call each, bit-exact with
//! minigrid 3.2.0's `MiniGridEnv` (the returned Python objects have the reference's types too:
//! the reward is the int `0` unless the step succeeds, `info` a fresh empty dict).

use std::sync::Mutex;

use numpy::ndarray::ArrayView3;
use numpy::{PyArray3, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};
use pyo3::{intern, IntoPyObjectExt};

use rewardbias::envs::grid::{color, obj, Cell, Grid};
use rewardbias::envs::obs::{full_grid, OBS_LEN, VIEW};
use rewardbias::envs::{render, EnvKind, EnvSpec, EnvState, StepOutcome};

/// The mission strings a task can have, as Python strings made once; indexed by
/// [`mission_key`].
pub(super) fn missions(py: Python<'_>, kind: EnvKind) -> Vec<Py<PyString>> {
    let mut st = EnvState::blank(Grid::new(1, 1));
    let n = if kind == EnvKind::GoToDoor {
        color::NAMES.len()
    } else {
        1
    };
    (0..n)
        .map(|c| {
            st.target_color = c as u8;
            PyString::new(py, &st.mission(kind)).unbind()
        })
        .collect()
}

/// Which of [`missions`] a state has.
#[inline]
pub(super) fn mission_key(kind: EnvKind, s: &EnvState) -> usize {
    if kind == EnvKind::GoToDoor {
        s.target_color as usize
    } else {
        0
    }
}

/// The image of the observation: the egocentric 7x7x3 view, or the `FullyObsWrapper` grid.
pub(super) fn image_len(spec: EnvSpec, full_obs: bool) -> usize {
    if full_obs {
        let (w, h) = spec.grid_size();
        w * h * 3
    } else {
        OBS_LEN
    }
}

/// Writes the observation image of `env` into `out` (of [`image_len`] bytes).
#[inline(always)]
pub(super) fn write_image(env: &rewardbias::envs::Env, full_obs: bool, out: &mut [u8]) {
    if full_obs {
        out.copy_from_slice(&full_grid(&env.state));
    } else {
        let out: &mut [u8; OBS_LEN] = out.try_into().expect("an egocentric image buffer");
        env.obs_image(out);
    }
}

/// The reward as the reference returns it: the int 0, or the success float.
pub(super) fn reward_object(py: Python<'_>, r: f64) -> PyResult<Py<PyAny>> {
    if r == 0.0 {
        0i64.into_py_any(py)
    } else {
        r.into_py_any(py)
    }
}

/// A MiniGrid env of `rewardbias`: the Rust env with the reference's RNG.
#[pyclass(module = "rewardbias._core")]
pub struct Env {
    // The env is Send but not Sync (its observation cache is a RefCell); `&mut self` methods
    // reach it through `Mutex::get_mut`, which takes no lock.
    env: Mutex<rewardbias::envs::Env>,
    full_obs: bool,
    missions: Vec<Py<PyString>>,
    /// Bumped by every call that can change the state, so that Python views of the grid
    /// know when to read it again.
    version: u64,
}

impl Env {
    fn obs<'py>(
        py: Python<'py>,
        env: &rewardbias::envs::Env,
        full_obs: bool,
        mission: &Py<PyString>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let image = if full_obs {
            let (w, h) = env.spec.grid_size();
            let g = full_grid(&env.state);
            let view = ArrayView3::from_shape((w, h, 3), &g[..]).expect("W x H x 3 bytes");
            PyArray3::from_array(py, &view)
        } else {
            let mut buf = [0u8; OBS_LEN];
            env.obs_image(&mut buf);
            let view = ArrayView3::from_shape((VIEW, VIEW, 3), &buf[..]).expect("7 x 7 x 3");
            PyArray3::from_array(py, &view)
        };
        let d = PyDict::new(py);
        d.set_item(intern!(py, "image"), image)?;
        d.set_item(intern!(py, "direction"), env.state.agent_dir)?;
        d.set_item(intern!(py, "mission"), mission.bind(py))?;
        Ok(d)
    }

    fn env_mut(&mut self) -> &mut rewardbias::envs::Env {
        self.env.get_mut().unwrap_or_else(|p| p.into_inner())
    }

    fn current_obs<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let full_obs = self.full_obs;
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        let m = &self.missions[mission_key(env.spec.kind, &env.state)];
        Env::obs(py, env, full_obs, m)
    }
}

/// A grid coordinate pair, checked against the grid.
fn pos_in(p: (i64, i64), w: usize, h: usize, what: &str) -> PyResult<(u8, u8)> {
    if p.0 < 0 || p.1 < 0 || p.0 as usize >= w || p.1 as usize >= h {
        return Err(PyValueError::new_err(format!(
            "{what} ({}, {}) is outside the {w}x{h} grid: use 0 <= x < {w}, 0 <= y < {h}",
            p.0, p.1
        )));
    }
    Ok((p.0 as u8, p.1 as u8))
}

fn cell_of(t: [i64; 3], what: &str) -> PyResult<Cell> {
    let bytes = t.map(|x| u8::try_from(x).unwrap_or(u8::MAX));
    match Cell::decode(bytes) {
        Some(c) if t.iter().all(|&x| (0..=255).contains(&x)) && c.kind != obj::AGENT => Ok(c),
        _ => Err(PyValueError::new_err(format!(
            "{what} {t:?} is not a valid (type, color, state) triple: type 1..=9, color 0..=5, \
             door state 0 open / 1 closed / 2 locked, state 0 otherwise"
        ))),
    }
}

fn door_of_color(g: &Grid, c: u8) -> Option<(u8, u8)> {
    (0..g.width)
        .flat_map(|x| (0..g.height).map(move |y| (x, y)))
        .find_map(|(x, y)| {
            let cell = g.get(x, y);
            (cell.kind == obj::DOOR && cell.color == c).then_some((x as u8, y as u8))
        })
}

#[pymethods]
impl Env {
    /// `Env(name, variant="reference", full_obs=False)`: a task by gymnasium id or short name.
    #[new]
    #[pyo3(signature = (name, variant = "reference", full_obs = false))]
    fn new(py: Python<'_>, name: &str, variant: &str, full_obs: bool) -> PyResult<Self> {
        let spec = super::spec_of(name, variant)?;
        Ok(Env {
            env: Mutex::new(rewardbias::envs::Env::new(spec)),
            full_obs,
            missions: missions(py, spec.kind),
            version: 0,
        })
    }

    /// `reset(seed)`: the layout of `gymnasium.make(id).reset(seed=seed)`; `None` continues
    /// the current stream. Returns the observation.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyDict>> {
        self.version += 1;
        self.env_mut().reset(seed);
        self.current_obs(py)
    }

    /// `step(action)`: `(obs, reward, terminated, truncated, info)`.
    fn step<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<Bound<'py, PyTuple>> {
        let a = super::action_of(py, action)?;
        self.version += 1;
        let full_obs = self.full_obs;
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        let StepOutcome {
            reward,
            terminated,
            truncated,
        } = env.step(a);
        let m = &self.missions[mission_key(env.spec.kind, &env.state)];
        let obs = Env::obs(py, env, full_obs, m)?;
        (
            obs,
            reward_object(py, reward)?,
            terminated,
            truncated,
            PyDict::new(py),
        )
            .into_pyobject(py)
    }

    /// A copy that continues identically (state and RNG stream).
    fn __copy__(&mut self, py: Python<'_>) -> Self {
        Env {
            env: Mutex::new(self.env_mut().clone()),
            full_obs: self.full_obs,
            missions: self.missions.iter().map(|m| m.clone_ref(py)).collect(),
            version: 0,
        }
    }

    /// The same as `__copy__`: the env holds no Python objects but its interned missions.
    fn __deepcopy__(&mut self, py: Python<'_>, _memo: &Bound<'_, PyAny>) -> Self {
        self.__copy__(py)
    }

    /// The current observation.
    fn observation<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.current_obs(py)
    }

    /// The reference's `str(env)`: two letters a cell, the agent as `>>`, `VV`, `<<`, `^^`.
    fn render_ascii(&mut self) -> String {
        render::ascii(&self.env_mut().state)
    }

    /// `(grid, agent_pos, agent_dir, carrying, step_count, target_pos)`: the grid as the
    /// reference's `grid.encode()` (`W x H x 3`, `[x][y]`, without the agent), `carrying` a
    /// `(type, color, state)` triple or `None`, `target_pos` GoToDoor's target door or `None`.
    #[allow(clippy::type_complexity)]
    fn get_state<'py>(
        &mut self,
        py: Python<'py>,
    ) -> (
        Bound<'py, PyArray3<u8>>,
        (u8, u8),
        u8,
        Option<(u8, u8, u8)>,
        u32,
        Option<(u8, u8)>,
    ) {
        let s = &self.env_mut().state;
        let (w, h) = (s.grid.width, s.grid.height);
        let mut g = vec![0u8; w * h * 3];
        for x in 0..w {
            for y in 0..h {
                let k = (x * h + y) * 3;
                g[k..k + 3].copy_from_slice(&s.grid.get(x, y).encode());
            }
        }
        let view = ArrayView3::from_shape((w, h, 3), &g[..]).expect("W x H x 3 bytes");
        (
            PyArray3::from_array(py, &view),
            s.agent_pos,
            s.agent_dir,
            s.carrying.map(|c| (c.kind, c.color, c.state)),
            s.step_count,
            s.target,
        )
    }

    /// Puts the env in a given state (to replay a trace): the grid as `get_state` returns it;
    /// GoToDoor needs `target_pos` (a door; the mission names its colour); RedBlueDoors finds
    /// its red and blue doors in the grid. Returns the observation of that state.
    #[pyo3(signature = (grid, agent_pos, agent_dir, carrying = None, step_count = 0, target_pos = None))]
    #[allow(clippy::too_many_arguments)]
    fn set_state<'py>(
        &mut self,
        py: Python<'py>,
        grid: PyReadonlyArray3<'py, i64>,
        agent_pos: (i64, i64),
        agent_dir: i64,
        carrying: Option<(i64, i64, i64)>,
        step_count: i64,
        target_pos: Option<(i64, i64)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let spec = self.env_mut().spec;
        let (w, h) = spec.grid_size();
        let shape = grid.shape().to_vec();
        if shape != [w, h, 3] {
            return Err(PyValueError::new_err(format!(
                "grid has shape {shape:?}; {} needs [{w}, {h}, 3] (grid[x][y] = [type, color, state])",
                spec.kind.gym_id()
            )));
        }
        let a = grid.as_array();
        let mut g = Grid::new(w, h);
        for x in 0..w {
            for y in 0..h {
                let t = [a[[x, y, 0]], a[[x, y, 1]], a[[x, y, 2]]];
                g.set(x, y, cell_of(t, &format!("grid[{x}][{y}]"))?);
            }
        }
        let mut st = EnvState::blank(g);
        st.agent_pos = pos_in(agent_pos, w, h, "agent_pos")?;
        if !st
            .grid
            .get(st.agent_pos.0 as usize, st.agent_pos.1 as usize)
            .can_overlap()
        {
            return Err(PyValueError::new_err(format!(
                "agent_pos ({}, {}) is on a cell the agent cannot stand on: use an empty cell, \
                 an open door, the goal or lava",
                agent_pos.0, agent_pos.1
            )));
        }
        st.agent_dir = u8::try_from(agent_dir)
            .ok()
            .filter(|&d| d < 4)
            .ok_or_else(|| {
                PyValueError::new_err(format!(
                    "agent_dir {agent_dir} is out of range: use 0 east, 1 south, 2 west, 3 north"
                ))
            })?;
        st.carrying = match carrying {
            None => None,
            Some((t, c, s)) => Some(cell_of([t, c, s], "carrying")?),
        };
        st.step_count = u32::try_from(step_count).map_err(|_| {
            PyValueError::new_err(format!(
                "step_count {step_count} is out of range: use 0 <= step_count < 2**32"
            ))
        })?;
        match spec.kind {
            EnvKind::GoToDoor => {
                let p = target_pos.ok_or_else(|| {
                    PyValueError::new_err("GoToDoor needs target_pos, the target door's (x, y)")
                })?;
                let t = pos_in(p, w, h, "target_pos")?;
                let d = st.grid.get(t.0 as usize, t.1 as usize);
                if d.kind != obj::DOOR {
                    return Err(PyValueError::new_err(format!(
                        "target_pos ({}, {}) is not a door: use the target door's cell",
                        p.0, p.1
                    )));
                }
                st.target = Some(t);
                st.target_color = d.color;
            }
            EnvKind::RedBlueDoors => {
                st.red_door = door_of_color(&st.grid, color::RED);
                st.blue_door = door_of_color(&st.grid, color::BLUE);
                if st.red_door.is_none() || st.blue_door.is_none() {
                    return Err(PyValueError::new_err(
                        "a RedBlueDoors grid needs a red and a blue door",
                    ));
                }
            }
            _ => {}
        }
        self.env_mut().state = st;
        self.version += 1;
        self.current_obs(py)
    }

    /// `get_frame(highlight=True, tile_size=32, agent_pov=False)`: the reference's RGB frame,
    /// `(height, width, 3)` uint8, pixel for pixel.
    #[pyo3(signature = (highlight = true, tile_size = 32, agent_pov = false))]
    fn get_frame<'py>(
        &mut self,
        py: Python<'py>,
        highlight: bool,
        tile_size: i64,
        agent_pov: bool,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let o = super::frames::opts(highlight, tile_size, agent_pov)?;
        Ok(super::frames::frame(py, self.env_mut(), o))
    }

    /// `gen_obs_grid(agent_view_size)`: `(encoding, mask)`, the view grid's `(n, n, 3)`
    /// encoding `[i][j]` (invisible cells empty, the agent's cell what it carries) and its
    /// `(n, n)` visibility.
    #[pyo3(signature = (agent_view_size = 7))]
    #[allow(clippy::type_complexity)]
    fn gen_obs_grid<'py>(
        &mut self,
        py: Python<'py>,
        agent_view_size: i64,
    ) -> PyResult<(Bound<'py, PyArray3<u8>>, Bound<'py, numpy::PyArray2<bool>>)> {
        super::frames::obs_grid(py, self.env_mut(), agent_view_size)
    }

    /// The grid's `encode()`: `(W, H, 3)` uint8 indexed `[x][y]`, without the agent.
    fn grid_encode<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray3<u8>> {
        let g = &self.env_mut().state.grid;
        let (w, h) = (g.width, g.height);
        let mut out = vec![0u8; w * h * 3];
        for x in 0..w {
            for y in 0..h {
                let k = (x * h + y) * 3;
                out[k..k + 3].copy_from_slice(&g.get(x, y).encode());
            }
        }
        let view = ArrayView3::from_shape((w, h, 3), &out[..]).expect("W x H x 3 bytes");
        PyArray3::from_array(py, &view)
    }

    /// What the agent carries, as a `(type, color, state)` triple, or `None`.
    #[getter]
    fn carrying(&mut self) -> Option<(u8, u8, u8)> {
        self.env_mut()
            .state
            .carrying
            .map(|c| (c.kind, c.color, c.state))
    }

    /// A counter bumped by every `reset`, `step` and `set_state`.
    #[getter]
    fn version(&self) -> u64 {
        self.version
    }

    /// The layout RNG's numpy `PCG64` state: `(state, inc, has_uint32, uinteger)`.
    fn rng_state(&mut self) -> (u128, u128, bool, u32) {
        let (s, i, b) = self.env_mut().rng_state();
        (s, i, b.is_some(), b.unwrap_or(0))
    }

    /// Continues the layout RNG from a numpy `PCG64` state (`bit_generator.state`).
    fn set_rng_state(
        &mut self,
        state: u128,
        inc: u128,
        has_uint32: bool,
        uinteger: u32,
    ) -> PyResult<()> {
        let buffered = has_uint32.then_some(uinteger);
        if self.env_mut().set_rng_state(state, inc, buffered) {
            Ok(())
        } else {
            Err(PyValueError::new_err(format!(
                "PCG64 increment {inc} is even: pass a numpy PCG64 state (its increment is odd)"
            )))
        }
    }

    /// The grid's width.
    #[getter]
    fn width(&mut self) -> usize {
        self.env_mut().spec.grid_size().0
    }
    /// The grid's height.
    #[getter]
    fn height(&mut self) -> usize {
        self.env_mut().spec.grid_size().1
    }
    /// The step limit.
    #[getter]
    fn max_steps(&mut self) -> u32 {
        self.env_mut().spec.max_steps()
    }
    /// The agent's cell `(x, y)`.
    #[getter]
    fn agent_pos(&mut self) -> (u8, u8) {
        self.env_mut().state.agent_pos
    }
    /// The agent's direction (0 east, 1 south, 2 west, 3 north).
    #[getter]
    fn agent_dir(&mut self) -> u8 {
        self.env_mut().state.agent_dir
    }
    /// Steps taken in this episode.
    #[getter]
    fn step_count(&mut self) -> u32 {
        self.env_mut().state.step_count
    }
    /// The mission string.
    #[getter]
    fn mission(&mut self, py: Python<'_>) -> Py<PyString> {
        let env = self.env.get_mut().unwrap_or_else(|p| p.into_inner());
        self.missions[mission_key(env.spec.kind, &env.state)].clone_ref(py)
    }
    /// Every mission string the task can have.
    #[getter]
    fn missions(&self, py: Python<'_>) -> Vec<Py<PyString>> {
        self.missions.iter().map(|m| m.clone_ref(py)).collect()
    }
    /// Whether occlusion is off.
    #[getter]
    fn see_through_walls(&mut self) -> bool {
        self.env_mut().spec.kind.see_through_walls()
    }
    /// Whether the image is the full grid (`FullyObsWrapper`).
    #[getter]
    fn full_obs(&self) -> bool {
        self.full_obs
    }
    /// The image's shape.
    #[getter]
    fn image_shape(&mut self) -> (usize, usize, usize) {
        let spec = self.env_mut().spec;
        if self.full_obs {
            let (w, h) = spec.grid_size();
            (w, h, 3)
        } else {
            (VIEW, VIEW, 3)
        }
    }
}
