//! `phase` from Python: the command line's option checks, `phase::run` and its JSON writer,
//! so the result is the same bytes as `rewardbias phase --format json` with the same flags.

use pyo3::prelude::*;

use rewardbias::envs::{EnvKind, Variant};
use rewardbias::error::{Error, Result};
use rewardbias::phase;
use rewardbias::phase::command::{Args, Format};
use rewardbias::verify::command::choice;

/// `phase --format json` with these flags (`None`: the command line's default; `mdp`:
/// `--mdp FILE`); the JSON text. The flags fill `phase`'s own [`Args`], checked by its `options`. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (env, support, variant = None, expert = None, gammas = None, thetas = None, absorbing = None, directions = None, mdp = None))]
#[allow(clippy::too_many_arguments)]
pub fn phase_json(
    py: Python<'_>,
    env: Vec<String>,
    support: Vec<String>,
    variant: Option<String>,
    expert: Option<String>,
    gammas: Option<String>,
    thetas: Option<String>,
    absorbing: Option<String>,
    directions: Option<String>,
    mdp: Option<std::path::PathBuf>,
) -> PyResult<String> {
    let read = || -> Result<Args> {
        let mut a = Args::default();
        a.env = env
            .iter()
            .map(|e| {
                e.parse::<EnvKind>()
                    .map_err(|e| Error::Usage(format!("--env: {e}")))
            })
            .collect::<Result<_>>()?;
        a.support = support
            .iter()
            .map(|s| choice("support", s))
            .collect::<Result<_>>()?;
        if let Some(v) = variant {
            a.variant = v
                .parse::<Variant>()
                .map_err(|e| Error::Usage(format!("--variant: {e}")))?;
        }
        if let Some(x) = expert {
            a.expert = choice("expert", &x)?;
        }
        a.gammas = gammas.unwrap_or(a.gammas);
        a.thetas = thetas.unwrap_or(a.thetas);
        (a.absorbing, a.directions, a.format) = (absorbing, directions, Format::Json);
        a.mdp = mdp;
        Ok(a)
    };
    let opts = read().and_then(|a| a.options()).map_err(super::to_py)?;
    let ph = py
        .detach(|| phase::run(&opts, |_| {}))
        .map_err(super::to_py)?;
    Ok(phase::output::json(&ph))
}
