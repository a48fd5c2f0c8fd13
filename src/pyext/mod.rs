//! The Python extension module `rewardbias._core`: the crate `rewardbias-python` of the
//! workspace, over the `rewardbias` library, built by maturin (pyproject.toml).
//!
//! Thin bindings only: the envs of [`rewardbias::envs`] stepped with their observations written
//! straight into numpy arrays ([`single`], [`vector`]), `verify` and `phase` run through the
//! command line's own option checks and JSON writers ([`analysis`], [`phase`]), and a task's
//! state-action pairs as numpy arrays ([`pairs`]). The Python package around it
//! (`src/python/rewardbias/`) adds the Gymnasium classes and registration.
//!
//! Errors: bad input raises `ValueError` (or the exception class the Python package installs
//! for invalid actions) with the command line's message; a Rust panic surfaces as PyO3's
//! `PanicException` and never takes the interpreter down.

mod analysis;
mod frames;
mod pairs;
mod phase;
mod single;
mod vector;

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

use rewardbias::envs::{Action, EnvKind, EnvSpec, Variant};
use rewardbias::error::Error;

/// The exception class raised for an action outside 0..=6 (set by the Python package to a
/// subclass of both `ValueError` and `gymnasium.error.InvalidAction`).
static INVALID_ACTION: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// A crate error as a Python exception: bad input is a `ValueError`, a file that cannot be
/// read (a table's path) an `OSError`.
fn to_py(e: Error) -> PyErr {
    match e {
        Error::Usage(_) | Error::Malformed { .. } => PyValueError::new_err(e.to_string()),
        Error::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The env named by a gymnasium id or short name, with its rules.
fn spec_of(name: &str, variant: &str) -> PyResult<EnvSpec> {
    let kind: EnvKind = name.parse().map_err(PyValueError::new_err)?;
    let variant: Variant = variant.parse().map_err(PyValueError::new_err)?;
    Ok(EnvSpec::new(kind, variant))
}

/// The action with this index, or the invalid-action exception.
fn action_of(py: Python<'_>, a: i64) -> PyResult<Action> {
    match u8::try_from(a).ok().and_then(Action::from_index) {
        Some(x) => Ok(x),
        None => Err(invalid_action(py, a)),
    }
}

fn invalid_action(py: Python<'_>, a: i64) -> PyErr {
    let msg = format!(
        "invalid action {a}: use an integer in 0..=6 (0 left, 1 right, 2 forward, 3 pickup, \
         4 drop, 5 toggle, 6 done)"
    );
    match INVALID_ACTION.get(py) {
        Some(t) => PyErr::from_type(t.bind(py).clone(), msg),
        None => PyValueError::new_err(msg),
    }
}

/// Installs the exception class for invalid actions (once, at import).
#[pyfunction]
fn _set_invalid_action_error(py: Python<'_>, cls: Bound<'_, PyType>) {
    // A second import of the package passes the same class again; the first one stays.
    let _ = INVALID_ACTION.set(py, cls.unbind());
}

/// Panics on purpose, so that the tests can check a panic never crashes the interpreter.
#[pyfunction]
fn _panic_for_test() {
    panic!("deliberate panic from rewardbias._panic_for_test");
}

/// The gymnasium ids of the five tasks, in the analysis's order.
#[pyfunction]
fn gym_ids() -> Vec<&'static str> {
    EnvKind::ALL.iter().map(|k| k.gym_id()).collect()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<single::Env>()?;
    m.add_class::<vector::VecEnv>()?;
    m.add_function(wrap_pyfunction!(analysis::verify_json, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::predict_json, m)?)?;
    m.add_function(wrap_pyfunction!(pairs::pairs_arrays, m)?)?;
    m.add_function(wrap_pyfunction!(phase::phase_json, m)?)?;
    m.add_function(wrap_pyfunction!(gym_ids, m)?)?;
    m.add_function(wrap_pyfunction!(frames::_render_tile, m)?)?;
    m.add_function(wrap_pyfunction!(_set_invalid_action_error, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
