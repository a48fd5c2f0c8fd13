//! The boundaries of the phase plane: at each change of a gamma line, the pair of policies
//! that tie there and the curve in `(gamma, theta)` along which they keep tying.
//!
//! A policy's path from a start state is a finite word over `E` (a support pair, paid `p`) and
//! `x` (any other pair, paid `q`), ending in a terminal (then `b = ratio * p` per step after
//! it) or in a repeated cycle. Its value is `A(gamma) p + B(gamma) q`, with `A`, `B` the
//! discounted counts of `E` and `x` steps (geometric sums: rational functions of `gamma` with
//! integer coefficients, denominators `1 - gamma` or `1 - gamma^L`, positive on `(0, 1)`).
//! Two policies tie where `dA p + dB q = 0`: the curve `q / p = -dA(gamma) / dB(gamma)`,
//! written over a common denominator as the *ray* `(p(gamma) : q(gamma)) = s (NB, -NA)` with
//! integer polynomials and the sign `s` fixed by the breakpoint where it was found.
//!
//! The witness at a breakpoint: the first component whose optimal set changes there, the
//! canonical (lowest-action) optimal policies of the arcs just before and just after it, and
//! the first initial state whose canonical outcome (success or not) differs between the two,
//! with `(dA, dB) != 0` at the line's gamma. Both policies are optimal at the breakpoint
//! itself, so `dA(gamma) p + dB(gamma) q = 0` there: this is checked exactly (`checked`).
//!
//! # Complexity
//! Per breakpoint: O(n_states) per component looked at for the canonical policies, O(path
//! length) per initial state tried, and O(L^2) polynomial products for the curve.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::sweep::{Circle, ComponentCircle, Origin};
use crate::solve::poly::Poly;
use crate::solve::{trajectory, DetMdp, End, TerminalKind, Trajectory};
use crate::verify::Solvable;

/// The tie found at one breakpoint.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tie {
    /// The outcome class of the policy optimal just before (its path word).
    pub before: String,
    /// The outcome class of the policy optimal just after.
    pub after: String,
    /// `p(gamma)` of the ray, integer coefficients, lowest degree first.
    pub ray_p: Poly,
    /// `q(gamma)` of the ray.
    pub ray_q: Poly,
    /// Whether `dA p + dB q = 0` was checked to hold exactly at the breakpoint.
    pub checked: bool,
}

/// `(NA, NB, D)`: a path's value is `(NA p + NB q) / D`.
struct Value {
    na: Poly,
    nb: Poly,
    den: Poly,
}

fn x_pow(k: usize) -> Poly {
    Poly::constant(BigInt::one()).shift(k)
}

/// The path word and value of a trajectory under the support/other reward indices.
fn value_of(d: &DetMdp, t: &Trajectory, ratio: &BigRational) -> (String, Value) {
    let support = |i: usize| d.reward_index(t.states[i] as usize, t.actions[i] as usize) == 1;
    let n = t.states.len();
    let sums = |range: std::ops::Range<usize>, shift: usize| {
        let (mut a, mut b) = (Poly::zero(), Poly::zero());
        for i in range {
            let m = x_pow(i - shift);
            if support(i) {
                a = a.add(&m);
            } else {
                b = b.add(&m);
            }
        }
        (a, b)
    };
    let mut word = String::new();
    let cyc = match t.end {
        End::Loop => t.cycle_start,
        End::Terminal(_) => None,
    };
    for i in 0..n {
        if Some(i) == cyc {
            word.push('(');
        }
        word.push(if support(i) { 'E' } else { 'x' });
    }
    let word = run_length(&word);
    match (t.end, cyc) {
        (End::Terminal(k), _) => {
            let word = format!("{word}>{}", k.name());
            let (pa, pb) = sums(0..n, 0);
            let (rn, rd) = (ratio.numer().clone(), ratio.denom().clone());
            let one_minus = Poly::one_minus_x_pow(1);
            let den = one_minus.scale(&rd);
            let na = pa.mul(&den).add(&x_pow(n).scale(&rn));
            let nb = pb.mul(&den);
            (word, Value { na, nb, den })
        }
        (End::Loop, c) => {
            let word = format!("{word})");
            let c = c.unwrap_or(0);
            let (pa, pb) = sums(0..c, 0);
            let (ca, cb) = sums(c..n, c);
            let den = Poly::one_minus_x_pow(n - c);
            let na = pa.mul(&den).add(&ca.shift(c));
            let nb = pb.mul(&den).add(&cb.shift(c));
            (word, Value { na, nb, den })
        }
    }
}

/// `EEEx` as `E3x`: each run of one letter as the letter and its length (when above 1).
fn run_length(w: &str) -> String {
    let mut out = String::new();
    let c: Vec<char> = w.chars().collect();
    let mut i = 0;
    while i < c.len() {
        let mut j = i;
        while j < c.len() && c[j] == c[i] {
            j += 1;
        }
        out.push(c[i]);
        if j - i > 1 && c[i] != '(' {
            out.push_str(&(j - i).to_string());
        }
        i = j;
    }
    out
}

fn lowest(m: &[u8]) -> Vec<u8> {
    m.iter()
        .map(|&x| if x == 0 { 0 } else { x.trailing_zeros() as u8 })
        .collect()
}

/// The optimal sets just before and just after a breakpoint in one component, when it is one
/// of the component's breakpoints.
fn sets_around<'a>(cc: &'a ComponentCircle, origin: &Origin) -> Option<(&'a [u8], &'a [u8])> {
    match origin {
        Origin::Chart { sign, t } => {
            let an = if *sign == 1 { &cc.up.0 } else { &cc.down.0 };
            let i = an
                .breakpoints
                .iter()
                .position(|b| b.root.as_rational() == Some(t))?;
            Some((&an.pieces[i], &an.pieces[i + 1]))
        }
        Origin::Pole { q_sign } => {
            let (a, b) = if *q_sign == 1 {
                (&cc.up.0, &cc.down.0)
            } else {
                (&cc.down.0, &cc.up.0)
            };
            let before = a.pieces.last()?;
            let after = b.pieces.first()?;
            (before != after).then_some((before.as_slice(), after.as_slice()))
        }
    }
}

/// The tie at breakpoint `k` of `circle` (at `gamma`), or `None` when no initial state
/// witnesses one.
pub fn tie_at<P: Solvable + ?Sized>(
    prep: &P,
    circle: &Circle,
    k: usize,
    gamma: &BigRational,
    ratio: &BigRational,
) -> Option<Tie> {
    let point = &circle.points[k];
    let (p0, q0) = (
        BigRational::from_integer(point.dir.p.clone()),
        BigRational::from_integer(point.dir.q.clone()),
    );
    for (ci, cc) in circle.comps.iter().enumerate() {
        let Some((before, after)) = sets_around(cc, &point.origin) else {
            continue;
        };
        let d = &prep.dets()[ci];
        let (pb, pa) = (lowest(before), lowest(after));
        let mut fallback = None;
        for &(s, _) in prep.initial(ci) {
            let (tb, ta) = (
                trajectory(d, s as usize, &pb),
                trajectory(d, s as usize, &pa),
            );
            let (wb, vb) = value_of(d, &tb, ratio);
            let (wa, va) = value_of(d, &ta, ratio);
            let na = va.na.mul(&vb.den).sub(&vb.na.mul(&va.den));
            let nb = va.nb.mul(&vb.den).sub(&vb.nb.mul(&va.den));
            let (ea, eb) = (na.eval(gamma), nb.eval(gamma));
            if ea.is_zero() && eb.is_zero() {
                continue;
            }
            let succ = |t: &Trajectory| t.end == End::Terminal(TerminalKind::Success);
            let tie = curve(wb, wa, &na, &nb, &ea, &eb, &p0, &q0);
            if succ(&tb) != succ(&ta) {
                return Some(tie);
            }
            fallback.get_or_insert(tie);
        }
        if fallback.is_some() {
            return fallback;
        }
    }
    None
}

#[allow(clippy::too_many_arguments)]
fn curve(
    before: String,
    after: String,
    na: &Poly,
    nb: &Poly,
    ea: &BigRational,
    eb: &BigRational,
    p0: &BigRational,
    q0: &BigRational,
) -> Tie {
    let checked = (ea * p0 + eb * q0).is_zero();
    // The ray (NB, -NA) up to sign: the one pointing along the breakpoint's direction.
    let dot = eb * p0 - ea * q0;
    let (mut rp, mut rq) = (nb.clone(), na.neg());
    if dot.is_negative() {
        rp = rp.neg();
        rq = rq.neg();
    }
    let g = rp.gcd(&rq);
    if !g.is_zero() && g.degree() != Some(0) {
        rp = rp.div_exact(&g);
        rq = rq.div_exact(&g);
    }
    let c = rp.content().gcd(&rq.content());
    if !c.is_zero() && !c.is_one() {
        let div = |x: &Poly| Poly::new(x.coeffs().iter().map(|v| v / &c).collect());
        rp = div(&rp);
        rq = div(&rq);
    }
    Tie {
        before,
        after,
        ray_p: rp,
        ray_q: rq,
        checked,
    }
}

impl Tie {
    /// The ray's direction at `gamma` as an angle (for drawing).
    pub fn theta_at(&self, gamma: f64) -> f64 {
        let ev = |p: &Poly| {
            p.coeffs().iter().rev().fold(0.0, |acc, c| {
                acc * gamma + crate::rational::to_f64(&BigRational::from_integer(c.clone()))
            })
        };
        ev(&self.ray_q).atan2(ev(&self.ray_p))
    }
}
