//! Exact `BigRational` evaluation of a deterministic stationary policy, sharing equal values.
//!
//! Along the policy, `V(s) = r(s) + gamma * V(next(s))`, and a cycle `c_0 -> ... -> c_{C-1}
//! -> c_0` has `V(c_0) = (sum_{k<C} gamma^k r(c_k)) / (1 - gamma^C)`. Rational values at
//! `gamma = 99/100` have denominators like `100^depth * (100^C - 99^C)`, so arithmetic is the
//! cost. It is paid once per **value class**, not once per state: states are hash-consed by
//! the structure that determines their value, `(reward index, class of successor)` off cycles
//! and the rotated reward sequence on cycles. Equal keys imply equal values, so sharing is
//! exact (never a heuristic); different keys may still have equal values, which the
//! certificate compares exactly. In MiniGrid components the number of classes is typically a
//! few hundred, against tens of thousands of states.
//!
//! # Complexity
//! O(n_states) hash operations plus O(n_classes) rational operations (cycles of length
//! `C <= 64` also cost O(C^2) to build their keys; longer cycles get fresh classes).
//! Auxiliary space O(n_states + n_classes).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use num_rational::BigRational;
use num_traits::{One, Zero};

use super::policy_graph::{evaluation_order, Step};
use super::{DetMdp, Next, TerminalKind, TerminalValues};

/// Exact values of every state of a component, stored once per value class.
///
/// Classes `0, 1, 2` are the terminal kinds in [`TerminalKind::ALL`] order.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactValues {
    class: Vec<u32>,
    class_values: Vec<BigRational>,
    class_f64: Vec<f64>,
}

impl ExactValues {
    /// The exact value of state `s`.
    pub fn get(&self, s: usize) -> &BigRational {
        &self.class_values[self.class[s] as usize]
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

    /// The exact value of a class.
    pub fn class_value(&self, c: u32) -> &BigRational {
        &self.class_values[c as usize]
    }

    /// The value of a class rounded to the nearest `f64`.
    pub fn class_value_f64(&self, c: u32) -> f64 {
        self.class_f64[c as usize]
    }

    /// Number of classes, terminal classes included.
    pub fn n_classes(&self) -> usize {
        self.class_values.len()
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.class.len()
    }

    /// `true` for a component without states.
    pub fn is_empty(&self) -> bool {
        self.class.is_empty()
    }

    /// Every state's value, cloned into a plain vector.
    pub fn to_vec(&self) -> Vec<BigRational> {
        (0..self.len()).map(|s| self.get(s).clone()).collect()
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
    let order = evaluation_order(mdp, policy);
    let mut class = vec![u32::MAX; mdp.n_states];
    let mut class_values: Vec<BigRational> = terminal.values.to_vec();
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
                    let v = &mdp.reward_values[r as usize] + gamma * &class_values[nc as usize];
                    class_values.push(v);
                    (class_values.len() - 1) as u32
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
                let vals = cycle_values(mdp, gamma, &seq);
                for (j, v) in vals.into_iter().enumerate() {
                    let c = if keyed {
                        let key = rotation(j);
                        if let Some(&c) = cycles.get(&key) {
                            c // a shorter period repeats a rotation within this cycle
                        } else {
                            class_values.push(v);
                            let c = (class_values.len() - 1) as u32;
                            cycles.insert(key, c);
                            c
                        }
                    } else {
                        class_values.push(v);
                        (class_values.len() - 1) as u32
                    };
                    class[cyc[j] as usize] = c;
                }
            }
        }
    }
    let class_f64 = class_values.iter().map(super::to_f64).collect();
    ExactValues {
        class,
        class_values,
        class_f64,
    }
}

/// Values at every position of a cycle with reward indices `seq` (position 0 first).
fn cycle_values(mdp: &DetMdp, gamma: &BigRational, seq: &[u16]) -> Vec<BigRational> {
    let r = |j: usize| &mdp.reward_values[seq[j] as usize];
    // Horner from the back: sum_{k<C} gamma^k r_k = r_0 + gamma (r_1 + gamma (...)).
    let mut sum = BigRational::zero();
    for j in (0..seq.len()).rev() {
        sum = r(j) + gamma * &sum;
    }
    let denom = BigRational::one() - num_traits::pow(gamma.clone(), seq.len());
    let v0 = sum / denom;
    let mut vals = vec![BigRational::zero(); seq.len()];
    let mut next = v0.clone();
    for j in (1..seq.len()).rev() {
        next = r(j) + gamma * &next;
        vals[j] = next.clone();
    }
    vals[0] = v0;
    vals
}
