//! DAC's absorbing reward as a parameter: at a fixed rational gamma, every breakpoint of the
//! optimal policy set over all real absorbing rewards per step `r_abs`, exactly (rationals).
//!
//! DAC's terminals are worth `r_abs / (1 - gamma)` ([`TerminalValues::absorbing`]), so for a
//! fixed policy every value is affine in `r_abs`, `V(s) = c0(s) + c1(s) r_abs`, and so is every
//! advantage `A0 + A1 r_abs`. The region where a policy is optimal is then an intersection of
//! half-lines, a closed interval `[a, b]` with rational (or infinite) ends `-A0 / A1`.
//!
//! **Sweep.** One certified solve at `r_abs = 0`; from there intervals are chained rightwards
//! to `+inf` and leftwards to `-inf` by parametric policy iteration: at an interval end `f`,
//! the sign of an advantage just beyond `f` is the sign of `A(f)`, or of `±A1` where `A(f) = 0`
//! (its *germ*), so policy iteration on germs is exact policy iteration at every `r_abs` in
//! `(f, f + eps)` and ends with the policy optimal there, whose interval starts at `f`. Inside
//! an interval the optimal set is the identically-tied actions (`A0 = A1 = 0`), and at its ends
//! the actions whose advantage vanishes there join; so the breakpoints are exactly the interval
//! ends, none can be missed, and every one is an exact rational.
//!
//! **Arithmetic.** With `gamma = p / q` and the rewards over a common denominator `den`, every
//! value is `(n0 / den + n1 r_abs) / (q^k B_L)` with integers `n0, n1`, `B_0 = 1` and `B_L = q^L
//! - p^L > 0` (a path of `k` steps into a terminal, `L = 1`, or into a cycle of length `L`):
//! a step is two integer products and an addition, and an advantage's sign at a rational is the
//! sign of one integer combination. No rational is ever reduced (no gcd) until a breakpoint is
//! reported.
//!
//! [`full_success_windows`] turns the summed success step function into the exact windows of
//! `r_abs` where every optimal policy succeeds from every start.
//!
//! # Complexity
//! One certified solve. Per pivot step: O(n_states) hash look-ups for the policy's value
//! classes (each distinct class computed once per run, by two big-integer products) and
//! O(n_states * n_actions) look-ups of advantages (each distinct `(class, reward, class)` key
//! computed once per run) with one sign per distinct advantage at the frontier. Pivot steps:
//! one or a few per interval of a canonical optimal policy.

use std::cmp::Ordering;
use std::collections::HashMap;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::exact_eval::FxBuild;
use super::parametric::{Breakpoint, ParamAnalysis, ParamStats};
use super::policy_graph::{evaluation_order, Step};
use super::poly::Root;
use super::step_fn::{StepFn, SuccessRange};
use super::{solve, DetMdp, Method, Next, SolveError, TerminalValues};
use crate::rational::Gamma;

/// `(n0 / den + n1 r) / (q^k B_l)`.
#[derive(Clone, Debug)]
struct Val {
    n0: BigInt,
    n1: BigInt,
    k: u32,
    l: u32,
}

/// An advantage up to a positive factor: `a0 / den + a1 r`.
#[derive(Clone, Debug)]
struct Adv {
    a0: BigInt,
    a1: BigInt,
}

impl Adv {
    fn is_zero(&self) -> bool {
        self.a0.is_zero() && self.a1.is_zero()
    }
}

/// A rational `n / d` with `d > 0`, never reduced.
#[derive(Clone, Debug)]
struct Frac {
    n: BigInt,
    d: BigInt,
}

impl Frac {
    fn cmp(&self, o: &Frac) -> Ordering {
        (&self.n * &o.d).cmp(&(&o.n * &self.d))
    }

    fn reduced(&self) -> BigRational {
        BigRational::new(self.n.clone(), self.d.clone())
    }
}

/// The integer arithmetic of one run, with every value and advantage interned.
struct Arith {
    p: BigInt,
    q: BigInt,
    den: BigInt,
    rewards: Vec<BigInt>,
    qpow: Vec<BigInt>,
    /// `B_L`, index `L` (`B_0 = 1`).
    b: Vec<BigInt>,
    vals: Vec<Val>,
    tree: HashMap<(u16, u32), u32, FxBuild>,
    cycles: HashMap<Vec<u16>, Vec<u32>, FxBuild>,
    advs: Vec<Adv>,
    adv_index: HashMap<(u32, u16, u32), u32, FxBuild>,
}

/// Class id of every terminal (all worth `r_abs / (1 - gamma)`).
const TERMINAL: u32 = 0;

impl Arith {
    fn new(mdp: &DetMdp, gamma: &Gamma) -> Arith {
        let g: &BigRational = gamma;
        let mut den = BigInt::one();
        for v in &mdp.reward_values {
            den = den.lcm(v.denom());
        }
        let rewards = mdp
            .reward_values
            .iter()
            .map(|v| v.numer() * (&den / v.denom()))
            .collect();
        let (p, q) = (g.numer().clone(), g.denom().clone());
        let mut a = Arith {
            b: vec![BigInt::one(), &q - &p],
            qpow: vec![BigInt::one(), q.clone()],
            p,
            q: q.clone(),
            den,
            rewards,
            vals: Vec::new(),
            tree: HashMap::default(),
            cycles: HashMap::default(),
            advs: Vec::new(),
            adv_index: HashMap::default(),
        };
        // r / (1 - p/q) = q r / (q - p).
        a.vals.push(Val {
            n0: BigInt::zero(),
            n1: q,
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
        let head = &self.qpow[v.k as usize + 1] * &self.rewards[r as usize] * bl;
        Val {
            n0: head + &self.p * &v.n0,
            n1: &self.p * &v.n1,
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

    fn cycle_classes(&mut self, seq: Vec<u16>) -> Vec<u32> {
        if let Some(ids) = self.cycles.get(&seq) {
            return ids.clone();
        }
        let l = seq.len();
        // Position j: sum_i R_{j+i} p^i q^(L-i) over den B_L.
        let ppow: Vec<BigInt> = (0..l).map(|i| num_traits::pow(self.p.clone(), i)).collect();
        let qp: Vec<BigInt> = (0..=l).map(|i| self.qpow(i as u32).clone()).collect();
        self.b(l as u32);
        let mut ids = Vec::with_capacity(l);
        for j in 0..l {
            let mut n0 = BigInt::zero();
            for i in 0..l {
                n0 += &self.rewards[seq[(j + i) % l] as usize] * &ppow[i] * &qp[l - i];
            }
            self.vals.push(Val {
                n0,
                n1: BigInt::zero(),
                k: 0,
                l: l as u32,
            });
            ids.push((self.vals.len() - 1) as u32);
        }
        self.cycles.insert(seq, ids.clone());
        ids
    }

    /// The class of every state under `policy`.
    fn classes(&mut self, mdp: &DetMdp, policy: &[u8]) -> Vec<u32> {
        let order = evaluation_order(mdp, policy);
        let mut class = vec![u32::MAX; mdp.n_states];
        for st in &order.steps {
            match *st {
                Step::Tree(s) => {
                    let s = s as usize;
                    let nc = match mdp.next(s, policy[s] as usize) {
                        Next::State(t) => class[t as usize],
                        Next::Terminal(_) => TERMINAL,
                    };
                    class[s] = self.tree_class(mdp.reward_index(s, policy[s] as usize), nc);
                }
                Step::Cycle { start, len } => {
                    let cyc = &order.cycle_states[start..start + len];
                    let seq: Vec<u16> = cyc
                        .iter()
                        .map(|&c| mdp.reward_index(c as usize, policy[c as usize] as usize))
                        .collect();
                    for (j, c) in self.cycle_classes(seq).into_iter().enumerate() {
                        class[cyc[j] as usize] = c;
                    }
                }
            }
        }
        class
    }

    /// The id of the advantage of reward `r` into class `ct` from class `cs`.
    fn adv(&mut self, cs: u32, r: u16, ct: u32) -> u32 {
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
        self.advs.push(a);
        let id = (self.advs.len() - 1) as u32;
        self.adv_index.insert((cs, r, ct), id);
        id
    }

    /// Sign of advantage `id` at `x`.
    fn sign_at(&self, id: u32, x: &Frac) -> Ordering {
        let a = &self.advs[id as usize];
        (&a.a0 * &x.d + &a.a1 * &self.den * &x.n).cmp(&BigInt::zero())
    }

    /// Where advantage `id` vanishes (it must have `a1 != 0`).
    fn root(&self, id: u32) -> Frac {
        let a = &self.advs[id as usize];
        let d = &self.den * &a.a1;
        if d.is_positive() {
            Frac { n: -&a.a0, d }
        } else {
            Frac {
                n: a.a0.clone(),
                d: -d,
            }
        }
    }
}

/// Which side of a point a germ looks at.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Side {
    Right,
    Left,
}

/// A policy's advantages and its interval of optimality `[a, b]` (`None`: infinite).
struct Interval {
    a: Option<Frac>,
    b: Option<Frac>,
    /// Advantage id per `(s, a)`.
    adv: Vec<u32>,
    zero_mask: Vec<u8>,
}

/// Per advantage id, a value stamped with the call that computed it: dense memo tables
/// reset by bumping the stamp rather than by clearing.
#[derive(Default)]
struct Stamped {
    marks: Vec<(u32, Ordering)>,
    now: u32,
}

impl Stamped {
    fn next(&mut self, n: usize) {
        self.now += 1;
        if self.marks.len() < n {
            self.marks.resize(n, (0, Ordering::Equal));
        }
    }

    fn get_or(&mut self, id: u32, f: impl FnOnce() -> Ordering) -> (Ordering, bool) {
        let m = &mut self.marks[id as usize];
        if m.0 == self.now {
            (m.1, false)
        } else {
            *m = (self.now, f());
            (m.1, true)
        }
    }
}

/// The previous pivot step's classes and advantage ids (a state whose class and successors'
/// classes are unchanged keeps its advantages without a look-up).
#[derive(Default)]
struct Prev {
    class: Vec<u32>,
    adv: Vec<u32>,
}

/// The advantage ids of `policy`, and per state an action whose germ at `at` on `side` is
/// positive.
fn advantages(
    mdp: &DetMdp,
    ar: &mut Arith,
    policy: &[u8],
    (x, side): (&Frac, Side),
    memo: &mut Stamped,
    prev: &mut Prev,
) -> (Vec<u32>, Vec<Option<u8>>) {
    let class = ar.classes(mdp, policy);
    let na = mdp.n_actions;
    let mut adv = Vec::with_capacity(mdp.n_states * na);
    let mut improve = vec![None; mdp.n_states];
    let reuse = prev.class.len() == class.len();
    for s in 0..mdp.n_states {
        let same_s = reuse && prev.class[s] == class[s];
        for act in 0..na {
            let (ct, same_t) = match mdp.next(s, act) {
                Next::State(t) => (
                    class[t as usize],
                    reuse && prev.class[t as usize] == class[t as usize],
                ),
                Next::Terminal(_) => (TERMINAL, true),
            };
            let id = if same_s && same_t {
                prev.adv[s * na + act]
            } else {
                ar.adv(class[s], mdp.reward_index(s, act), ct)
            };
            adv.push(id);
            if memo.marks.len() <= id as usize {
                memo.marks.resize(ar.advs.len(), (0, Ordering::Equal));
            }
            let (sign, _) = memo.get_or(id, || {
                let a = &ar.advs[id as usize];
                if a.is_zero() {
                    return Ordering::Equal;
                }
                match ar.sign_at(id, x) {
                    Ordering::Equal if side == Side::Right => a.a1.cmp(&BigInt::zero()),
                    Ordering::Equal => BigInt::zero().cmp(&a.a1),
                    o => o,
                }
            });
            if sign == Ordering::Greater && improve[s].is_none() {
                improve[s] = Some(act as u8);
            }
        }
    }
    prev.class = class;
    prev.adv.clone_from(&adv);
    (adv, improve)
}

/// The interval of a policy optimal somewhere, from its advantages.
fn interval(mdp: &DetMdp, ar: &Arith, adv: Vec<u32>, memo: &mut Stamped) -> Interval {
    let mut zero_mask = vec![0u8; mdp.n_states];
    let (mut a, mut b): (Option<Frac>, Option<Frac>) = (None, None);
    memo.next(ar.advs.len());
    for (k, &id) in adv.iter().enumerate() {
        let v = &ar.advs[id as usize];
        if v.is_zero() {
            zero_mask[k / mdp.n_actions] |= 1 << (k % mdp.n_actions);
            continue;
        }
        if v.a1.is_zero() || !memo.get_or(id, || Ordering::Equal).1 {
            continue;
        }
        let root = ar.root(id);
        // A1 > 0: optimal only while r <= root; A1 < 0: while r >= root.
        if v.a1.is_positive() {
            if b.as_ref().is_none_or(|x| root.cmp(x) == Ordering::Less) {
                b = Some(root);
            }
        } else if a.as_ref().is_none_or(|x| root.cmp(x) == Ordering::Greater) {
            a = Some(root);
        }
    }
    Interval {
        a,
        b,
        adv,
        zero_mask,
    }
}

/// The optimal sets at `x`, one end of `iv`.
fn mask_at(iv: &Interval, ar: &Arith, na: usize, x: &Frac, memo: &mut Stamped) -> Vec<u8> {
    let mut m = iv.zero_mask.clone();
    memo.next(ar.advs.len());
    for (k, &id) in iv.adv.iter().enumerate() {
        if ar.advs[id as usize].a1.is_zero() {
            continue;
        }
        if memo.get_or(id, || ar.sign_at(id, x)).0 == Ordering::Equal {
            m[k / na] |= 1 << (k % na);
        }
    }
    m
}

/// Policy iteration on the germs at `x` on `side`, from `policy`.
fn pivot(
    mdp: &DetMdp,
    ar: &mut Arith,
    policy: &mut [u8],
    at: (&Frac, Side),
    memo: &mut Stamped,
    prev: &mut Prev,
) -> Interval {
    // A sign at one point depends on the advantage only: one stamp per pivot.
    memo.next(ar.advs.len());
    loop {
        let (adv, improve) = advantages(mdp, ar, policy, at, memo, prev);
        if improve.iter().all(Option::is_none) {
            return interval(mdp, ar, adv, memo);
        }
        for (p, a) in policy.iter_mut().zip(&improve) {
            if let Some(a) = a {
                *p = *a;
            }
        }
    }
}

/// Every breakpoint in `r_abs` (all reals) of the optimal policy set of `mdp` at `gamma`,
/// with the optimal sets on and between them. Breakpoints are [`Root::rational`]s.
///
/// # Errors
/// [`SolveError::Mdp`].
///
/// # Complexity
/// See the module docs.
pub fn analyse_absorbing(mdp: &DetMdp, gamma: &Gamma) -> Result<ParamAnalysis, SolveError> {
    mdp.validate()?;
    let na = mdp.n_actions;
    let mut ar = Arith::new(mdp, gamma);
    let zero = Frac {
        n: BigInt::zero(),
        d: BigInt::one(),
    };
    let sol = solve(
        mdp,
        gamma,
        &TerminalValues::absorbing(gamma, &BigRational::zero()),
        Method::ExactPolicyCertificate,
    )?;
    // Optimal at 0; the germ right of 0 makes its interval reach beyond 0.
    let mut start_policy = sol.policy;
    let mut memo = Stamped::default();
    let mut prev = Prev::default();
    let start = pivot(
        mdp,
        &mut ar,
        &mut start_policy,
        (&zero, Side::Right),
        &mut memo,
        &mut prev,
    );
    let start_prev = Prev {
        class: prev.class.clone(),
        adv: prev.adv.clone(),
    };
    let mut stats = ParamStats {
        samples: 1,
        ..ParamStats::default()
    };
    // Rightwards: breakpoints at and above the start interval's right end.
    let mut right: Vec<(Frac, Vec<u8>, Vec<u8>)> = Vec::new(); // (point, at, after)
    let mut policy = start_policy.clone();
    let mut cur_b = start.b.clone();
    let mut at_front = cur_b
        .as_ref()
        .map(|b| mask_at(&start, &ar, na, b, &mut memo));
    while let Some(f) = cur_b.take() {
        let iv = pivot(
            mdp,
            &mut ar,
            &mut policy,
            (&f, Side::Right),
            &mut memo,
            &mut prev,
        );
        debug_assert!(iv
            .a
            .as_ref()
            .is_some_and(|a| a.cmp(&f) != Ordering::Greater));
        let after = iv.zero_mask.clone();
        let next_at = iv.b.as_ref().map(|b| mask_at(&iv, &ar, na, b, &mut memo));
        right.push((f, at_front.take().expect("mask at the end"), after));
        at_front = next_at;
        cur_b = iv.b;
    }
    // Leftwards, mirrored.
    let mut left: Vec<(Frac, Vec<u8>, Vec<u8>)> = Vec::new(); // (point, at, before)
    let mut policy = start_policy;
    let mut cur_a = start.a.clone();
    let mut prev = start_prev;
    let mut at_front = cur_a
        .as_ref()
        .map(|a| mask_at(&start, &ar, na, a, &mut memo));
    while let Some(f) = cur_a.take() {
        let iv = pivot(
            mdp,
            &mut ar,
            &mut policy,
            (&f, Side::Left),
            &mut memo,
            &mut prev,
        );
        debug_assert!(iv.b.as_ref().is_some_and(|b| b.cmp(&f) != Ordering::Less));
        let before = iv.zero_mask.clone();
        let next_at = iv.a.as_ref().map(|a| mask_at(&iv, &ar, na, a, &mut memo));
        left.push((f, at_front.take().expect("mask at the end"), before));
        at_front = next_at;
        cur_a = iv.a;
    }
    let mut breakpoints = Vec::new();
    let mut pieces = Vec::new();
    for (x, at, before) in left.into_iter().rev() {
        pieces.push(before);
        breakpoints.push(Breakpoint {
            root: Root::rational(x.reduced()),
            optimal: at,
        });
    }
    pieces.push(start.zero_mask.clone());
    for (x, at, after) in right {
        breakpoints.push(Breakpoint {
            root: Root::rational(x.reduced()),
            optimal: at,
        });
        pieces.push(after);
    }
    stats.polys = ar.advs.len();
    stats.max_degree = 1;
    Ok(ParamAnalysis {
        breakpoints,
        pieces,
        stats,
    })
}

/// An interval of absorbing rewards; `None` ends are infinite.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Window {
    /// Lower end.
    pub lo: Option<BigRational>,
    /// Whether `lo` itself belongs to the window.
    pub lo_closed: bool,
    /// Upper end.
    pub hi: Option<BigRational>,
    /// Whether `hi` itself belongs to the window.
    pub hi_closed: bool,
}

impl Window {
    /// `true` iff `x` lies in the window.
    pub fn contains(&self, x: &BigRational) -> bool {
        let above = match &self.lo {
            None => true,
            Some(l) => x > l || (self.lo_closed && x == l),
        };
        let below = match &self.hi {
            None => true,
            Some(h) => x < h || (self.hi_closed && x == h),
        };
        above && below
    }
}

/// The maximal windows where `f`'s worst-case success equals `total` (every optimal policy
/// succeeds from every start), from a step function over rational breakpoints.
pub fn full_success_windows(f: &StepFn<SuccessRange>, total: &BigRational) -> Vec<Window> {
    let full = |v: &SuccessRange| &v.min == total;
    let pt = |i: usize| -> BigRational {
        f.points[i]
            .as_rational()
            .expect("absorbing-reward breakpoints are rational")
            .clone()
    };
    let mut out = Vec::new();
    let mut open: Option<(Option<BigRational>, bool)> =
        full(&f.between[0]).then_some((None, false));
    for i in 0..f.points.len() {
        let (at, after) = (full(&f.at[i]), full(&f.between[i + 1]));
        match (open.is_some(), at, after) {
            (true, true, true) => {}
            (true, true, false) => {
                let (lo, lc) = open.take().expect("open");
                out.push(Window {
                    lo,
                    lo_closed: lc,
                    hi: Some(pt(i)),
                    hi_closed: true,
                });
            }
            (true, false, a) => {
                let (lo, lc) = open.take().expect("open");
                out.push(Window {
                    lo,
                    lo_closed: lc,
                    hi: Some(pt(i)),
                    hi_closed: false,
                });
                if a {
                    open = Some((Some(pt(i)), false));
                }
            }
            (false, true, true) => open = Some((Some(pt(i)), true)),
            (false, true, false) => out.push(Window {
                lo: Some(pt(i)),
                lo_closed: true,
                hi: Some(pt(i)),
                hi_closed: true,
            }),
            (false, false, true) => open = Some((Some(pt(i)), false)),
            (false, false, false) => {}
        }
    }
    if let Some((lo, lc)) = open {
        out.push(Window {
            lo,
            lo_closed: lc,
            hi: None,
            hi_closed: false,
        });
    }
    out
}
