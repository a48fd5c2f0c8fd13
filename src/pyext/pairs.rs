//! `rewardbias.pairs()`: every reachable state-action pair of a task ([`Pairs`]) as numpy
//! arrays, with the ids of `rewardbias states --pairs` (the arrays of its npz, plus the pair
//! ids and the exact initial probabilities as strings).

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use rewardbias::envs::obs::VIEW;
use rewardbias::envs::Action;
use rewardbias::mdp::pairs::{End, Pairs};

/// What [`pairs_arrays`] computes without the GIL: the arrays as flat vectors.
struct Flat {
    n: usize,
    grid: (usize, usize),
    next: Vec<i64>,
    end: Vec<u8>,
    image: Vec<u8>,
    full_image: Vec<u8>,
    direction: Vec<u8>,
    mission_id: Vec<u8>,
    missions: Vec<String>,
    initial_p: Vec<f64>,
    initial_p_exact: Vec<String>,
    shortest: Vec<u8>,
    expert: Vec<i8>,
}

fn flatten(p: &Pairs) -> Flat {
    let n = p.n_states();
    let (w, h) = p.spec().grid_size();
    let rewardbias::mdp::pairs::StateObservations {
        image,
        full_image,
        missions,
        mission_id,
    } = p.state_observations();
    let n_pairs = p.n_pairs();
    Flat {
        n,
        grid: (w, h),
        next: (0..n_pairs)
            .map(|k| p.next_state(k).map_or(-1, i64::from))
            .collect(),
        end: (0..n_pairs)
            .map(|k| match p.end(k) {
                None => 0,
                Some(End::Success) => 1,
                Some(End::Failure) => 2,
            })
            .collect(),
        image,
        full_image,
        direction: p.states.iter().map(|s| s.agent_dir).collect(),
        mission_id,
        missions,
        initial_p: p
            .initial_p
            .iter()
            .map(|q| rewardbias::rational::to_f64(q))
            .collect(),
        initial_p_exact: p
            .initial_p
            .iter()
            .map(rewardbias::rational::format)
            .collect(),
        shortest: p.shortest.clone(),
        expert: (0..n as u32)
            .map(|s| p.first_expert(s).map_or(-1, |a| a as i8))
            .collect(),
    }
}

/// The pairs of a task as a dict of numpy arrays (see `docs/pairs.md` for their layout):
/// per pair `id`, `state`, `action`, `next` (-1: the step ends the episode), `end` (0 none,
/// 1 success, 2 failure); per state `image`, `full_image`, `direction`, `mission_id`,
/// `initial_p` (float64), `initial_p_exact` ("a/b" strings), `shortest` (the bitmask of the
/// actions on a shortest path to success) and `expert` (the oracle's expert action, the
/// lowest-index one of `shortest`, -1 if none); `missions` (strings).
/// Enumerates without the GIL.
#[pyfunction]
pub fn pairs_arrays<'py>(
    py: Python<'py>,
    env: &str,
    variant: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = super::spec_of(env, variant)?;
    let f = py.detach(|| flatten(&Pairs::build(spec)));
    let na = Action::COUNT;
    let n_pairs = f.n * na;
    let (w, h) = f.grid;
    let d = PyDict::new(py);
    d.set_item(
        "id",
        PyArray1::from_vec(py, (0..n_pairs as i64).collect::<Vec<i64>>()),
    )?;
    d.set_item(
        "state",
        PyArray1::from_vec(py, (0..n_pairs).map(|k| (k / na) as u32).collect()),
    )?;
    d.set_item(
        "action",
        PyArray1::from_vec(py, (0..n_pairs).map(|k| (k % na) as u8).collect()),
    )?;
    d.set_item("next", PyArray1::from_vec(py, f.next))?;
    d.set_item("end", PyArray1::from_vec(py, f.end))?;
    d.set_item(
        "image",
        PyArray1::from_vec(py, f.image).reshape([f.n, VIEW, VIEW, 3])?,
    )?;
    d.set_item(
        "full_image",
        PyArray1::from_vec(py, f.full_image).reshape([f.n, w, h, 3])?,
    )?;
    d.set_item("direction", PyArray1::from_vec(py, f.direction))?;
    d.set_item("mission_id", PyArray1::from_vec(py, f.mission_id))?;
    d.set_item("missions", f.missions)?;
    d.set_item("initial_p", PyArray1::from_vec(py, f.initial_p))?;
    d.set_item("initial_p_exact", f.initial_p_exact)?;
    d.set_item("shortest", PyArray1::from_vec(py, f.shortest))?;
    d.set_item("expert", PyArray1::from_vec(py, f.expert))?;
    Ok(d)
}
