//! The sign of an advantage polynomial on `(0, 1)`, summarised once: its roots isolated,
//! refined and separated, with its sign on every gap between them; and the germ of an
//! advantage right of a moving frontier, read off where the frontier falls among its roots.
//!
//! # Complexity
//! Per distinct polynomial of degree `d`, once per run (shared through [`RootCache`]): root
//! isolation ([`Poly::roots_unit`]), refinement to `ROOT_BITS` bits and one exact sign per
//! gap. Locating an increasing frontier among a polynomial's `m` roots costs O(m) exact
//! comparisons over the whole sweep (a cursor per polynomial), most decided by disjoint
//! intervals.

use std::cmp::Ordering;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::super::exact_eval::FxBuild;
use super::super::poly::{Poly, Root};
use super::small;
use super::values::to_small;

/// Bits to which every root is refined right after isolation (then most comparisons are
/// decided by disjoint intervals, without a gcd).
const ROOT_BITS: u32 = 40;

/// The sign of an advantage polynomial on `(0, 1)`, summarised.
#[derive(Clone, Debug)]
pub(super) struct PolyInfo {
    /// Roots in `(0, 1)`, increasing, refined and separated so that `roots[i].hi <
    /// roots[i+1].lo`.
    pub(super) roots: Vec<Root>,
    /// Sign of the (normalized) polynomial on each gap: before root 0, between roots, after
    /// the last.
    gaps: Vec<Ordering>,
}

impl PolyInfo {
    /// The sign, times -1 if `flip`, on the gap after root `gap - 1` (gap 0 is before root 0).
    pub(super) fn gap_sign(&self, flip: bool, gap: usize) -> Ordering {
        let s = self.gaps[gap];
        if flip {
            s.reverse()
        } else {
            s
        }
    }
}

/// Root structures of advantage polynomials shared by many analyses (e.g. every component of
/// a task, analysed in parallel): the same advantage polynomials recur across layouts, and a
/// polynomial's roots do not depend on where it came from, so sharing never changes a result.
///
/// A polynomial is isolated once even when two threads meet it at the same time: the second
/// waits for the first's answer. Two pictures of one task that run side by side (a row's
/// and another's with related rewards) meet many of the same polynomials in the same order,
/// and isolating each twice was most of what running them in parallel cost in CPU.
#[derive(Default)]
pub struct RootCache {
    map: Mutex<HashMap<Poly, Arc<OnceLock<Arc<PolyInfo>>>, FxBuild>>,
}

impl RootCache {
    /// An empty cache.
    pub fn new() -> RootCache {
        RootCache::default()
    }

    fn get(&self, p: &Poly) -> Arc<PolyInfo> {
        let cell = {
            let mut map = self.map.lock().expect("cache lock");
            match map.get(p) {
                Some(c) => c.clone(),
                None => map.entry(p.clone()).or_default().clone(),
            }
        };
        // Isolated outside the map's lock, so other polynomials are not held up.
        cell.get_or_init(|| Arc::new(poly_info(p))).clone()
    }
}

/// Sign of an advantage: identically zero, or the normalized polynomial (index) times a sign.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Adv {
    Zero,
    Poly { id: u32, flip: bool },
}

impl Adv {
    /// A dense id: 0 for zero, `1 + 2 id + flip` otherwise.
    pub(super) fn key(self) -> u32 {
        match self {
            Adv::Zero => 0,
            Adv::Poly { id, flip } => 1 + 2 * id + u32::from(flip),
        }
    }

    /// The inverse of [`Adv::key`].
    pub(super) fn of_key(key: u32) -> Adv {
        if key == 0 {
            Adv::Zero
        } else {
            Adv::Poly {
                id: (key - 1) / 2,
                flip: (key - 1) % 2 == 1,
            }
        }
    }
}

/// The polynomials of one sweeper (every component analysed with the same rewards),
/// numbered, with their shared root structures and degrees.
pub(super) struct PolyCache<'a> {
    pub(super) shared: &'a RootCache,
    /// The normalized polynomials whose coefficients fit words, by those words; every
    /// other one in `index` (each polynomial is in exactly one of the two).
    small_index: HashMap<Vec<i64>, u32, FxBuild>,
    index: HashMap<Poly, u32, FxBuild>,
    pub(super) infos: Vec<Arc<PolyInfo>>,
    pub(super) degrees: Vec<usize>,
}

impl PolyCache<'_> {
    pub(super) fn new(shared: &RootCache) -> PolyCache<'_> {
        PolyCache {
            shared,
            small_index: HashMap::default(),
            index: HashMap::default(),
            infos: Vec::new(),
            degrees: Vec::new(),
        }
    }

    /// The advantage whose numerator is `n`.
    pub(super) fn classify(&mut self, n: Poly) -> Adv {
        if n.is_zero() {
            return Adv::Zero;
        }
        // normalized() makes the leading coefficient positive, so it flips the sign exactly
        // when that coefficient is negative.
        let flip = n.coeffs().last().is_some_and(|c| c.is_negative());
        let norm = n.normalized();
        if let Some(words) = to_small(&norm) {
            if let Some(&id) = self.small_index.get(&words) {
                return Adv::Poly { id, flip };
            }
            let id = self.push(&norm);
            self.small_index.insert(words, id);
            return Adv::Poly { id, flip };
        }
        if let Some(&id) = self.index.get(&norm) {
            return Adv::Poly { id, flip };
        }
        let id = self.push(&norm);
        self.index.insert(norm, id);
        Adv::Poly { id, flip }
    }

    /// [`PolyCache::classify`] of a numerator given in words (nonzero or empty, trimmed;
    /// normalized in place), without a `BigInt` unless the polynomial is new; `None` when
    /// its normalization overflows a word (then `classify` takes it).
    pub(super) fn classify_small(&mut self, n: &mut [i64]) -> Option<Adv> {
        if n.is_empty() {
            return Some(Adv::Zero);
        }
        let flip = small::normalize(n)?;
        if let Some(&id) = self.small_index.get(&*n) {
            return Some(Adv::Poly { id, flip });
        }
        let norm = Poly::new(n.iter().map(|&c| BigInt::from(c)).collect());
        let id = self.push(&norm);
        self.small_index.insert(n.to_vec(), id);
        Some(Adv::Poly { id, flip })
    }

    /// A new normalized polynomial's id, with its root structure and degree.
    fn push(&mut self, norm: &Poly) -> u32 {
        self.degrees.push(norm.degree().unwrap_or(0));
        let info = self.shared.get(norm);
        let id = self.infos.len() as u32;
        self.infos.push(info);
        id
    }
}

fn half() -> BigRational {
    BigRational::new(BigInt::one(), BigInt::from(2))
}

/// Isolates, refines and separates the roots of `p`, and finds its sign on every gap.
fn poly_info(p: &Poly) -> PolyInfo {
    let mut roots = p.roots_unit();
    for r in roots.iter_mut() {
        r.refine_bits(ROOT_BITS);
    }
    let gaps = separate_and_sign(p, &mut roots);
    PolyInfo { roots, gaps }
}

/// Separates the isolated roots of `p` in `(0, 1)` (increasing) by bisection: a strictly
/// positive first `lo`, strictly increasing intervals (`roots[i].hi < roots[i+1].lo`), a
/// last `hi` below 1; and returns `p`'s sign on every gap (before root 0, between roots,
/// after the last), each read at one rational point of the gap. Shared by the sweeps in
/// gamma of deterministic components and of stochastic MDPs
/// ([`crate::solve::stochastic::gamma`]).
pub(crate) fn separate_and_sign(p: &Poly, roots: &mut [Root]) -> Vec<Ordering> {
    let zero = BigRational::zero();
    let one = BigRational::one();
    if let Some(r) = roots.first_mut() {
        while r.lo() <= &zero {
            r.bisect();
        }
    }
    if let Some(r) = roots.last_mut() {
        while r.hi() >= &one {
            r.bisect();
        }
    }
    for i in 1..roots.len() {
        let (a, b) = roots.split_at_mut(i);
        let (x, y) = (&mut a[i - 1], &mut b[0]);
        while x.hi() >= y.lo() {
            if x.hi() - x.lo() >= y.hi() - y.lo() && x.as_rational().is_none() {
                x.bisect();
            } else {
                y.bisect();
            }
        }
    }
    let mut gaps = Vec::with_capacity(roots.len() + 1);
    if roots.is_empty() {
        gaps.push(p.sign_at(&half()));
    } else {
        gaps.push(p.sign_at(&(roots[0].lo() * half())));
        for i in 0..roots.len() {
            let right = roots.get(i + 1).map_or(one.clone(), |r| r.lo().clone());
            let pt = (roots[i].hi() + right) * half();
            gaps.push(p.sign_at(&pt));
        }
    }
    gaps
}

/// Exact comparison of two roots without mutating them (refines clones if needed).
pub fn cmp_roots(a: &Root, b: &Root) -> Ordering {
    if let Some(o) = a.cmp_approx(b) {
        return o;
    }
    // The same polynomial's root in the same isolating interval (a frontier met again, a
    // root shared through the RootCache): equal without a sign evaluation.
    if a == b {
        return Ordering::Equal;
    }
    match (a.as_rational(), b.as_rational()) {
        (Some(x), Some(y)) => return x.cmp(y),
        (Some(x), None) => return b.cmp_rational(x).reverse(),
        (None, Some(y)) => return a.cmp_rational(y),
        (None, None) => {}
    }
    // Each root lies strictly inside its open interval.
    if a.hi() <= b.lo() {
        return Ordering::Less;
    }
    if b.hi() <= a.lo() {
        return Ordering::Greater;
    }
    a.clone().cmp(&mut b.clone())
}

/// Where an increasing frontier lies among each polynomial's roots, and the germ of every
/// advantage met at the current frontier; dense, reset by generation stamps rather than by
/// clearing.
#[derive(Default)]
pub(super) struct Frontier {
    /// The covered range is `(0, at]`; `None` is 0.
    pub(super) at: Option<Root>,
    /// Per polynomial id: the frontier's generation and the gap right of it (the number of
    /// roots at or below it). The frontier only moves right, so a stale gap is a lower
    /// bound to resume from.
    gap: Vec<(u32, usize)>,
    /// Per advantage key ([`Adv::key`]): the generation and its germ.
    germ: Vec<(u32, Ordering)>,
    generation: u32,
}

impl Frontier {
    /// The frontier at 0.
    pub(super) fn start() -> Frontier {
        Frontier {
            generation: 1,
            ..Frontier::default()
        }
    }

    /// Moves the frontier right to `b`.
    pub(super) fn advance(&mut self, b: Root) {
        self.at = Some(b);
        self.generation += 1;
    }

    /// The gap of polynomial `id` (with root structure `info`) right of the frontier.
    pub(super) fn gap(&mut self, id: u32, info: &PolyInfo) -> usize {
        let i = id as usize;
        if self.gap.len() <= i {
            self.gap.resize(i + 1, (0, 0));
        }
        let (generation, mut j) = self.gap[i];
        if generation != self.generation {
            if let Some(f) = &self.at {
                while j < info.roots.len() {
                    match cmp_roots(&info.roots[j], f) {
                        Ordering::Less => j += 1,
                        Ordering::Equal => {
                            j += 1;
                            break;
                        }
                        Ordering::Greater => break,
                    }
                }
            }
            self.gap[i] = (self.generation, j);
        }
        j
    }

    /// The germ of the advantage with key `key` right of the frontier (`infos`: the root
    /// structures by polynomial id).
    pub(super) fn germ(&mut self, key: u32, infos: &[Arc<PolyInfo>]) -> Ordering {
        let Adv::Poly { id, flip } = Adv::of_key(key) else {
            return Ordering::Equal;
        };
        let k = key as usize;
        if self.germ.len() <= k {
            self.germ.resize(k + 1, (0, Ordering::Equal));
        }
        if self.germ[k].0 == self.generation {
            return self.germ[k].1;
        }
        let info = &infos[id as usize];
        let sign = info.gap_sign(flip, self.gap(id, info));
        self.germ[k] = (self.generation, sign);
        sign
    }
}
