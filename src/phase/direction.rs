//! Directions `(p : q)` of a two-valued reward as primitive integer pairs, in the angular
//! order of `theta = atan2(q, p)` on `(-pi, pi]`, compared exactly.
//!
//! # Complexity
//! Every operation: O(1) big-integer operations on the two coordinates.

use std::cmp::Ordering;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{Signed, Zero};
use serde::Serialize;

/// A direction `(p : q)`: `p` paid on the support pairs, `q` on every other pair, up to a
/// positive factor; `gcd(p, q) = 1`, not both zero.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Direction {
    /// The support pairs' reward.
    pub p: BigInt,
    /// Every other pair's reward.
    pub q: BigInt,
}

/// A direction as JSON: the integers as strings (exact), the angle as f64.
#[derive(Clone, Debug, Serialize)]
pub struct DirectionJson {
    /// `p`, exactly.
    pub p: String,
    /// `q`, exactly.
    pub q: String,
    /// `atan2(q, p)` in radians, in `(-pi, pi]`.
    pub theta: f64,
}

impl Direction {
    /// `(p : q)` reduced, or `None` for `(0, 0)`.
    pub fn new(p: BigInt, q: BigInt) -> Option<Direction> {
        if p.is_zero() && q.is_zero() {
            return None;
        }
        let g = p.gcd(&q);
        Some(Direction {
            p: p / &g,
            q: q / g,
        })
    }

    /// From small integers (`None` for `(0, 0)`).
    pub fn of(p: i64, q: i64) -> Option<Direction> {
        Direction::new(p.into(), q.into())
    }

    /// The direction `(1 : t)` (`sign = 1`) or `(-1 : -t)` (`sign = -1`) of a chart parameter.
    pub fn of_chart(t: &BigRational, sign: i64) -> Direction {
        let s = BigInt::from(sign);
        Direction::new(t.denom() * &s, t.numer() * s).expect("p != 0")
    }

    /// `atan2(q, p)`.
    pub fn theta(&self) -> f64 {
        let f = |x: &BigInt| crate::rational::to_f64(&BigRational::from_integer(x.clone()));
        f(&self.q).atan2(f(&self.p))
    }

    /// `p:q`.
    pub fn text(&self) -> String {
        format!("{}:{}", self.p, self.q)
    }

    /// Parses `p:q` (integers, not both zero).
    pub fn parse(s: &str) -> Option<Direction> {
        let (p, q) = s.trim().split_once(':')?;
        Direction::new(p.trim().parse().ok()?, q.trim().parse().ok()?)
    }

    /// The JSON form.
    pub fn json(&self) -> DirectionJson {
        DirectionJson {
            p: self.p.to_string(),
            q: self.q.to_string(),
            theta: self.theta(),
        }
    }

    /// Which part of `(-pi, pi]` the angle lies in: 0 for `(-pi, 0)`, 1 for 0, 2 for
    /// `(0, pi)`, 3 for `pi`.
    fn part(&self) -> u8 {
        match (self.q.sign(), self.p.is_positive()) {
            (num_bigint::Sign::Minus, _) => 0,
            (num_bigint::Sign::NoSign, true) => 1,
            (num_bigint::Sign::Plus, _) => 2,
            (num_bigint::Sign::NoSign, false) => 3,
        }
    }

    /// The exact order of the angles in `(-pi, pi]`.
    pub fn cmp_angle(&self, o: &Direction) -> Ordering {
        self.part().cmp(&o.part()).then_with(|| {
            // In one open half-plane, `o` is counter-clockwise of `self` iff the cross
            // product is positive.
            let cross = &self.p * &o.q - &self.q * &o.p;
            BigInt::zero().cmp(&cross)
        })
    }

    /// The reward of the support pairs and of the others for this direction, and the
    /// absorbing reward per step `b = ratio * p`.
    pub fn rewards(&self, ratio: &BigRational) -> (BigRational, BigRational, BigRational) {
        let p = BigRational::from_integer(self.p.clone());
        let q = BigRational::from_integer(self.q.clone());
        let b = ratio * &p;
        (p, q, b)
    }
}

/// The default grid of `n` directions: `theta_k = -pi + 2 pi k / n` for `k = 1..=n`, each
/// rounded to a direction with integer coordinates of at most 1000 (exact where `theta_k` is a
/// multiple of `pi / 4`, the oracle rows' directions), in angular order without repeats.
pub fn default_thetas(n: usize) -> Vec<Direction> {
    let mut out: Vec<Direction> = Vec::new();
    for k in 1..=n {
        let eighths = 8 * k;
        let d = if eighths % n == 0 {
            // A multiple of pi/4: k/n = m/8 of a full turn from -pi.
            let m = (eighths / n) as i64; // 1..=8
            let (p, q) = [
                (-1, -1),
                (0, -1),
                (1, -1),
                (1, 0),
                (1, 1),
                (0, 1),
                (-1, 1),
                (-1, 0),
            ][(m - 1) as usize];
            Direction::of(p, q)
        } else {
            let th = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            Direction::of(
                (1000.0 * th.cos()).round() as i64,
                (1000.0 * th.sin()).round() as i64,
            )
        };
        if let Some(d) = d {
            if out.last() != Some(&d) {
                out.push(d);
            }
        }
    }
    out
}
