//! Exact evaluation of a deterministic stationary policy, sharing equal values, without gcds.
//!
//! Along the policy, `V(s) = r(s) + gamma * V(next(s))`, and a cycle `c_0 -> ... -> c_{C-1}
//! -> c_0` has `V(c_0) = (sum_{k<C} gamma^k r(c_k)) / (1 - gamma^C)`.
//!
//! **Why not `BigRational` arithmetic.** Every `BigRational` operation normalises with a gcd,
//! and `num-bigint`'s gcd costs about 40 multiplications at these sizes (measured: 7 us for
//! one `r + gamma * v` on 60-bit numbers). Instead, with `gamma = p / q` in lowest terms and
//! `D` the common denominator of all rewards and terminal values (`r_i = a_i / D`), every value
//! is kept in the scaled form
//!
//! `V = N / (D * q^k * B)`
//!
//! where `B` belongs to the value's **root**: 1 for paths ending in a terminal, and
//! `q^C - p^C` for paths ending in a cycle of length `C`; `k` is the distance to the root.
//! One policy step is then pure integer arithmetic, `N = a * (q^k B) + p * N'` at depth
//! `k = k' + 1`, with the powers `q^k B` cached per root. Values become normalised
//! `BigRational`s only when asked for ([`ExactValues::get`]).
//!
//! **Sharing.** The cost is paid once per value class, not once per state: states are
//! hash-consed by the structure that determines their value, `(reward index, class of
//! successor)` off cycles and the rotated reward sequence on cycles. Equal keys imply equal
//! values, so sharing is exact (never a heuristic); different keys may still have equal
//! values, which the certificate compares exactly.
//!
//! # Complexity
//! O(n_states) hash operations plus O(n_classes) big-integer multiply-adds (cycles of length
//! `C <= 64` also cost O(C^2) to build their keys; longer cycles get fresh classes).
//! Auxiliary space O(n_states + n_classes).

use std::cmp::Ordering;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use num_bigint::{BigInt, BigUint};
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

use super::policy_graph::{evaluation_order, Step};
use super::{DetMdp, Next, TerminalKind, TerminalValues};

/// A value in scaled form `n / (D * q^k * B_root)` (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Scaled {
    n: BigInt,
    k: u32,
    root: u32,
}

/// The integer arithmetic of one evaluation: `gamma = p / q`, the common denominator `D`,
/// scaled rewards and terminal values, and per root the cached powers `q^k * B`.
#[derive(Clone, Debug)]
pub(crate) struct Arith {
    p: BigInt,
    q: BigInt,
    den: BigInt,
    rewards: Vec<BigInt>,
    terminals: [BigInt; 3],
    /// `qkb[root][k] = q^k * B_root`; root 0 has `B = 1`.
    qkb: Vec<Vec<BigInt>>,
}

impl Arith {
    pub(crate) fn new(mdp: &DetMdp, gamma: &BigRational, terminal: &TerminalValues) -> Self {
        let values = || mdp.reward_values.iter().chain(terminal.values.iter());
        let den = common_denominator(values());
        let den_pow2 = power_of_two(&den);
        let scale = |v: &BigRational| match (den_pow2, power_of_two(v.denom())) {
            (Some(e), Some(d)) => v.numer() << (e - d),
            _ => v.numer() * (&den / v.denom()),
        };
        Arith {
            p: gamma.numer().clone(),
            q: gamma.denom().clone(),
            rewards: mdp.reward_values.iter().map(scale).collect(),
            terminals: std::array::from_fn(|i| scale(&terminal.values[i])),
            den,
            qkb: vec![vec![BigInt::one()]],
        }
    }

    /// `q^k * B_root`, extending the cache as needed.
    fn qkb(&mut self, root: u32, k: u32) -> &BigInt {
        qkb_of(&mut self.qkb, &self.q, root, k)
    }

    fn terminal(&self, kind: TerminalKind) -> Scaled {
        Scaled {
            n: self.terminals[kind.index()].clone(),
            k: 0,
            root: 0,
        }
    }

    /// `r_idx + gamma * next`, exactly.
    pub(crate) fn step(&mut self, r_idx: u16, next: &Scaled) -> Scaled {
        let k = next.k + 1;
        let head = if self.rewards[r_idx as usize].is_zero() {
            BigInt::zero()
        } else {
            &self.rewards[r_idx as usize] * qkb_of(&mut self.qkb, &self.q, next.root, k)
        };
        Scaled {
            n: head + &self.p * &next.n,
            k,
            root: next.root,
        }
    }

    /// Exact comparison of two scaled values (denominators are positive).
    pub(crate) fn cmp(&mut self, x: &Scaled, y: &Scaled) -> Ordering {
        if x.root == y.root && x.k == y.k {
            return x.n.cmp(&y.n);
        }
        // x.n / (D q^kx Bx) vs y.n / (D q^ky By)  <=>  x.n q^ky By vs y.n q^kx Bx.
        let (xs, ys) = (x.n.sign(), y.n.sign());
        if xs != ys {
            return xs.cmp(&ys);
        }
        let lhs = &x.n * qkb_of(&mut self.qkb, &self.q, y.root, y.k);
        let rhs = &y.n * qkb_of(&mut self.qkb, &self.q, x.root, x.k);
        lhs.cmp(&rhs)
    }

    /// Adds a cycle root with `B = q^C - p^C`.
    fn cycle_root(&mut self, c: usize) -> u32 {
        let b = num_traits::pow(self.q.clone(), c) - num_traits::pow(self.p.clone(), c);
        self.qkb.push(vec![b]);
        (self.qkb.len() - 1) as u32
    }

    /// The denominator `D q^k B` of `x`.
    fn denom(&mut self, x: &Scaled) -> BigInt {
        let d = self.qkb(x.root, x.k).clone();
        if self.den.is_one() {
            d
        } else {
            d * &self.den
        }
    }

    /// Nearest `f64` ([`nearest_f64`]; with `D = 2^e` the denominator is not even formed).
    fn approx_f64(&mut self, x: &Scaled) -> f64 {
        match power_of_two(&self.den) {
            Some(e) => nearest_f64(&x.n, qkb_of(&mut self.qkb, &self.q, x.root, x.k), e),
            None => {
                let d = self.denom(x);
                nearest_f64(&x.n, &d, 0)
            }
        }
    }
}

/// `x = t 2^s` rounded down to its leading 128 bits `t` (`2^127 <= t < 2^128`; exact when
/// `s <= 0`), for `x > 0`.
fn top_bits(x: &BigUint) -> (u128, i64) {
    let mut digits = x.iter_u64_digits().rev();
    let (d2, d1, d0) = (
        digits.next().unwrap_or(0),
        digits.next().unwrap_or(0),
        digits.next().unwrap_or(0),
    );
    let lead = d2.leading_zeros();
    let mut t = (((d2 as u128) << 64) | d1 as u128) << lead;
    if lead > 0 {
        t |= (d0 >> (64 - lead)) as u128;
    }
    (t, x.bits() as i64 - 128)
}

/// `2^k` as an `f64`, for `-1022 <= k <= 1023`.
fn pow2(k: i64) -> Option<f64> {
    (-1022..=1023)
        .contains(&k)
        .then(|| f64::from_bits(((k + 1023) as u64) << 52))
}

/// The `f64` nearest to `n / (d 2^e)` (ties to even, `d > 0`): what `BigRational::to_f64`
/// gives for the unnormalised ratio, without allocating when the leading bits decide it.
///
/// With `n = N 2^sn + ...` and `d = M 2^sm + ...` cut to 128 and 64 leading bits, `|n| / d`
/// lies in `[N / (M + 1), (N + 1) / M] 2^(sn - sm)`, and for `q0 = floor(N / M)` (64 or 65
/// bits) that interval is within `[q0 - 4, q0 + 2] 2^(sn - sm)`. Rounding is monotone, so
/// when both ends round to the same double, so does the ratio; scaling by a power of two is
/// exact while the result stays normal. Otherwise (about one ratio in 300, or an exponent out
/// of range) the exact conversion decides.
pub fn nearest_f64(n: &BigInt, d: &BigInt, e: u64) -> f64 {
    if n.is_zero() {
        return 0.0;
    }
    let fast = || -> Option<f64> {
        let (nt, sn) = top_bits(n.magnitude());
        let (mt, sm) = top_bits(d.magnitude());
        let m = mt >> 64;
        let q0 = nt / m;
        let (lo, hi) = ((q0 - 4) as f64, (q0 + 2) as f64);
        if lo != hi {
            return None;
        }
        let k = sn - (sm + 64) - i64::try_from(e).ok()?;
        let v = lo * pow2(k)?;
        v.is_normal().then_some(v)
    };
    match fast() {
        Some(v) if n.is_negative() => -v,
        Some(v) => v,
        None => {
            let d = if e == 0 { d.clone() } else { d << e };
            BigRational::new_raw(n.clone(), d)
                .to_f64()
                .unwrap_or(f64::NAN)
        }
    }
}

/// `e` when `d = 2^e` (`d > 0`).
fn power_of_two(d: &BigInt) -> Option<u64> {
    let e = d.trailing_zeros()?;
    (d.bits() == e + 1).then_some(e)
}

/// The least common multiple of the denominators of `values`. Rewards that are doubles have
/// power-of-two denominators, whose lcm is the largest: only the others need a gcd each.
fn common_denominator<'a>(values: impl Iterator<Item = &'a BigRational>) -> BigInt {
    let (mut e_max, mut den) = (0u64, BigInt::one());
    for v in values {
        match power_of_two(v.denom()) {
            Some(e) => e_max = e_max.max(e),
            None => den = den.lcm(v.denom()),
        }
    }
    if e_max == 0 {
        den
    } else {
        den.lcm(&(BigInt::one() << e_max))
    }
}

/// `cache[root][k] = q^k * B_root`, extended on demand (a free function so callers can borrow
/// other fields of [`Arith`] at the same time).
fn qkb_of<'a>(cache: &'a mut [Vec<BigInt>], q: &BigInt, root: u32, k: u32) -> &'a BigInt {
    let v = &mut cache[root as usize];
    while v.len() <= k as usize {
        let next = v.last().expect("cache starts with B") * q;
        v.push(next);
    }
    &v[k as usize]
}

/// Exact values of every state of a component, stored once per value class.
///
/// Classes `0, 1, 2` are the terminal kinds in [`TerminalKind::ALL`] order.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactValues {
    class: Vec<u32>,
    scaled: Vec<Scaled>,
    class_f64: Vec<f64>,
    /// `B` per root, and the constants needed to turn a scaled value into a rational.
    root_b: Vec<BigInt>,
    q: BigInt,
    den: BigInt,
}

impl ExactValues {
    /// The exact value of state `s`, as a normalised rational.
    ///
    /// # Complexity
    /// One big-integer gcd (the values are stored unnormalised; see the module docs).
    pub fn get(&self, s: usize) -> BigRational {
        self.class_value(self.class[s])
    }

    /// The value of state `s` rounded to the nearest `f64`.
    pub fn get_f64(&self, s: usize) -> f64 {
        self.class_f64[self.class[s] as usize]
    }

    /// The value class of state `s`: states of one class have equal values.
    pub fn class_of(&self, s: usize) -> u32 {
        self.class[s]
    }

    /// The class of a terminal kind (its value is the terminal value).
    pub fn terminal_class(kind: TerminalKind) -> u32 {
        kind.index() as u32
    }

    /// The exact value of a class, normalised.
    pub fn class_value(&self, c: u32) -> BigRational {
        let x = &self.scaled[c as usize];
        let d = num_traits::pow(self.q.clone(), x.k as usize)
            * &self.root_b[x.root as usize]
            * &self.den;
        BigRational::new(x.n.clone(), d)
    }

    /// The exact value of state `s` as an unnormalised ratio `n / (D q^k B)` (no gcd): for
    /// exact sums that normalise once at the end.
    pub fn get_raw(&self, s: usize) -> BigRational {
        let x = &self.scaled[self.class[s] as usize];
        let d = num_traits::pow(self.q.clone(), x.k as usize)
            * &self.root_b[x.root as usize]
            * &self.den;
        BigRational::new_raw(x.n.clone(), d)
    }

    /// `sum_i p_i V(s_i)` over `terms` `(s_i, p_i)`, exactly, as unnormalised ratios whose sum
    /// it is: one per (value root, denominator of `p_i`), each over `den(p) D q^K B_root` with
    /// `K` the largest depth among its terms, so a term costs two multiplications and an
    /// addition instead of forming its own denominator ([`ExactValues::get_raw`]).
    pub fn weighted_sums(&self, terms: &[(usize, &BigRational)]) -> Vec<BigRational> {
        struct Group<'a> {
            root: u32,
            p_den: &'a BigInt,
            k: u32,
            n: BigInt,
        }
        let find = |gs: &[Group], root: u32, d: &BigInt| {
            gs.iter().position(|g| g.root == root && g.p_den == d)
        };
        let mut groups: Vec<Group> = Vec::new();
        for &(s, p) in terms {
            let x = &self.scaled[self.class[s] as usize];
            match find(&groups, x.root, p.denom()) {
                Some(i) => groups[i].k = groups[i].k.max(x.k),
                None => groups.push(Group {
                    root: x.root,
                    p_den: p.denom(),
                    k: x.k,
                    n: BigInt::zero(),
                }),
            }
        }
        let k_max = groups.iter().map(|g| g.k).max().unwrap_or(0) as usize;
        let mut q_pow = vec![BigInt::one()];
        for j in 0..k_max {
            let next = &q_pow[j] * &self.q;
            q_pow.push(next);
        }
        for &(s, p) in terms {
            let x = &self.scaled[self.class[s] as usize];
            let i = find(&groups, x.root, p.denom()).expect("grouped above");
            let term = &x.n * p.numer();
            match (groups[i].k - x.k) as usize {
                0 => groups[i].n += term,
                shift => groups[i].n += term * &q_pow[shift],
            }
        }
        groups
            .into_iter()
            .map(|g| {
                let d = g.p_den * &q_pow[g.k as usize] * &self.root_b[g.root as usize] * &self.den;
                BigRational::new_raw(g.n, d)
            })
            .collect()
    }

    /// The value of a class rounded to the nearest `f64`.
    pub fn class_value_f64(&self, c: u32) -> f64 {
        self.class_f64[c as usize]
    }

    pub(crate) fn scaled(&self, c: u32) -> &Scaled {
        &self.scaled[c as usize]
    }

    /// Number of classes, terminal classes included.
    pub fn n_classes(&self) -> usize {
        self.scaled.len()
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.class.len()
    }

    /// `true` for a component without states.
    pub fn is_empty(&self) -> bool {
        self.class.is_empty()
    }

    /// Every state's value, normalised (one gcd per class).
    pub fn to_vec(&self) -> Vec<BigRational> {
        let per_class: Vec<BigRational> = (0..self.n_classes() as u32)
            .map(|c| self.class_value(c))
            .collect();
        self.class
            .iter()
            .map(|&c| per_class[c as usize].clone())
            .collect()
    }

    /// The class `next` leads to: a terminal class or the successor's class.
    pub fn class_of_next(&self, next: Next) -> u32 {
        match next {
            Next::State(t) => self.class[t as usize],
            Next::Terminal(k) => Self::terminal_class(k),
        }
    }
}

/// A multiplicative hasher for the `u64` keys below; SipHash would dominate the run time, and
/// the keys are not attacker-controlled.
#[derive(Default)]
pub(crate) struct FxHasher(u64);

impl Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_u32(&mut self, x: u32) {
        self.write_u64(x as u64)
    }
    fn write_u16(&mut self, x: u16) {
        self.write_u64(x as u64)
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64)
    }
}

pub(crate) type FxBuild = BuildHasherDefault<FxHasher>;

/// Cycles longer than this get fresh classes instead of O(C^2) rotation keys.
const MAX_KEYED_CYCLE: usize = 64;

/// Exact values of `policy` on `mdp`.
///
/// # Complexity
/// See the module docs.
pub fn evaluate(
    mdp: &DetMdp,
    gamma: &BigRational,
    terminal: &TerminalValues,
    policy: &[u8],
) -> ExactValues {
    evaluate_scaled(mdp, gamma, terminal, policy).0
}

/// [`evaluate`], also returning the arithmetic context for exact comparisons.
pub(crate) fn evaluate_scaled(
    mdp: &DetMdp,
    gamma: &BigRational,
    terminal: &TerminalValues,
    policy: &[u8],
) -> (ExactValues, Arith) {
    let mut ar = Arith::new(mdp, gamma, terminal);
    let order = evaluation_order(mdp, policy);
    let mut class = vec![u32::MAX; mdp.n_states];
    let mut scaled: Vec<Scaled> = TerminalKind::ALL.iter().map(|&k| ar.terminal(k)).collect();
    let mut tree: HashMap<u64, u32, FxBuild> = HashMap::default();
    let mut cycles: HashMap<Vec<u16>, u32, FxBuild> = HashMap::default();
    let r_idx = |s: usize| mdp.reward_index(s, policy[s] as usize);
    let next_class = |class: &[u32], s: usize| match mdp.next(s, policy[s] as usize) {
        Next::State(t) => class[t as usize],
        Next::Terminal(k) => k.index() as u32,
    };

    for step in &order.steps {
        match *step {
            Step::Tree(s) => {
                let s = s as usize;
                let (r, nc) = (r_idx(s), next_class(&class, s));
                let key = ((r as u64) << 32) | nc as u64;
                class[s] = *tree.entry(key).or_insert_with(|| {
                    let v = ar.step(r, &scaled[nc as usize]);
                    scaled.push(v);
                    (scaled.len() - 1) as u32
                });
            }
            Step::Cycle { start, len } => {
                let cyc = &order.cycle_states[start..start + len];
                let seq: Vec<u16> = cyc.iter().map(|&c| r_idx(c as usize)).collect();
                let rotation =
                    |j: usize| -> Vec<u16> { seq[j..].iter().chain(&seq[..j]).copied().collect() };
                let keyed = len <= MAX_KEYED_CYCLE;
                if keyed {
                    if let Some(&c0) = cycles.get(&seq) {
                        // A rotation-equal cycle was seen: all its rotations are interned.
                        class[cyc[0] as usize] = c0;
                        for j in 1..len {
                            class[cyc[j] as usize] = cycles[&rotation(j)];
                        }
                        continue;
                    }
                }
                let vals = cycle_values(&mut ar, &seq);
                for (j, v) in vals.into_iter().enumerate() {
                    let c = if keyed {
                        let key = rotation(j);
                        if let Some(&c) = cycles.get(&key) {
                            c // a shorter period repeats a rotation within this cycle
                        } else {
                            scaled.push(v);
                            let c = (scaled.len() - 1) as u32;
                            cycles.insert(key, c);
                            c
                        }
                    } else {
                        scaled.push(v);
                        (scaled.len() - 1) as u32
                    };
                    class[cyc[j] as usize] = c;
                }
            }
        }
    }
    let class_f64 = scaled.iter().map(|x| ar.approx_f64(x)).collect();
    let values = ExactValues {
        class,
        scaled,
        class_f64,
        root_b: ar.qkb.iter().map(|v| v[0].clone()).collect(),
        q: ar.q.clone(),
        den: ar.den.clone(),
    };
    (values, ar)
}

/// Scaled values at every position of a cycle with reward indices `seq` (position 0 first).
fn cycle_values(ar: &mut Arith, seq: &[u16]) -> Vec<Scaled> {
    let c = seq.len();
    // sum_{k<C} gamma^k r_k = N_C / (D q^C) by C steps from 0 on the terminal root (B = 1);
    // dividing by 1 - gamma^C = (q^C - p^C) / q^C gives N_C / (D (q^C - p^C)).
    let mut acc = Scaled {
        n: BigInt::zero(),
        k: 0,
        root: 0,
    };
    for &r in seq.iter().rev() {
        acc = ar.step(r, &acc);
    }
    let root = ar.cycle_root(c);
    let v0 = Scaled {
        n: acc.n,
        k: 0,
        root,
    };
    let mut vals = vec![v0.clone(); c];
    let mut next = v0;
    for j in (1..c).rev() {
        next = ar.step(seq[j], &next);
        vals[j] = next.clone();
    }
    vals
}
