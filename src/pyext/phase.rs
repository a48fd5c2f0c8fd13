//! `phase` from Python: the command line's option checks, `phase::run` and its JSON writer,
//! so the result is the same bytes as `rewardbias phase --format json` with the same flags.

use pyo3::prelude::*;

use crate::phase;
use crate::phase::command::{options_from_flags, PhaseFlags};

/// `phase --format json` with these flags; the JSON text. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (env, support, variant, expert, gammas, thetas, absorbing = None, directions = None))]
#[allow(clippy::too_many_arguments)]
pub fn phase_json(
    py: Python<'_>,
    env: Vec<String>,
    support: Vec<String>,
    variant: String,
    expert: String,
    gammas: String,
    thetas: String,
    absorbing: Option<String>,
    directions: Option<String>,
) -> PyResult<String> {
    let flags = PhaseFlags {
        env,
        support,
        variant,
        expert,
        absorbing,
        gammas,
        thetas,
        directions,
    };
    let opts = options_from_flags(&flags).map_err(super::to_py)?;
    let ph = py
        .detach(|| phase::run(&opts, |_| {}))
        .map_err(super::to_py)?;
    Ok(phase::output::json(&ph))
}
