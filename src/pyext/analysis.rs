//! `verify` from Python: the keyword arguments given fill the command line's own
//! [`Args`] (each one left out keeps the command line's default), checked by
//! [`Args::options`], run by `verify::run` (or, with `mdp`, `mdpfile::rows::run`) and written
//! by its JSON writer, so the result is the same bytes as `rewardbias verify --format json`
//! (with `--reward-table FILE --table-kind K` for `solve_table`, which writes a user's
//! in-memory table to a file first).

use std::path::PathBuf;

use pyo3::prelude::*;

use rewardbias::envs::{EnvKind, Variant};
use rewardbias::error::{Error, Result};
use rewardbias::rewards::RewardFn;
use rewardbias::verify;
use rewardbias::verify::command::{choice, Args};

/// `verify --format json` with these flags (`None` or left out: the command line's default);
/// the JSON text (one object, as the command prints it without the trailing newline). Runs
/// without the GIL.
#[pyfunction]
#[pyo3(signature = (gamma = None, env = Vec::new(), reward = Vec::new(), variant = None, horizon = None, expert = None, thresholds = false, reward_scale = None, eps = None, dac_absorbing = None, reward_table = None, table_kind = None, discriminator = None, d_off = None, mdp = None))]
#[allow(clippy::too_many_arguments)]
pub fn verify_json(
    py: Python<'_>,
    gamma: Option<String>,
    env: Vec<String>,
    reward: Vec<String>,
    variant: Option<String>,
    horizon: Option<String>,
    expert: Option<String>,
    thresholds: bool,
    reward_scale: Option<String>,
    eps: Option<String>,
    dac_absorbing: Option<String>,
    reward_table: Option<PathBuf>,
    table_kind: Option<String>,
    discriminator: Option<String>,
    d_off: Option<String>,
    mdp: Option<PathBuf>,
) -> PyResult<String> {
    let read = || -> Result<Args> {
        let mut a = Args::default();
        a.gamma.gamma = gamma.unwrap_or(a.gamma.gamma);
        a.tasks.env = names(&env, |e| e.parse::<EnvKind>().map_err(Error::Usage))?;
        a.reward = names(&reward, |r| {
            r.parse::<RewardFn>()
                .map_err(|e| Error::Usage(e.to_string()))
        })?;
        if let Some(v) = variant {
            a.tasks.variant = v.parse::<Variant>().map_err(Error::Usage)?;
        }
        if let Some(x) = expert {
            a.expert.expert = choice("expert", &x)?;
        }
        if let Some(d) = discriminator {
            a.discriminator = choice("discriminator", &d)?;
        }
        a.horizon = horizon.unwrap_or(a.horizon);
        a.reward_scale = reward_scale.unwrap_or(a.reward_scale);
        a.thresholds = thresholds;
        (a.eps, a.dac_absorbing, a.d_off) = (eps, dac_absorbing, d_off);
        (a.reward_table, a.table_kind, a.mdp) = (reward_table, table_kind, mdp);
        Ok(a)
    };
    let a = read().map_err(super::to_py)?;
    run_json(py, &a)
}

/// Every name read by `read`, or the first error.
fn names<T>(given: &[String], read: impl Fn(&str) -> Result<T>) -> Result<Vec<T>> {
    given.iter().map(|s| read(s)).collect()
}

/// `verify --format json` with `a`: of the tasks, or of `a.mdp`'s file.
pub(super) fn run_json(py: Python<'_>, a: &Args) -> PyResult<String> {
    let opts = a.options().map_err(super::to_py)?;
    let report = py
        .detach(|| match &a.mdp {
            None => verify::run(&opts, |_| {}),
            Some(p) => rewardbias::mdpfile::rows::run(&opts, p, |_| {}),
        })
        .map_err(super::to_py)?;
    Ok(verify::output::json(&report))
}

/// `predict --format json` with these flags; the JSON text. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (env, reward, gamma = None, variant = None, class_ = "both".to_string(), steps = None, scenario = None, mdp = None))]
#[allow(clippy::too_many_arguments)]
pub fn predict_json(
    py: Python<'_>,
    env: Vec<String>,
    reward: Vec<String>,
    gamma: Option<String>,
    variant: Option<String>,
    class_: String,
    steps: Option<u64>,
    scenario: Option<std::path::PathBuf>,
    mdp: Option<std::path::PathBuf>,
) -> PyResult<String> {
    use rewardbias::predict::command::ClassChoice;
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
            v.parse::<rewardbias::envs::Variant>()
                .map_err(pyo3::exceptions::PyValueError::new_err)?,
        ),
    };
    let args = rewardbias::predict::command::Args {
        envs: env,
        rewards: reward,
        gamma,
        variant,
        class,
        format: rewardbias::predict::Format::Json,
        steps,
        scenario,
        output: None,
        mdp,
    };
    let plan = args.options().map_err(super::to_py)?.plan;
    let p = py
        .detach(|| rewardbias::predict::predict(&plan))
        .map_err(super::to_py)?;
    Ok(rewardbias::predict::render(
        &p,
        rewardbias::predict::Format::Json,
    ))
}
