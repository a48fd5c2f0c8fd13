//! `verify(mdp=...)` from Python: `verify --mdp FILE --format json` with the command line's
//! option checks, so the result is the same bytes as the command prints.

use pyo3::prelude::*;

use crate::verify::flags::{verify_options_from_flags, VerifyFlags};

/// `verify --mdp path --format json` with these flags; the JSON text. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (path, gamma, reward, horizon, expert, reward_scale, discriminator, eps = None, dac_absorbing = None))]
#[allow(clippy::too_many_arguments)]
pub fn verify_mdp_json(
    py: Python<'_>,
    path: std::path::PathBuf,
    gamma: String,
    reward: Vec<String>,
    horizon: String,
    expert: String,
    reward_scale: String,
    discriminator: String,
    eps: Option<String>,
    dac_absorbing: Option<String>,
) -> PyResult<String> {
    let flags = VerifyFlags {
        gamma,
        reward,
        horizon,
        expert,
        reward_scale,
        eps,
        dac_absorbing,
        discriminator,
        ..VerifyFlags::default()
    };
    let opts = verify_options_from_flags(&flags).map_err(super::to_py)?;
    let report = py
        .detach(|| crate::mdpfile::rows::run(&opts, &path, |_| {}))
        .map_err(super::to_py)?;
    Ok(crate::verify::output::json(&report))
}
