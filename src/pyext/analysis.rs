//! `verify` from Python: the command line's option checks, `verify::run` and its JSON writer,
//! so the result is the same bytes as `rewardbias verify --format json` (with
//! `--reward-table FILE --table-kind K` for `solve_table`, which writes a user's in-memory table
//! to a file first).

use pyo3::prelude::*;

use crate::verify;
use crate::verify::flags::{verify_options_from_flags, VerifyFlags};

/// `verify --format json` with these flags; the JSON text (one object, as the command prints
/// it without the trailing newline). Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (gamma, env, reward, variant, horizon, expert, thresholds, reward_scale, eps = None, dac_absorbing = None, reward_table = None, table_kind = None, discriminator = None, d_off = None))]
#[allow(clippy::too_many_arguments)]
pub fn verify_json(
    py: Python<'_>,
    gamma: String,
    env: Vec<String>,
    reward: Vec<String>,
    variant: String,
    horizon: String,
    expert: String,
    thresholds: bool,
    reward_scale: String,
    eps: Option<String>,
    dac_absorbing: Option<String>,
    reward_table: Option<std::path::PathBuf>,
    table_kind: Option<String>,
    discriminator: Option<String>,
    d_off: Option<String>,
) -> PyResult<String> {
    let flags = VerifyFlags {
        gamma,
        env,
        reward,
        variant,
        horizon,
        expert,
        thresholds,
        reward_scale,
        eps,
        dac_absorbing,
        discriminator: discriminator.unwrap_or_else(|| "action".into()),
        d_off,
        reward_table,
        table_kind,
    };
    let opts = verify_options_from_flags(&flags).map_err(super::to_py)?;
    let report = py
        .detach(|| verify::run(&opts, |_| {}))
        .map_err(super::to_py)?;
    Ok(verify::output::json(&report))
}
