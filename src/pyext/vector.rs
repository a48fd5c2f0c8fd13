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

use super::single::{image_len, mission_key, missions, write_image};
use buffers::Buffers;
use rayon::prelude::*;

use crate::envs::obs::OBS_LEN;
use crate::envs::{Action, EnvKind, EnvSpec, Variant};

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Autoreset {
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
    envs: Mutex<Vec<crate::envs::Env>>,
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

/// Envs per thread from which observations without occlusion are computed from the grid
/// directly (`Env::set_direct_see_through_obs`): each env's prepared grid no longer stays in
/// the core's caches until its next turn. Set from `cargo bench --bench vec_obs_bench --
/// --num-envs N` (one thread, steps per CPU second, this 2-core machine): Empty and
/// DistShift1 gain from the prepared grid at 32 to 512 envs (1.1x to 1.5x) and lose at 1024
/// (direct 1.1x and 1.4x faster).
const DIRECT_SEE_THROUGH_FROM: usize = 768;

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
fn obs_mode(e: &mut crate::envs::Env, kind: EnvKind, envs_per_thread: usize) {
    match kind {
        EnvKind::GoToDoor => e.set_overlay_see_through_obs(true),
        EnvKind::RedBlueDoors => e.set_shared_obs(true),
        _ => e.set_direct_see_through_obs(direct_see_through(envs_per_thread)),
    }
}

/// SAME_STEP's record of an ended episode: (env, final image, final direction, mission key).
type Final = (usize, Vec<u8>, u8, usize);

/// What every env of a step shares.
#[derive(Clone, Copy)]
struct How {
    len: usize,
    full_obs: bool,
    spec: EnvSpec,
    mode: Autoreset,
}

/// A run of envs with their slices of the outputs: what one thread steps.
struct Chunk<'a> {
    envs: &'a mut [crate::envs::Env],
    img: &'a mut [u8],
    dir: &'a mut [i64],
    rew: &'a mut [f64],
    term: &'a mut [bool],
    trunc: &'a mut [bool],
    ended: &'a mut [bool],
    keys: &'a mut [u8],
    /// The actions, already checked to be in 0..=6.
    acts: &'a [i64],
}

impl<'a> Chunk<'a> {
    /// Consecutive chunks of `size` envs (the last may be shorter).
    fn split(self, size: usize, len: usize) -> Vec<Chunk<'a>> {
        // Every slice has one entry (or `len` bytes) per env, so all run out together.
        fn next<T>(o: Option<T>) -> T {
            o.expect("slices of one length per env")
        }
        let mut out = Vec::new();
        let envs = self.envs.chunks_mut(size);
        let mut img = self.img.chunks_mut(size * len);
        let mut dir = self.dir.chunks_mut(size);
        let mut rew = self.rew.chunks_mut(size);
        let mut term = self.term.chunks_mut(size);
        let mut trunc = self.trunc.chunks_mut(size);
        let mut ended = self.ended.chunks_mut(size);
        let mut keys = self.keys.chunks_mut(size);
        let mut acts = self.acts.chunks(size);
        for e in envs {
            out.push(Chunk {
                envs: e,
                img: next(img.next()),
                dir: next(dir.next()),
                rew: next(rew.next()),
                term: next(term.next()),
                trunc: next(trunc.next()),
                ended: next(ended.next()),
                keys: next(keys.next()),
                acts: next(acts.next()),
            });
        }
        out
    }

    /// Steps (or autoresets) every env; `base` is the first env's index. Returns SAME_STEP's
    /// final observations.
    fn step(self, base: usize, how: How) -> Vec<Final> {
        use EnvKind as K;
        use Variant as V;
        // The usual case (NEXT_STEP, egocentric images) has a copy of the loop per task, with
        // the mode, the image size and the task's dynamics folded in (`Env::step_as`; a call
        // to the general step was about 20 instructions a step more).
        if how.mode == Autoreset::NextStep && !how.full_obs {
            let how = How {
                len: OBS_LEN,
                full_obs: false,
                mode: Autoreset::NextStep,
                ..how
            };
            let with = |kind, variant| How {
                spec: EnvSpec::new(kind, variant),
                ..how
            };
            match (how.spec.kind, how.spec.variant) {
                (K::Empty, V::Paper) => self.step_with(base, with(K::Empty, V::Paper)),
                (K::Empty, V::Reference) => self.step_with(base, with(K::Empty, V::Reference)),
                (K::DoorKey, V::Paper) => self.step_with(base, with(K::DoorKey, V::Paper)),
                (K::DoorKey, V::Reference) => self.step_with(base, with(K::DoorKey, V::Reference)),
                (K::DistShift1, V::Paper) => self.step_with(base, with(K::DistShift1, V::Paper)),
                (K::DistShift1, V::Reference) => {
                    self.step_with(base, with(K::DistShift1, V::Reference))
                }
                (K::GoToDoor, V::Paper) => self.step_with(base, with(K::GoToDoor, V::Paper)),
                (K::GoToDoor, V::Reference) => {
                    self.step_with(base, with(K::GoToDoor, V::Reference))
                }
                (K::RedBlueDoors, V::Paper) => {
                    self.step_with(base, with(K::RedBlueDoors, V::Paper))
                }
                (K::RedBlueDoors, V::Reference) => {
                    self.step_with(base, with(K::RedBlueDoors, V::Reference))
                }
            }
        } else {
            self.step_with(base, how)
        }
    }

    /// [`Chunk::step`]'s loop.
    #[inline(always)]
    fn step_with(self, base: usize, how: How) -> Vec<Final> {
        let How {
            len,
            full_obs,
            spec,
            mode,
        } = how;
        let kind = spec.kind;
        let mut finals = Vec::new();
        // Every slice cut to the number of envs, so that indexing by env needs no checks.
        let n = self.envs.len();
        let (rew, term, trunc) = (
            &mut self.rew[..n],
            &mut self.term[..n],
            &mut self.trunc[..n],
        );
        let (ended, dir, keys) = (
            &mut self.ended[..n],
            &mut self.dir[..n],
            &mut self.keys[..n],
        );
        let acts = &self.acts[..n];
        let images = self.img[..n * len].chunks_exact_mut(len);
        for ((i, e), im) in self.envs.iter_mut().enumerate().zip(images) {
            let (reward, terminated, truncated) = if mode == Autoreset::NextStep && ended[i] {
                e.reset(None);
                (0.0, false, false)
            } else {
                let o = e.step_as(spec, Action::ALL[acts[i] as usize]);
                if mode == Autoreset::SameStep && (o.terminated || o.truncated) {
                    write_image(e, full_obs, im);
                    finals.push((
                        base + i,
                        im.to_vec(),
                        e.state.agent_dir,
                        mission_key(kind, &e.state),
                    ));
                    e.reset(None);
                }
                (o.reward, o.terminated, o.truncated)
            };
            rew[i] = reward;
            term[i] = terminated;
            trunc[i] = truncated;
            ended[i] = mode != Autoreset::SameStep && (terminated || truncated);
            write_image(e, full_obs, im);
            dir[i] = e.state.agent_dir as i64;
            keys[i] = mission_key(kind, &e.state) as u8;
        }
        finals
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
        let envs: Vec<crate::envs::Env> = (0..num_envs)
            .map(|_| {
                let mut e = crate::envs::Env::new(spec);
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
        let finals = py.detach(|| match pool {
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
        });
        drop((img_rw, dir_rw, term_rw, trunc_rw, rew_rw));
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
