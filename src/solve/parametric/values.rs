//! Values of a deterministic policy as rational functions of gamma, hash-consed: every value
//! is `n(g) / (D B_L(g))` with an integer polynomial `n`, the rewards' common denominator `D`,
//! `B_0 = 1` and `B_L = 1 - g^L` (a path into a terminal, or into a cycle of length `L`).
//!
//! Equal values get one class id across every policy of a run, so the value of a tree state
//! (`r + g * next`), of a cycle position (its rotated reward sequence) and every advantage
//! numerator are computed once per run, not once per policy.
//!
//! # Complexity
//! A new tree class: one polynomial scaling and addition (degree up to the path length). A new
//! cycle of length `L`: `L` such steps. A new advantage: at most two polynomial products.
//! Every repeat: one hash look-up.

use std::collections::HashMap;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, ToPrimitive, Zero};

use super::super::exact_eval::FxBuild;
use super::super::poly::Poly;
use super::small;

/// Every value polynomial met so far, interned, with the memo tables over classes.
pub(super) struct Values {
    /// Integer rewards (over the common denominator `D`).
    rewards: Vec<BigInt>,
    /// The same where it fits a word.
    small_rewards: Vec<Option<i64>>,
    /// `B_L`, index `L`.
    b: Vec<Poly>,
    values: Vec<(Poly, usize)>,
    /// Per class, its numerator in words where every coefficient fits ([`small`]).
    small: Vec<Option<Vec<i64>>>,
    /// The classes whose numerator fits words, keyed by its coefficients followed by `L`;
    /// every other class is in `index` (a numerator is in exactly one of the two).
    small_index: HashMap<Vec<i64>, u32, FxBuild>,
    index: HashMap<(Poly, usize), u32, FxBuild>,
    /// Scratch numerators of the word path.
    buf: [Vec<i64>; 3],
    tree: HashMap<(u16, u32), u32, FxBuild>,
    cycles: HashMap<Vec<u16>, Vec<u32>, FxBuild>,
    /// Advantage memo: `(class, reward, class)` to the sweep's advantage key.
    pub(super) adv: HashMap<(u32, u16, u32), u32, FxBuild>,
}

/// The class of every terminal.
pub(super) const TERMINAL: u32 = 0;

impl Values {
    /// The rewards `reward_values` over their common denominator with `absorbing`; every
    /// terminal is worth `absorbing / (1 - g)` (class [`TERMINAL`]).
    pub(super) fn new(reward_values: &[BigRational], absorbing: &BigRational) -> Values {
        let mut den = BigInt::one();
        for v in reward_values.iter().chain(std::iter::once(absorbing)) {
            den = den.lcm(v.denom());
        }
        let scale = |v: &BigRational| v.numer() * (&den / v.denom());
        let terminal = if absorbing.is_zero() {
            (Poly::zero(), 0)
        } else {
            (Poly::constant(scale(absorbing)), 1)
        };
        let rewards: Vec<BigInt> = reward_values.iter().map(scale).collect();
        let mut v = Values {
            small_rewards: rewards.iter().map(ToPrimitive::to_i64).collect(),
            rewards,
            b: vec![Poly::constant(BigInt::one())],
            values: Vec::new(),
            small: Vec::new(),
            small_index: HashMap::default(),
            index: HashMap::default(),
            buf: Default::default(),
            tree: HashMap::default(),
            cycles: HashMap::default(),
            adv: HashMap::default(),
        };
        let t = v.intern(terminal);
        debug_assert_eq!(t, TERMINAL);
        v
    }

    fn intern(&mut self, v: (Poly, usize)) -> u32 {
        if let Some(mut key) = to_small(&v.0) {
            key.push(v.1 as i64);
            if let Some(&id) = self.small_index.get(&key) {
                return id;
            }
            return self.push_small(key, Some(v.0));
        }
        if let Some(&id) = self.index.get(&v) {
            return id;
        }
        let id = self.values.len() as u32;
        self.values.push(v.clone());
        self.small.push(None);
        self.index.insert(v, id);
        id
    }

    /// A new class whose numerator's words and `L` are `key` (`poly`: the numerator, when
    /// the caller has it).
    fn push_small(&mut self, key: Vec<i64>, poly: Option<Poly>) -> u32 {
        let (&l, coeffs) = key.split_last().expect("a key ends with L");
        let poly =
            poly.unwrap_or_else(|| Poly::new(coeffs.iter().map(|&c| BigInt::from(c)).collect()));
        let id = self.values.len() as u32;
        self.values.push((poly, l as usize));
        self.small.push(Some(coeffs.to_vec()));
        self.small_index.insert(key, id);
        id
    }

    fn b(&mut self, l: usize) -> &Poly {
        while self.b.len() <= l {
            let k = self.b.len();
            self.b.push(Poly::one_minus_x_pow(k));
        }
        &self.b[l]
    }

    /// Numerator of `r + g * next` over the same root.
    fn step(&mut self, r: u16, next: &(Poly, usize)) -> (Poly, usize) {
        let a = self.rewards[r as usize].clone();
        let head = self.b(next.1).scale(&a);
        (head.add(&next.0.shift(1)), next.1)
    }

    /// The class of `r + g * next`.
    pub(super) fn tree(&mut self, r: u16, next: u32) -> u32 {
        if let Some(&c) = self.tree.get(&(r, next)) {
            return c;
        }
        let c = match self.tree_small(r, next) {
            Some(c) => c,
            None => {
                let v = self.step(r, &self.values[next as usize].clone());
                self.intern(v)
            }
        };
        self.tree.insert((r, next), c);
        c
    }

    /// [`Values::tree`]'s new class by the word path (`None`: it does not fit).
    fn tree_small(&mut self, r: u16, next: u32) -> Option<u32> {
        let a = self.small_rewards[r as usize]?;
        let n = self.small[next as usize].as_deref()?;
        let l = self.values[next as usize].1;
        let buf = &mut self.buf[0];
        if !small::step_into(buf, a, l, n) {
            return None;
        }
        buf.push(l as i64);
        if let Some(&c) = self.small_index.get(buf.as_slice()) {
            return Some(c);
        }
        let key = buf.clone();
        Some(self.push_small(key, None))
    }

    /// The classes of a cycle's positions (position `j` pays `seq[j]`).
    pub(super) fn cycle(&mut self, seq: &[u16], out: &mut Vec<u32>) {
        out.clear();
        if let Some(ids) = self.cycles.get(seq) {
            out.extend_from_slice(ids);
            return;
        }
        let len = seq.len();
        // Position 0: sum_k a_k g^k over 1 - g^len; earlier positions by steps.
        let mut vals = vec![(Poly::zero(), len); len];
        let n0 = Poly::new(
            seq.iter()
                .map(|&r| self.rewards[r as usize].clone())
                .collect(),
        );
        vals[0] = (n0, len);
        for j in (1..len).rev() {
            let next = vals[(j + 1) % len].clone();
            vals[j] = self.step(seq[j], &next);
        }
        out.extend(vals.into_iter().map(|v| self.intern(v)));
        self.cycles.insert(seq.to_vec(), out.clone());
    }

    /// The numerator of the advantage of taking reward `r` into class `ct` from class `cs`
    /// (over a denominator positive on `(0, 1)`).
    pub(super) fn advantage(&mut self, cs: u32, r: u16, ct: u32) -> Poly {
        let t = self.values[ct as usize].clone();
        let (q, lt) = self.step(r, &t);
        let ls = self.values[cs as usize].1;
        if ls == lt {
            return q.sub(&self.values[cs as usize].0);
        }
        self.b(ls.max(lt));
        let ns = &self.values[cs as usize].0;
        q.mul(&self.b[ls]).sub(&ns.mul(&self.b[lt]))
    }

    /// [`Values::advantage`] by the word path: the numerator in words (trimmed, in a scratch
    /// buffer), or `None` when a part does not fit (then [`Values::advantage`] computes it).
    pub(super) fn advantage_small(&mut self, cs: u32, r: u16, ct: u32) -> Option<&mut Vec<i64>> {
        let a = self.small_rewards[r as usize]?;
        let t = self.small[ct as usize].as_deref()?;
        let s = self.small[cs as usize].as_deref()?;
        let (lt, ls) = (self.values[ct as usize].1, self.values[cs as usize].1);
        let [q, x, y] = &mut self.buf;
        if !small::step_into(q, a, lt, t) {
            return None;
        }
        if ls == lt {
            return small::sub_into(x, q, s).then_some(x);
        }
        if !small::times_b(x, q, ls) || !small::times_b(q, s, lt) {
            return None;
        }
        small::sub_into(y, x, q).then_some(y)
    }
}

/// A polynomial's coefficients as words, if every one fits.
pub(super) fn to_small(p: &Poly) -> Option<Vec<i64>> {
    p.coeffs().iter().map(ToPrimitive::to_i64).collect()
}
