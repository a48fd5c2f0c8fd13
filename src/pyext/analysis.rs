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

/// `predict --format json` with these flags; the JSON text. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (env, reward, gamma = None, variant = None, class_ = "both".to_string(), steps = None, scenario = None))]
pub fn predict_json(
    py: Python<'_>,
    env: Vec<String>,
    reward: Vec<String>,
    gamma: Option<String>,
    variant: Option<String>,
    class_: String,
    steps: Option<u64>,
    scenario: Option<std::path::PathBuf>,
) -> PyResult<String> {
    use crate::predict::command::ClassChoice;
    let class = match class_.as_str() {
        "tabular" => ClassChoice::Tabular,
        "linear" => ClassChoice::Linear,
        "both" => ClassChoice::Both,
        other => {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "class `{other}`: use tabular, linear or both"
            )))
        }
    };
    let variant = match variant {
        None => None,
        Some(v) => Some(
            v.parse::<crate::envs::Variant>()
                .map_err(pyo3::exceptions::PyValueError::new_err)?,
        ),
    };
    let args = crate::predict::command::Args {
        envs: env,
        rewards: reward,
        gamma,
        variant,
        class,
        format: crate::predict::Format::Json,
        steps,
        scenario,
        output: None,
    };
    let plan = args.options().map_err(super::to_py)?.plan;
    let p = py
        .detach(|| crate::predict::predict(&plan))
        .map_err(super::to_py)?;
    Ok(crate::predict::render(&p, crate::predict::Format::Json))
}
