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
use num_traits::{One, Zero};

use super::super::exact_eval::FxBuild;
use super::super::poly::Poly;
use super::super::DetMdp;

/// Every value polynomial met so far, interned, with the memo tables over classes.
pub(super) struct Values {
    /// Integer rewards (over the common denominator `D`).
    rewards: Vec<BigInt>,
    /// `B_L`, index `L`.
    b: Vec<Poly>,
    values: Vec<(Poly, usize)>,
    index: HashMap<(Poly, usize), u32, FxBuild>,
    tree: HashMap<(u16, u32), u32, FxBuild>,
    cycles: HashMap<Vec<u16>, Vec<u32>, FxBuild>,
    /// Advantage memo: `(class, reward, class)` to the sweep's advantage key.
    pub(super) adv: HashMap<(u32, u16, u32), u32, FxBuild>,
}

/// The class of every terminal.
pub(super) const TERMINAL: u32 = 0;

impl Values {
    /// The rewards of `mdp` over their common denominator with `absorbing`; every terminal
    /// is worth `absorbing / (1 - g)` (class [`TERMINAL`]).
    pub(super) fn new(mdp: &DetMdp, absorbing: &BigRational) -> Values {
        let mut den = BigInt::one();
        for v in mdp.reward_values.iter().chain(std::iter::once(absorbing)) {
            den = den.lcm(v.denom());
        }
        let scale = |v: &BigRational| v.numer() * (&den / v.denom());
        let terminal = if absorbing.is_zero() {
            (Poly::zero(), 0)
        } else {
            (Poly::constant(scale(absorbing)), 1)
        };
        let mut v = Values {
            rewards: mdp.reward_values.iter().map(scale).collect(),
            b: vec![Poly::constant(BigInt::one())],
            values: Vec::new(),
            index: HashMap::default(),
            tree: HashMap::default(),
            cycles: HashMap::default(),
            adv: HashMap::default(),
        };
        let t = v.intern(terminal);
        debug_assert_eq!(t, TERMINAL);
        v
    }

    fn intern(&mut self, v: (Poly, usize)) -> u32 {
        if let Some(&id) = self.index.get(&v) {
            return id;
        }
        let id = self.values.len() as u32;
        self.values.push(v.clone());
        self.index.insert(v, id);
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
        let v = self.step(r, &self.values[next as usize].clone());
        let c = self.intern(v);
        self.tree.insert((r, next), c);
        c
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
}
