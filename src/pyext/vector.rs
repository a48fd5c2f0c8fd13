//! N envs stepped in Rust per call, their observations, rewards and flags written straight
//! into numpy arrays this object owns: no per-env Python work except where Gymnasium's
//! `SAME_STEP` autoreset asks for each ended episode's final observation.
//!
//! The autoreset modes are Gymnasium's (`gymnasium.vector.AutoresetMode`), with
//! `SyncVectorEnv`'s exact semantics, so a native vector env equals N single envs stepped by
//! `SyncVectorEnv`.

use std::sync::Mutex;

use numpy::{PyArray1, PyArray4, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyString, PyTuple};

mod buffers;
mod chunk;
mod modes;

use super::single::{image_len, mission_key, missions, write_image};
use buffers::Buffers;
use chunk::{Chunk, Final, How};
use modes::obs_mode;
use rayon::prelude::*;

use rewardbias::envs::{Action, EnvSpec};

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Autoreset {
    /// An ended env is reset by the next `step` (whose action it ignores).
    NextStep,
    /// An ended env is reset within the same `step`; the final observation goes to `info`.
    SameStep,
    /// The caller resets ended envs (`reset` with a mask).
    Disabled,
}

/// N envs of one task.
#[pyclass(module = "rewardbias._core")]
pub struct VecEnv {
    envs: Mutex<Vec<rewardbias::envs::Env>>,
    spec: EnvSpec,
    full_obs: bool,
    autoreset: Autoreset,
    ended: Vec<bool>,
    buf: Buffers,
    /// `buf` was returned by a `step` with `copy`: the next call writes others unless the
    /// caller has dropped it ([`Buffers::only_ours`]).
    buf_handed_out: bool,
    /// The batch before `buf`, kept to be written again once the caller drops it: in the
    /// usual loop (`obs = env.step(a)`) the caller still holds the last batch while it asks
    /// for the next, but no longer the one before.
    spare: Option<Buffers>,
    missions: Vec<Py<PyString>>,
    /// Each env's mission (index into `missions`).
    mission_keys: Vec<u8>,
    mission_tuple: Py<PyTuple>,
    /// The keys of `mission_tuple`'s entries.
    tuple_keys: Vec<u8>,
    /// `num_threads > 1`: the threads that step the envs, in contiguous runs.
    pool: Option<rayon::ThreadPool>,
}

/// What one batched call returns: `(image, direction, mission, reward, terminated,
/// truncated, finals)`, `finals` being `SAME_STEP`'s `[(i, final_image, final_direction,
/// final_mission)]`.
type Batch<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Py<PyTuple>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Vec<(usize, Bound<'py, PyAny>, u8, Py<PyString>)>,
);

impl VecEnv {
    fn image_shape(&self) -> (usize, usize) {
        if self.full_obs {
            self.spec.grid_size()
        } else {
            (7, 7)
        }
    }

    /// Brings the mission tuple up to date with `mission_keys`. While this object holds the
    /// only reference to its tuple (the caller dropped the last batch), no one can see the
    /// tuple change, so only the changed slots are replaced; otherwise a new tuple is made.
    /// GoToDoor's missions change every episode, and a new tuple of 1024 entries each call
    /// was about 50 instructions a step.
    fn refresh_missions(&mut self, py: Python<'_>) -> PyResult<()> {
        let t = self.mission_tuple.bind(py);
        // SAFETY: `t` is a live object and the GIL is held.
        let only_ours = unsafe { pyo3::ffi::Py_REFCNT(t.as_ptr()) } == 1;
        if only_ours && t.len() == self.mission_keys.len() {
            let keys = self.mission_keys.iter().zip(self.tuple_keys.iter_mut());
            for (i, (&k, old)) in keys.enumerate() {
                if k != *old {
                    let item = self.missions[k as usize].clone_ref(py).into_ptr();
                    // SAFETY: `t` is a tuple, `i` is in range and the tuple is referenced
                    // only by `self` (checked above, and the GIL is held); `PyTuple_SetItem`
                    // steals `item` and releases the slot's previous string (which
                    // `self.missions` still holds).
                    if unsafe { pyo3::ffi::PyTuple_SetItem(t.as_ptr(), i as isize, item) } != 0 {
                        return Err(PyErr::fetch(py));
                    }
                    *old = k;
                }
            }
        } else if self.tuple_keys != self.mission_keys || t.len() != self.mission_keys.len() {
            let items = self
                .mission_keys
                .iter()
                .map(|&k| &self.missions[k as usize]);
            self.mission_tuple = PyTuple::new(py, items)?.unbind();
            self.tuple_keys.clone_from(&self.mission_keys);
        }
        Ok(())
    }

    /// `step`'s checks, in this order: one action per env, each in 0..=6, and no ended env
    /// when autoreset is disabled. Returns the actions as a slice.
    fn checked_actions<'a>(
        &self,
        py: Python<'_>,
        actions: &'a PyReadonlyArray1<'_, i64>,
    ) -> PyResult<&'a [i64]> {
        let n = self.ended.len();
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "got {} actions for {n} envs: pass one action per env",
                actions.len()
            )));
        }
        let acts = actions.as_slice()?;
        // One check over the whole batch (vectorised), then a table lookup per env in the
        // loop: a fallible conversion call per env was 17 instructions a step.
        if let Some(&bad) = acts
            .iter()
            .find(|&&a| !(0..Action::COUNT as i64).contains(&a))
        {
            return Err(super::action_of(py, bad).expect_err("an action outside 0..=6"));
        }
        if self.autoreset == Autoreset::Disabled {
            if let Some(i) = self.ended.iter().position(|&e| e) {
                return Err(PyValueError::new_err(format!(
                    "env {i} has ended and autoreset is disabled: reset it first \
                     (reset(options={{'reset_mask': mask}}))"
                )));
            }
        }
        Ok(acts)
    }

    /// Which arrays `step` writes: its own, or, when the caller may still hold them, new ones.
    fn choose_buffers(&mut self, py: Python<'_>, copy: bool) {
        let n = self.ended.len();
        if (copy || self.buf_handed_out) && !self.buf.only_ours(py) {
            // With `copy`, this step writes new arrays and returns them as they are (the
            // caller's from before are left alone): the same result as writing the arrays
            // kept here and returning copies, without the copy (a second pass over every
            // image). The batch before, once the caller has dropped it, is written again
            // instead (no allocation).
            let fresh = match self.spare.take() {
                Some(b) if b.only_ours(py) => b,
                _ => Buffers::for_step(py, n, self.image_shape()),
            };
            self.spare = Some(std::mem::replace(&mut self.buf, fresh));
        }
        self.buf_handed_out = copy;
    }

    /// Steps every env into the current arrays, on the pool's threads when there is one,
    /// without the GIL. Returns SAME_STEP's final observations.
    fn step_into_buffers(&mut self, py: Python<'_>, acts: &[i64]) -> PyResult<Vec<Final>> {
        let n = self.ended.len();
        let len = image_len(self.spec, self.full_obs);
        let (full_obs, mode) = (self.full_obs, self.autoreset);
        let image = self.buf.image.bind(py).clone();
        let direction = self.buf.direction.bind(py).clone();
        let terminated = self.buf.terminated.bind(py).clone();
        let truncated = self.buf.truncated.bind(py).clone();
        let reward = self.buf.reward.bind(py).clone();
        let mut img_rw = image.readwrite();
        let mut dir_rw = direction.readwrite();
        let mut term_rw = terminated.readwrite();
        let mut trunc_rw = truncated.readwrite();
        let mut rew_rw = reward.readwrite();
        let (img, dir, term, trunc, rew) = (
            img_rw.as_slice_mut()?,
            dir_rw.as_slice_mut()?,
            term_rw.as_slice_mut()?,
            trunc_rw.as_slice_mut()?,
            rew_rw.as_slice_mut()?,
        );
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        let chunk = Chunk {
            envs,
            img,
            dir,
            rew,
            term,
            trunc,
            ended: &mut self.ended,
            keys: &mut self.mission_keys,
            acts,
        };
        let how = How {
            len,
            full_obs,
            spec: self.spec,
            mode,
        };
        let pool = self.pool.as_ref();
        Ok(py.detach(|| match pool {
            None => chunk.step(0, how),
            Some(pool) => {
                let parts = chunk.split(n.div_ceil(pool.current_num_threads()), len);
                let size = parts[0].envs.len();
                let results: Vec<Vec<Final>> = pool.install(|| {
                    parts
                        .into_par_iter()
                        .enumerate()
                        .map(|(j, c)| c.step(j * size, how))
                        .collect()
                });
                results.into_iter().flatten().collect()
            }
        }))
    }

    /// The outputs, copied when `copy` (the arrays are rewritten by the next call).
    fn batch<'py>(
        &self,
        py: Python<'py>,
        copy: bool,
        finals: Vec<(usize, Bound<'py, PyAny>, u8, Py<PyString>)>,
    ) -> PyResult<Batch<'py>> {
        let out = |a: Bound<'py, PyAny>| -> PyResult<Bound<'py, PyAny>> {
            if copy {
                a.call_method0(pyo3::intern!(py, "copy"))
            } else {
                Ok(a)
            }
        };
        Ok((
            out(self.buf.image.bind(py).clone().into_any())?,
            out(self.buf.direction.bind(py).clone().into_any())?,
            self.mission_tuple.clone_ref(py),
            out(self.buf.reward.bind(py).clone().into_any())?,
            out(self.buf.terminated.bind(py).clone().into_any())?,
            out(self.buf.truncated.bind(py).clone().into_any())?,
            finals,
        ))
    }
}

#[pymethods]
impl VecEnv {
    /// `VecEnv(name, num_envs, variant="reference", full_obs=False, autoreset="next_step",
    /// num_threads=1)`. Each env is stepped on its own state only, so the results do not
    /// depend on `num_threads`.
    #[new]
    #[pyo3(signature = (name, num_envs, variant = "reference", full_obs = false, autoreset = "next_step", num_threads = 1))]
    fn new(
        py: Python<'_>,
        name: &str,
        num_envs: usize,
        variant: &str,
        full_obs: bool,
        autoreset: &str,
        num_threads: usize,
    ) -> PyResult<Self> {
        let spec = super::spec_of(name, variant)?;
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs is 0: use at least one env"));
        }
        let autoreset = match autoreset {
            "next_step" => Autoreset::NextStep,
            "same_step" => Autoreset::SameStep,
            "disabled" => Autoreset::Disabled,
            x => {
                return Err(PyValueError::new_err(format!(
                    "unknown autoreset mode '{x}': use next_step, same_step or disabled"
                )))
            }
        };
        if num_threads == 0 {
            return Err(PyValueError::new_err(
                "num_threads is 0: use 1 (step in the calling thread) or more",
            ));
        }
        let pool = if num_threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(num_threads)
                    .build()
                    .map_err(|e| {
                        PyValueError::new_err(format!("num_threads {num_threads}: {e}"))
                    })?,
            )
        } else {
            None
        };
        let (iw, ih) = if full_obs { spec.grid_size() } else { (7, 7) };
        let per_thread = num_envs.div_ceil(num_threads);
        let envs: Vec<rewardbias::envs::Env> = (0..num_envs)
            .map(|_| {
                let mut e = rewardbias::envs::Env::new(spec);
                obs_mode(&mut e, spec.kind, per_thread);
                e
            })
            .collect();
        let mission_keys = envs
            .iter()
            .map(|e| mission_key(spec.kind, &e.state) as u8)
            .collect();
        let buf = Buffers {
            image: PyArray4::zeros(py, [num_envs, iw, ih, 3], false).unbind(),
            direction: PyArray1::zeros(py, [num_envs], false).unbind(),
            reward: PyArray1::zeros(py, [num_envs], false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
        };
        let mut v = VecEnv {
            envs: Mutex::new(envs),
            spec,
            full_obs,
            autoreset,
            ended: vec![false; num_envs],
            buf,
            buf_handed_out: false,
            spare: None,
            missions: missions(py, spec.kind),
            mission_keys,
            mission_tuple: PyTuple::empty(py).unbind(),
            tuple_keys: Vec::new(),
            pool,
        };
        v.refresh_missions(py)?;
        Ok(v)
    }

    /// Resets the envs where `mask` is true (all without a mask), env `i` with `seeds[i]`
    /// (`None`: its stream continued). Returns the batch (reward and flags of reset envs 0).
    #[pyo3(signature = (seeds, mask = None, copy = true))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        mask: Option<Vec<bool>>,
        copy: bool,
    ) -> PyResult<Batch<'py>> {
        let n = self.ended.len();
        if seeds.len() != n || mask.as_ref().is_some_and(|m| m.len() != n) {
            return Err(PyValueError::new_err(format!(
                "seeds and reset_mask need one entry per env ({n})"
            )));
        }
        if self.buf_handed_out && !self.buf.only_ours(py) {
            // A reset keeps the entries of the envs it does not reset: start from copies.
            self.buf = self.buf.copied(py)?;
            self.buf_handed_out = false;
        }
        let len = image_len(self.spec, self.full_obs);
        let full_obs = self.full_obs;
        let kind = self.spec.kind;
        let image = self.buf.image.bind(py).clone();
        let direction = self.buf.direction.bind(py).clone();
        let terminated = self.buf.terminated.bind(py).clone();
        let truncated = self.buf.truncated.bind(py).clone();
        let reward = self.buf.reward.bind(py).clone();
        let mut img = image.readwrite();
        let mut dir = direction.readwrite();
        let mut term = terminated.readwrite();
        let mut trunc = truncated.readwrite();
        let mut rew = reward.readwrite();
        let (img, dir, term, trunc, rew) = (
            img.as_slice_mut()?,
            dir.as_slice_mut()?,
            term.as_slice_mut()?,
            trunc.as_slice_mut()?,
            rew.as_slice_mut()?,
        );
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        for i in 0..n {
            if mask.as_ref().is_some_and(|m| !m[i]) {
                continue;
            }
            let e = &mut envs[i];
            e.reset(seeds[i]);
            write_image(e, full_obs, &mut img[i * len..(i + 1) * len]);
            dir[i] = e.state.agent_dir as i64;
            term[i] = false;
            trunc[i] = false;
            rew[i] = 0.0;
            self.ended[i] = false;
            self.mission_keys[i] = mission_key(kind, &e.state) as u8;
        }
        self.refresh_missions(py)?;
        self.batch(py, copy, Vec::new())
    }

    /// Steps every env with its action (`int64`, one per env, each 0..=6), resetting ended
    /// ones by the autoreset mode. Returns the batch.
    #[pyo3(signature = (actions, copy = true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
        copy: bool,
    ) -> PyResult<Batch<'py>> {
        let acts = self.checked_actions(py, &actions)?;
        self.choose_buffers(py, copy);
        let finals = self.step_into_buffers(py, acts)?;
        self.refresh_missions(py)?;
        let (iw, ih) = self.image_shape();
        let finals = finals
            .into_iter()
            .map(|(i, im, d, k)| -> PyResult<_> {
                let a = PyArray1::from_vec(py, im).reshape([iw, ih, 3])?;
                Ok((i, a.into_any(), d, self.missions[k].clone_ref(py)))
            })
            .collect::<PyResult<Vec<_>>>()?;
        self.batch(py, false, finals)
    }

    /// Every env's `get_frame(highlight, tile_size, agent_pov)`: `(num_envs, height, width,
    /// 3)` uint8, on the env's threads when `num_threads > 1`.
    #[pyo3(signature = (highlight = true, tile_size = 32, agent_pov = false))]
    fn get_frames<'py>(
        &mut self,
        py: Python<'py>,
        highlight: bool,
        tile_size: i64,
        agent_pov: bool,
    ) -> PyResult<Bound<'py, PyArray4<u8>>> {
        let o = super::frames::opts(highlight, tile_size, agent_pov)?;
        let envs = self.envs.get_mut().unwrap_or_else(|p| p.into_inner());
        Ok(super::frames::frames(py, envs, o, self.pool.as_ref()))
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.ended.len()
    }
}
