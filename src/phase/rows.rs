//! The reward rows drawn on a phase plane: each row's oracle direction (the discriminator of
//! early training, `D -> 1` on the expert's pairs) and its equilibrium segment (`D = 1/2` on
//! the support, `d_off` in `(0, 1/2)` off it: `p = f(1/2)`, `q = f(d_off)`).
//!
//! A plane is drawn for one absorbing ratio `b : p`. The rows without an absorbing state pay
//! `b = 0`: they belong on the plane of ratio 0; DAC's rows pay the expert reward per
//! absorbing step (`b = p` at the oracle with the default `--dac-absorbing`, and `f(1/2) = p`
//! at the equilibrium): they belong on the plane of ratio 1.
//!
//! # Complexity
//! O(rows x samples) float evaluations of the reward formulas (for the figure only).

use num_rational::BigRational;
use num_traits::{One, Zero};
use serde::Serialize;

use super::direction::{Direction, DirectionJson};
use crate::rewards::RewardFn;

/// One row on a plane.
#[derive(Clone, Debug, Serialize)]
pub struct RowMark {
    /// The row's CLI name.
    pub reward: &'static str,
    /// Its formula.
    pub label: &'static str,
    /// The oracle discriminator's direction at R = 1 (exact).
    pub oracle: DirectionJson,
    /// The equilibrium directions' angles for d_off over (0, 1/2), lowest and highest
    /// (float: the rewards are logarithms).
    pub equilibrium_theta: [f64; 2],
    /// `(d_off, theta)` samples along the equilibrium segment (float), d_off increasing.
    pub equilibrium: Vec<[f64; 2]>,
}

/// The rows of `ratio`'s plane (FAIRL has no finite oracle and is left out).
pub fn rows_on(ratio: &BigRational) -> Vec<RowMark> {
    let absorbing_plane = ratio.is_one();
    if !(ratio.is_zero() || absorbing_plane) {
        return Vec::new();
    }
    RewardFn::all()
        .into_iter()
        .filter(|r| *r != RewardFn::Fairl && r.absorbing() == absorbing_plane)
        .filter_map(|r| {
            let pair = r.oracle(&BigRational::one()).ok()?;
            let int = |x: &BigRational| x.to_integer();
            let oracle = Direction::new(int(&pair.expert), int(&pair.other))?;
            let samples: Vec<[f64; 2]> = (1..200)
                .map(|k| {
                    let d = 0.5 * k as f64 / 200.0;
                    let th = if r.frozen_discriminator() {
                        oracle.theta()
                    } else {
                        r.from_probability(d).atan2(r.from_probability(0.5))
                    };
                    [d, th]
                })
                .collect();
            let lo = samples.iter().map(|s| s[1]).fold(f64::INFINITY, f64::min);
            let hi = samples
                .iter()
                .map(|s| s[1])
                .fold(f64::NEG_INFINITY, f64::max);
            Some(RowMark {
                reward: r.name(),
                label: r.label(),
                oracle: oracle.json(),
                equilibrium_theta: [lo, hi],
                equilibrium: samples,
            })
        })
        .collect()
}
