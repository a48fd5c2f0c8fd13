//! Learned runs drawn over a phase diagram (`phase --overlay FILE`): each path is a list of
//! discriminator summaries `(D on the support, D off it)` of one run, at the run's gamma; each
//! is placed on the plane at `(gamma, theta)` with `theta = atan2(f(D off), f(D on))` for the
//! run's own reward row `f` (the constant rows, whose discriminator is frozen, sit at their
//! oracle direction). The file is written by whoever reads the learned runs (a script over
//! `diagnose`'s JSON): this module knows nothing of runs or checkpoints.
//!
//! File format (JSON):
//! `{"paths": [{"env": "empty", "support": "occupancy", "reward": "neutral", "label": "seed 1",
//! "gamma": "99/100", "d": [[0.5, 0.41], ...]}]}` (`support` defaults to `occupancy`; `d` in
//! checkpoint order, the last point is the run's final one).
//!
//! # Complexity
//! O(points) reward evaluations (float: the rewards are logarithms; for the figure only).

use std::path::Path;

use num_rational::BigRational;
use num_traits::One;
use serde::Deserialize;

use super::Support;
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rational::{to_f64, Gamma};
use crate::rewards::RewardFn;

/// One learned run on the plane.
#[derive(Clone, Debug, PartialEq)]
pub struct OverlayPath {
    /// The task whose diagram it is drawn on.
    pub env: EnvKind,
    /// The support whose diagram it is drawn on.
    pub support: Support,
    /// The reward row (its name groups paths in the legend).
    pub reward: RewardFn,
    /// A short label (e.g. the seed).
    pub label: String,
    /// `(gamma, theta in radians)` per point, the final one last.
    pub points: Vec<(f64, f64)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilePath {
    env: String,
    #[serde(default)]
    support: Option<String>,
    reward: String,
    #[serde(default)]
    label: String,
    gamma: String,
    d: Vec<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    paths: Vec<FilePath>,
}

/// The direction angle of the two-valued reward `(f(d_on), f(d_off))` of `row`.
pub fn theta_of(row: RewardFn, d_on: f64, d_off: f64) -> f64 {
    if row.frozen_discriminator() {
        let pair = row
            .oracle(&BigRational::one())
            .expect("the constant rows have an oracle");
        return to_f64(&pair.other).atan2(to_f64(&pair.expert));
    }
    row.from_probability(d_off)
        .atan2(row.from_probability(d_on))
}

/// Reads an overlay file; `absorbing_plane` says whether the plane is DAC's (ratio 1), where
/// only the absorbing rows belong (and the others only on ratio 0's).
///
/// # Errors
/// [`Error::Malformed`] naming the file, the path's index and the field, with the fix.
pub fn read(path: &Path, absorbing_plane: bool) -> Result<Vec<OverlayPath>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, field: String, message: String| Error::Malformed {
        path: path.to_path_buf(),
        line,
        field,
        message,
    };
    let f: File = serde_json::from_str(&text).map_err(|e| {
        bad(
            e.line(),
            "(document)".into(),
            format!("{e}: write {{\"paths\": [{{\"env\", \"reward\", \"gamma\", \"d\": [[on, off], ...]}}]}} (src/phase/overlay.rs)"),
        )
    })?;
    let mut out = Vec::new();
    for (i, p) in f.paths.into_iter().enumerate() {
        let at = |k: &str| format!("paths[{i}].{k}");
        let env: EnvKind = p.env.parse().map_err(|m| bad(1, at("env"), m))?;
        let reward: RewardFn = p
            .reward
            .parse()
            .map_err(|e: crate::rewards::UnknownReward| bad(1, at("reward"), e.to_string()))?;
        if reward.absorbing() != absorbing_plane {
            let plane = if absorbing_plane {
                "--absorbing 1:1"
            } else {
                "no --absorbing"
            };
            return Err(bad(
                1,
                at("reward"),
                format!(
                    "row {} does not belong on this plane ({plane}): the absorbing rows go on --absorbing 1:1, the others without --absorbing",
                    reward.name()
                ),
            ));
        }
        let support = match p.support.as_deref().unwrap_or("occupancy") {
            "occupancy" => Support::Occupancy,
            "action" => Support::Action,
            s => {
                return Err(bad(
                    1,
                    at("support"),
                    format!("`{s}` is no support: use occupancy or action"),
                ))
            }
        };
        let gamma = Gamma::parse(&p.gamma).map_err(|m| bad(1, at("gamma"), m.to_string()))?;
        let g = to_f64(gamma.get());
        let mut points = Vec::with_capacity(p.d.len());
        for (k, [on, off]) in p.d.into_iter().enumerate() {
            if !(on > 0.0 && on < 1.0 && off > 0.0 && off < 1.0) {
                return Err(bad(
                    1,
                    format!("paths[{i}].d[{k}]"),
                    format!("[{on}, {off}] is not a pair of probabilities in (0, 1): give the mean D on the support and off it"),
                ));
            }
            points.push((g, theta_of(reward, on, off)));
        }
        out.push(OverlayPath {
            env,
            support,
            reward,
            label: p.label,
            points,
        });
    }
    Ok(out)
}
