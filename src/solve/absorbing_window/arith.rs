//! The exact arithmetic of a sweep in a parameter `t` that enters the rewards and the
//! terminals affinely, at a fixed rational `gamma = p / q`: reward index `i` pays `u_i + v_i t`
//! and every terminal is worth `(c0 + c1 t) / (1 - gamma)` (an absorbing state paying
//! `c0 + c1 t` per step). DAC's absorbing reward is `u_i` = the rewards, `v_i = 0`, `c = (0, 1)`;
//! a two-valued reward's direction `(p, q) = (1, t)` ([`super::analyse_affine`]) is
//! `(u_0, v_0) = (0, 1)` on the other pairs and `(u_1, v_1) = (1, 0)` on the expert's. With every coefficient over a common denominator `den`, every value is
//! `(n0 + n1 t) / (den q^k B_L)` with integers `n0, n1`, `B_0 = 1` and `B_L = q^L - p^L > 0`
//! (a path of `k` steps into a terminal, `L = 1`, or into a cycle of length `L`): a step is a
//! few integer products and additions, and an advantage's sign at a rational is the sign of
//! one integer combination. No rational is ever reduced (no gcd) until a breakpoint is
//! reported.
//!
//! # Complexity
//! A new tree class: O(1) big-integer products; a new cycle of length `L`: O(L^2); a new
//! advantage: O(1) products; every repeat: one hash look-up. A germ: one sign, once per
//! advantage and point.

use std::cmp::Ordering;
use std::collections::HashMap;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

use super::super::exact_eval::FxBuild;
use super::super::germ_pi::GermAlgebra;
use crate::rational::Gamma;

/// `(n0 + n1 t) / (den q^k B_l)`.
#[derive(Clone, Debug)]
struct Val {
    n0: BigInt,
    n1: BigInt,
    k: u32,
    l: u32,
}

/// An advantage up to a positive factor: `a0 + a1 t`.
#[derive(Clone, Debug)]
pub(super) struct Adv {
    a0: BigInt,
    pub(super) a1: BigInt,
}

impl Adv {
    pub(super) fn is_zero(&self) -> bool {
        self.a0.is_zero() && self.a1.is_zero()
    }
}

/// A rational `n / d` with `d > 0`, never reduced.
#[derive(Clone, Debug)]
pub(super) struct Frac {
    n: BigInt,
    d: BigInt,
}

impl Frac {
    pub(super) fn zero() -> Frac {
        Frac {
            n: BigInt::zero(),
            d: BigInt::one(),
        }
    }

    pub(super) fn cmp(&self, o: &Frac) -> Ordering {
        (&self.n * &o.d).cmp(&(&o.n * &self.d))
    }

    /// The value approximately ([`approx`]).
    pub(super) fn approx(&self) -> f64 {
        approx(&self.n, &self.d)
    }

    pub(super) fn reduced(&self) -> BigRational {
        BigRational::new(self.n.clone(), self.d.clone())
    }
}

/// Which side of a point a germ looks at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Side {
    Right,
    Left,
}

/// The integer arithmetic of one run, with every value and advantage interned, and the
/// point where germs are taken. Values and advantages depend on the rewards alone, so one
/// `Arith` serves every component paying them ([`Arith::begin_component`]); a component sees
/// its advantages under ids of its own, numbered in the order it meets them, so its sweep
/// is the one it would run alone.
pub(super) struct Arith {
    p: BigInt,
    q: BigInt,
    /// Per reward index, `(u_i, v_i) * den`.
    rewards: Vec<(BigInt, BigInt)>,
    qpow: Vec<BigInt>,
    /// `B_L`, index `L` (`B_0 = 1`).
    b: Vec<BigInt>,
    vals: Vec<Val>,
    tree: HashMap<(u16, u32), u32, FxBuild>,
    cycles: HashMap<Vec<u16>, Vec<u32>, FxBuild>,
    pub(super) advs: Vec<Adv>,
    /// Per advantage, its root approximately ([`approx`]; NaN where `a1 = 0`).
    roots_f: Vec<f64>,
    adv_index: HashMap<(u32, u16, u32), u32, FxBuild>,
    /// The point and side of the germs (with the point approximately), and per advantage the
    /// point's stamp and its germ.
    point: (Frac, Side),
    point_f: f64,
    germs: Vec<(u32, Ordering)>,
    stamp: u32,
    /// Per advantage: the stamp of the component that last met it and its id there.
    to_local: Vec<(u32, u32)>,
    /// The current component's advantages by its own ids, and its stamp.
    globals: Vec<u32>,
    component: u32,
}

/// Class id of every terminal (all worth `(c0 + c1 t) / (1 - gamma)`).
const TERMINAL: u32 = 0;

impl Arith {
    /// The arithmetic of `mdp` at `gamma` with reward index `i` paying `rewards[i] = (u_i, v_i)`
    /// as `u_i + v_i t` and every terminal worth `(c0 + c1 t) / (1 - gamma)` for
    /// `terminal = (c0, c1)`.
    pub(super) fn affine(
        gamma: &Gamma,
        rewards: &[(BigRational, BigRational)],
        terminal: &(BigRational, BigRational),
    ) -> Arith {
        let g: &BigRational = gamma;
        let mut den = BigInt::one();
        for (u, v) in rewards.iter().chain(std::iter::once(terminal)) {
            den = den.lcm(u.denom()).lcm(v.denom());
        }
        let int = |x: &BigRational| x.numer() * (&den / x.denom());
        let scaled = rewards.iter().map(|(u, v)| (int(u), int(v))).collect();
        let (p, q) = (g.numer().clone(), g.denom().clone());
        let (c0, c1) = (int(&terminal.0), int(&terminal.1));
        let mut a = Arith {
            b: vec![BigInt::one(), &q - &p],
            qpow: vec![BigInt::one(), q.clone()],
            p,
            q: q.clone(),
            rewards: scaled,
            vals: Vec::new(),
            tree: HashMap::default(),
            cycles: HashMap::default(),
            advs: Vec::new(),
            roots_f: Vec::new(),
            adv_index: HashMap::default(),
            point: (Frac::zero(), Side::Right),
            point_f: 0.0,
            germs: Vec::new(),
            stamp: 1,
            to_local: Vec::new(),
            globals: Vec::new(),
            component: 0,
        };
        // c / (1 - p/q) = q c / (q - p).
        a.vals.push(Val {
            n0: c0 * &q,
            n1: c1 * q,
            k: 0,
            l: 1,
        });
        a
    }

    fn qpow(&mut self, k: u32) -> &BigInt {
        while self.qpow.len() <= k as usize {
            let next = self.qpow.last().expect("q^0") * &self.q;
            self.qpow.push(next);
        }
        &self.qpow[k as usize]
    }

    fn b(&mut self, l: u32) -> &BigInt {
        while self.b.len() <= l as usize {
            let n = self.b.len() as u32;
            let v = self.qpow(n).clone() - num_traits::pow(self.p.clone(), n as usize);
            self.b.push(v);
        }
        &self.b[l as usize]
    }

    /// `r + gamma * v`.
    fn step(&mut self, r: u16, v: &Val) -> Val {
        let bl = self.b(v.l).clone();
        self.qpow(v.k + 1);
        let head = &self.qpow[v.k as usize + 1] * bl;
        let (u, w) = &self.rewards[r as usize];
        Val {
            n0: &head * u + &self.p * &v.n0,
            n1: &head * w + &self.p * &v.n1,
            k: v.k + 1,
            l: v.l,
        }
    }

    fn tree_class(&mut self, r: u16, next: u32) -> u32 {
        if let Some(&c) = self.tree.get(&(r, next)) {
            return c;
        }
        let v = self.step(r, &self.vals[next as usize].clone());
        self.vals.push(v);
        let c = (self.vals.len() - 1) as u32;
        self.tree.insert((r, next), c);
        c
    }

    fn cycle_classes(&mut self, seq: &[u16]) -> Vec<u32> {
        if let Some(ids) = self.cycles.get(seq) {
            return ids.clone();
        }
        let l = seq.len();
        // Position j: sum_i R_{j+i} p^i q^(L-i) over den B_L (both parts of R).
        let ppow: Vec<BigInt> = (0..l).map(|i| num_traits::pow(self.p.clone(), i)).collect();
        let qp: Vec<BigInt> = (0..=l).map(|i| self.qpow(i as u32).clone()).collect();
        self.b(l as u32);
        let mut ids = Vec::with_capacity(l);
        for j in 0..l {
            let (mut n0, mut n1) = (BigInt::zero(), BigInt::zero());
            for i in 0..l {
                let f = &ppow[i] * &qp[l - i];
                let (u, w) = &self.rewards[seq[(j + i) % l] as usize];
                n0 += u * &f;
                if !w.is_zero() {
                    n1 += w * f;
                }
            }
            self.vals.push(Val {
                n0,
                n1,
                k: 0,
                l: l as u32,
            });
            ids.push((self.vals.len() - 1) as u32);
        }
        self.cycles.insert(seq.to_vec(), ids.clone());
        ids
    }

    /// Starts the next component: no advantage has an id in it yet, and germs are taken
    /// right of 0.
    pub(super) fn begin_component(&mut self) {
        self.component += 1;
        self.globals.clear();
        self.set_point(Frac::zero(), Side::Right);
    }

    /// The number of advantages the current component has met.
    pub(super) fn n_local(&self) -> usize {
        self.globals.len()
    }

    /// Advantage `id` of the current component.
    pub(super) fn adv_of(&self, id: u32) -> &Adv {
        &self.advs[self.globals[id as usize] as usize]
    }

    /// The current component's id of advantage `g`, given one at its first meeting.
    fn local(&mut self, g: u32) -> u32 {
        let gi = g as usize;
        if self.to_local.len() <= gi {
            self.to_local.resize(self.advs.len().max(gi + 1), (0, 0));
        }
        if self.to_local[gi].0 != self.component {
            self.to_local[gi] = (self.component, self.globals.len() as u32);
            self.globals.push(g);
        }
        self.to_local[gi].1
    }

    /// The current component's id of the advantage of reward `r` into class `ct` from
    /// class `cs`.
    fn adv(&mut self, cs: u32, r: u16, ct: u32) -> u32 {
        let g = self.adv_global(cs, r, ct);
        self.local(g)
    }

    /// The run's id of that advantage.
    fn adv_global(&mut self, cs: u32, r: u16, ct: u32) -> u32 {
        if let Some(&id) = self.adv_index.get(&(cs, r, ct)) {
            return id;
        }
        let qv = self.step(r, &self.vals[ct as usize].clone());
        let sv = self.vals[cs as usize].clone();
        let k = qv.k.max(sv.k);
        let (mq, ms) = if qv.l == sv.l {
            (self.qpow(k - qv.k).clone(), self.qpow(k - sv.k).clone())
        } else {
            let (bq, bs) = (self.b(qv.l).clone(), self.b(sv.l).clone());
            (self.qpow(k - qv.k) * bs, self.qpow(k - sv.k) * bq)
        };
        let a = Adv {
            a0: &qv.n0 * &mq - &sv.n0 * &ms,
            a1: &qv.n1 * &mq - &sv.n1 * &ms,
        };
        self.roots_f.push(if a.a1.is_zero() {
            f64::NAN
        } else {
            approx(&-&a.a0, &a.a1)
        });
        self.advs.push(a);
        let id = (self.advs.len() - 1) as u32;
        self.adv_index.insert((cs, r, ct), id);
        id
    }

    /// The order of the roots of the current component's advantages `i` and `j` (both with
    /// `a1 != 0`).
    pub(super) fn cmp_roots(&self, i: u32, j: u32) -> Ordering {
        let (i, j) = (self.globals[i as usize], self.globals[j as usize]);
        cmp_approx(self.roots_f[i as usize], self.roots_f[j as usize])
            .unwrap_or_else(|| self.root_global(i).cmp(&self.root_global(j)))
    }

    /// Whether the current component's advantage `id` (with `a1 != 0`) vanishes at `x`,
    /// approximately `xf`.
    pub(super) fn vanishes_at(&self, id: u32, x: &Frac, xf: f64) -> bool {
        let g = self.globals[id as usize];
        cmp_approx(self.roots_f[g as usize], xf).is_none()
            && self.sign_at_global(g, x) == Ordering::Equal
    }

    /// Sign of the run's advantage `g` at `x`.
    fn sign_at_global(&self, g: u32, x: &Frac) -> Ordering {
        let a = &self.advs[g as usize];
        (&a.a0 * &x.d + &a.a1 * &x.n).cmp(&BigInt::zero())
    }

    /// Where the current component's advantage `id` vanishes (it must have `a1 != 0`).
    pub(super) fn root(&self, id: u32) -> Frac {
        self.root_global(self.globals[id as usize])
    }

    /// Where the run's advantage `g` vanishes (it must have `a1 != 0`).
    fn root_global(&self, g: u32) -> Frac {
        let a = &self.advs[g as usize];
        let d = a.a1.clone();
        if d.is_positive() {
            Frac { n: -&a.a0, d }
        } else {
            Frac {
                n: a.a0.clone(),
                d: -d,
            }
        }
    }

    /// Moves the point where germs are taken.
    pub(super) fn set_point(&mut self, x: Frac, side: Side) {
        self.point_f = x.approx();
        self.point = (x, side);
        self.stamp += 1;
    }
}

/// `n / d` (`d != 0`) with a relative error below `2^-52` (NaN when out of `f64`'s range):
/// a 64-bit integer quotient, then one rounding.
fn approx(n: &BigInt, d: &BigInt) -> f64 {
    if n.is_zero() {
        return 0.0;
    }
    let sh = 64 + d.bits() as i64 - n.bits() as i64;
    if sh.abs() > 960 {
        return f64::NAN;
    }
    let (m, dm) = (n.magnitude(), d.magnitude());
    let q = if sh >= 0 {
        (m << sh as usize) / dm
    } else {
        m / (dm << (-sh) as usize)
    };
    let v = q.to_f64().unwrap_or(f64::NAN) * 2f64.powi(-sh as i32);
    if n.is_negative() != d.is_negative() {
        -v
    } else {
        v
    }
}

/// The order of two reals from their [`approx`]imations, when those decide it (errors of
/// `2^-52` relative each, far inside the margin).
fn cmp_approx(a: f64, b: f64) -> Option<Ordering> {
    let tol = 1e-15 * (a.abs() + b.abs());
    if a + tol < b {
        Some(Ordering::Less)
    } else if b + tol < a {
        Some(Ordering::Greater)
    } else {
        None
    }
}

impl GermAlgebra for Arith {
    fn terminal(&self) -> u32 {
        TERMINAL
    }

    fn tree(&mut self, r: u16, next: u32) -> u32 {
        self.tree_class(r, next)
    }

    fn cycle(&mut self, seq: &[u16], out: &mut Vec<u32>) {
        *out = self.cycle_classes(seq);
    }

    fn advantage(&mut self, cs: u32, r: u16, ct: u32) -> u32 {
        self.adv(cs, r, ct)
    }

    fn is_zero(&self, id: u32) -> bool {
        self.adv_of(id).is_zero()
    }

    /// The sign of `A` just beyond the point: of `A(x)`, or of `±A1` where `A(x) = 0`.
    fn germ(&mut self, id: u32) -> Ordering {
        let g = self.globals[id as usize];
        let i = g as usize;
        if self.germs.len() <= i {
            self.germs
                .resize(self.advs.len().max(i + 1), (0, Ordering::Equal));
        }
        if self.germs[i].0 == self.stamp {
            return self.germs[i].1;
        }
        let a = &self.advs[i];
        let sign = if a.is_zero() {
            Ordering::Equal
        } else if let Some(o) = cmp_approx(self.point_f, self.roots_f[i]) {
            // A = a1 (r - root): its sign on both sides of a point off the root.
            match o {
                Ordering::Greater => a.a1.cmp(&BigInt::zero()),
                _ => BigInt::zero().cmp(&a.a1),
            }
        } else {
            match self.sign_at_global(g, &self.point.0) {
                Ordering::Equal if self.point.1 == Side::Right => a.a1.cmp(&BigInt::zero()),
                Ordering::Equal => BigInt::zero().cmp(&a.a1),
                o => o,
            }
        };
        self.germs[i] = (self.stamp, sign);
        sign
    }
}
