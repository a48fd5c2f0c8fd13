//! Every reachable state-action pair of a task, as the real env shows it, with stable ids.
//!
//! A user's discriminator sees real observations, with real colours. The builder merges
//! layouts that differ only by a renaming of colours into one component (their dynamics are
//! identical), but their observations differ, and so may a learned `D`. So the pairs here are
//! **un-merged**: every raw initial layout of `reset` ([`reachable::RawLayout`]) contributes the
//! states reachable from its own initial poses, recoloured with its own colours
//! ([`reachable::real_colors`]), and identical real states (from any layouts) are one state.
//!
//! **Ids.** State ids are assigned in order of first discovery: raw layouts in order of first
//! appearance in the support enumeration, within each its component's states in breadth-first
//! order from the layout's initial poses. Pair `id = state * 7 + action`. The enumeration
//! is deterministic, so ids are stable for a given env, variant and crate version.
//!
//! **From pairs back to the solver.** Each raw layout keeps the map from its component's
//! state ids to global state ids ([`LayoutStates::global`]), so a per-pair reward table
//! gives each layout its own rewards on its component's transitions. With the oracle `D`
//! (colour-blind, a function of the state's shortest paths) all layouts of a component get
//! the same rewards, which is why the merged analysis of `verify` is exact for it.
//!
//! # Complexity
//! O(Σ_layouts |reachable states| · (|A| + g)) time for a state hash of cost g, O(|S| · |A|)
//! space for |S| real states.

use std::collections::{HashMap, VecDeque};
use std::hash::{BuildHasherDefault, Hash, Hasher};
use std::io::{self, Write};
use std::path::Path;

use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};
use rayon::prelude::*;

use super::builder;
use super::reachable::{self, RawLayout};
use super::{TaskMdp, Transition};
use crate::envs::{obs, Action, EnvSpec, EnvState};
use crate::error::{Error, Result};

/// How [`Pairs::write_to`] writes the pairs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairsFormat {
    /// [`Pairs::write_jsonl`].
    Jsonl,
    /// [`Pairs::write_npz`].
    Npz,
}

/// How a step ends the episode, if it does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum End {
    /// The env pays its reward.
    Success,
    /// The episode ends without it.
    Failure,
}

impl End {
    /// `success` or `failure`.
    pub fn name(self) -> &'static str {
        match self {
            End::Success => "success",
            End::Failure => "failure",
        }
    }
}

/// The real states of one raw initial layout, as a view of its component.
#[derive(Clone, Debug)]
pub struct LayoutStates {
    /// Index of the component in [`Pairs::mdp`].
    pub component: usize,
    /// Component state id -> global state id (`u32::MAX`: not reachable from this layout's
    /// initial poses).
    pub global: Vec<u32>,
    /// The layout's initial states, as component state ids, with their exact probability
    /// under `reset` (summing to 1 over all layouts).
    pub initial: Vec<(u32, BigRational)>,
}

/// Every reachable state-action pair of a task, un-merged (see the module docs).
#[derive(Clone, Debug)]
pub struct Pairs {
    /// The merged components the solver works on.
    pub mdp: TaskMdp,
    /// Real states by global id, `step_count` 0.
    pub states: Vec<EnvState>,
    /// Exact probability of each state under `reset` (0 for non-initial states).
    pub initial_p: Vec<BigRational>,
    /// `next[id]` for pair `id = state * 7 + action`; [`Transition::State`] holds a global id.
    pub next: Vec<Transition>,
    /// Bitmask of the actions on a shortest path to success, per state (0: unreachable).
    pub shortest: Vec<u8>,
    /// The raw layouts, in order of first appearance in the support enumeration.
    pub layouts: Vec<LayoutStates>,
}

impl Pairs {
    /// Enumerates the pairs of `spec` (see the module docs for the id scheme).
    pub fn build(spec: EnvSpec) -> Pairs {
        let (mdp, raws) = builder::build_with_layouts(spec);
        // Each layout's states in breadth-first order, recoloured and hashed, in parallel:
        // that is the enumeration's work; numbering them in layout order after is one hash
        // lookup a state (GoToDoor: 3,840 layouts, 245,760 states).
        let found: Vec<(Vec<(u32, BigRational)>, Vec<(u32, EnvState, u64)>)> = raws
            .par_iter()
            .map(|raw| {
                let comp = &mdp.components[raw.component];
                let initial = initial_ids(&mdp, raw);
                let mut seen = vec![false; comp.len()];
                let mut queue: VecDeque<u32> = VecDeque::new();
                for &(l, _) in &initial {
                    seen[l as usize] = true;
                    queue.push_back(l);
                }
                let mut real = Vec::new();
                while let Some(l) = queue.pop_front() {
                    let mut s = comp.states[l as usize].clone();
                    reachable::real_colors(&mut s, &raw.colors, raw.target_color);
                    let h = state_hash(&s);
                    real.push((l, s, h));
                    for a in 0..Action::COUNT {
                        if let Transition::State(t) = comp.next(l as usize, a) {
                            if !seen[t as usize] {
                                seen[t as usize] = true;
                                queue.push_back(t);
                            }
                        }
                    }
                }
                (initial, real)
            })
            .collect();
        let mut index = StateIndex::default();
        let mut states: Vec<EnvState> = Vec::new();
        // Which (layout, component state) first produced each global state.
        let mut origin: Vec<(u32, u32)> = Vec::new();
        let mut layouts = Vec::with_capacity(raws.len());
        for (li, ((initial, real), raw)) in found.into_iter().zip(&raws).enumerate() {
            let mut global = vec![u32::MAX; mdp.components[raw.component].len()];
            for (l, s, h) in real {
                let g = match index.find(&states, &s, h) {
                    Some(g) => g,
                    None => {
                        let g = states.len() as u32;
                        index.insert(&s, h, g);
                        states.push(s);
                        origin.push((li as u32, l));
                        g
                    }
                };
                global[l as usize] = g;
            }
            layouts.push(LayoutStates {
                component: raw.component,
                global,
                initial,
            });
        }
        let n = states.len();
        let mut next = Vec::with_capacity(n * Action::COUNT);
        let mut shortest = Vec::with_capacity(n);
        for &(li, l) in &origin {
            let lay = &layouts[li as usize];
            let comp = &mdp.components[lay.component];
            for a in 0..Action::COUNT {
                next.push(match comp.next(l as usize, a) {
                    Transition::State(t) => Transition::State(lay.global[t as usize]),
                    t => t,
                });
            }
            shortest.push(comp.shortest[l as usize]);
        }
        let mut initial_p = vec![BigRational::zero(); n];
        for lay in &layouts {
            for (l, p) in &lay.initial {
                let q = &mut initial_p[lay.global[*l as usize] as usize];
                // Most states start in one layout only: skip the gcd of adding to zero.
                if q.is_zero() {
                    *q = p.clone();
                } else {
                    *q += p;
                }
            }
        }
        Pairs {
            mdp,
            states,
            initial_p,
            next,
            shortest,
            layouts,
        }
    }

    /// The task.
    pub fn spec(&self) -> EnvSpec {
        self.mdp.spec
    }

    /// Number of real states.
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    /// Number of pairs (`n_states * 7`).
    pub fn n_pairs(&self) -> usize {
        self.next.len()
    }

    /// The id of pair `(state, action)`.
    #[inline]
    pub fn pair_id(state: u32, action: usize) -> usize {
        state as usize * Action::COUNT + action
    }

    /// The pair's successor state id, or `None` when the step ends the episode.
    #[inline]
    pub fn next_state(&self, id: usize) -> Option<u32> {
        match self.next[id] {
            Transition::State(t) => Some(t),
            _ => None,
        }
    }

    /// How the pair's step ends the episode, if it does.
    #[inline]
    pub fn end(&self, id: usize) -> Option<End> {
        match self.next[id] {
            Transition::State(_) => None,
            Transition::Success => Some(End::Success),
            Transition::Failure => Some(End::Failure),
        }
    }

    /// The expert action of the oracle discriminator in `state`: the lowest-index action on a
    /// shortest path to success (as `verify --expert first`), if success is reachable.
    pub fn first_expert(&self, state: u32) -> Option<usize> {
        let m = self.shortest[state as usize];
        (m != 0).then(|| m.trailing_zeros() as usize)
    }

    /// The egocentric 7x7x3 image of `state` (byte `(vx * 7 + vy) * 3 + c`).
    pub fn image(&self, state: u32) -> [u8; obs::OBS_LEN] {
        let mut out = [0u8; obs::OBS_LEN];
        obs::egocentric(
            &self.states[state as usize],
            self.spec().kind.see_through_walls(),
            &mut out,
        );
        out
    }

    /// Writes one JSON object a line per pair, in id order:
    /// `{"id", "state", "action", "next", "end", "initial_p", "obs": {"image", "direction",
    /// "mission", "full_image"}}` (see `docs/pairs.md`).
    ///
    /// # Errors
    /// Only the writer's.
    pub fn write_jsonl<W: Write>(&self, mut out: W) -> io::Result<()> {
        let kind = self.spec().kind;
        let (w, h) = self.spec().grid_size();
        let mut line = Vec::with_capacity(4096);
        let mut obs_json = Vec::with_capacity(4096);
        for (s, st) in self.states.iter().enumerate() {
            obs_json.clear();
            obs_json.extend_from_slice(b"{\"image\":");
            nested_bytes(&mut obs_json, &self.image(s as u32), obs::VIEW, obs::VIEW);
            write!(obs_json, ",\"direction\":{},\"mission\":", st.agent_dir)?;
            serde_json::to_writer(&mut obs_json, &st.mission(kind))?;
            obs_json.extend_from_slice(b",\"full_image\":");
            nested_bytes(&mut obs_json, &obs::full_grid(st), w, h);
            obs_json.push(b'}');
            let p = crate::rational::format(&self.initial_p[s]);
            for a in 0..Action::COUNT {
                let id = Self::pair_id(s as u32, a);
                line.clear();
                write!(line, "{{\"id\":{id},\"state\":{s},\"action\":{a},\"next\":")?;
                match self.next_state(id) {
                    Some(t) => write!(line, "{t}")?,
                    None => line.extend_from_slice(b"null"),
                }
                match self.end(id) {
                    Some(e) => write!(line, ",\"end\":\"{}\"", e.name())?,
                    None => line.extend_from_slice(b",\"end\":null"),
                }
                write!(line, ",\"initial_p\":\"{p}\",\"obs\":")?;
                line.extend_from_slice(&obs_json);
                line.extend_from_slice(b"}\n");
                out.write_all(&line)?;
            }
        }
        out.flush()
    }

    /// Every state's observations in state-id order, flattened: the egocentric image
    /// (`OBS_LEN` bytes a state), the fully observed grid (`w * h * 3` bytes a state), and the
    /// mission as an index into `missions` (in order of first appearance). The npz writer and
    /// the Python package's arrays both read these.
    pub fn state_observations(&self) -> StateObservations {
        let n = self.n_states();
        let kind = self.spec().kind;
        let (w, h) = self.spec().grid_size();
        let mut out = StateObservations {
            image: Vec::with_capacity(n * obs::OBS_LEN),
            full_image: Vec::with_capacity(n * w * h * 3),
            missions: Vec::new(),
            mission_id: Vec::with_capacity(n),
        };
        for (s, st) in self.states.iter().enumerate() {
            out.image.extend_from_slice(&self.image(s as u32));
            out.full_image.extend_from_slice(&obs::full_grid(st));
            let m = st.mission(kind);
            let k = match out.missions.iter().position(|x| *x == m) {
                Some(k) => k,
                None => {
                    out.missions.push(m);
                    out.missions.len() - 1
                }
            };
            out.mission_id.push(k as u8);
        }
        out
    }

    /// Writes the pairs in `format` atomically to `output`, or to standard output without one.
    ///
    /// # Errors
    /// A write that fails, or a probability [`Pairs::write_npz`] cannot store, naming `output`.
    pub fn write_to(&self, format: PairsFormat, output: Option<&Path>) -> Result<()> {
        let mut buf = io::Cursor::new(Vec::new());
        match format {
            PairsFormat::Jsonl => self.write_jsonl(&mut buf),
            PairsFormat::Npz => self.write_npz(&mut buf),
        }
        .map_err(|e| Error::io(output.map_or("<stdout>".into(), Path::to_path_buf), e))?;
        crate::fsutil::write_or_print(output, buf.get_ref())
    }

    /// Writes the pairs as a numpy `.npz` archive (uncompressed, as `numpy.savez`); the arrays
    /// are listed in `docs/pairs.md`: per pair `state`, `action`, `next` (-1: the episode
    /// ends), `end` (0 none, 1 success, 2 failure); per state `image` (S, 7, 7, 3),
    /// `direction`, `mission_id`, `full_image` (S, W, H, 3), `initial_p` (float64),
    /// `initial_p_num` / `initial_p_den` (exact, uint64); and `missions`, the mission strings
    /// as UTF-8 joined by `\n`.
    ///
    /// # Errors
    /// The writer's, or an initial probability whose numerator or denominator exceeds u64.
    pub fn write_npz<W: Write + io::Seek>(&self, out: W) -> io::Result<()> {
        use ndarray::{Array1, Array4};
        let n = self.n_states();
        let na = Action::COUNT;
        let (w, h) = self.spec().grid_size();
        let state: Array1<u32> = (0..n * na).map(|k| (k / na) as u32).collect();
        let action: Array1<u8> = (0..n * na).map(|k| (k % na) as u8).collect();
        let next: Array1<i64> = (0..n * na)
            .map(|k| self.next_state(k).map_or(-1, i64::from))
            .collect();
        let end: Array1<u8> = (0..n * na)
            .map(|k| match self.end(k) {
                None => 0,
                Some(End::Success) => 1,
                Some(End::Failure) => 2,
            })
            .collect();
        let StateObservations {
            image,
            full_image: full,
            missions,
            mission_id,
        } = self.state_observations();
        let bad = |what: &str| io::Error::other(format!("{what} does not fit the npz layout"));
        let image = Array4::from_shape_vec((n, obs::VIEW, obs::VIEW, 3), image)
            .map_err(|_| bad("image"))?;
        let full = Array4::from_shape_vec((n, w, h, 3), full).map_err(|_| bad("full_image"))?;
        let direction: Array1<u8> = self.states.iter().map(|s| s.agent_dir).collect();
        let p_f64: Array1<f64> = self
            .initial_p
            .iter()
            .map(|p| p.to_f64().unwrap_or(f64::NAN))
            .collect();
        let num: Option<Vec<u64>> = self.initial_p.iter().map(|p| p.numer().to_u64()).collect();
        let den: Option<Vec<u64>> = self.initial_p.iter().map(|p| p.denom().to_u64()).collect();
        let (num, den) = match (num, den) {
            (Some(a), Some(b)) => (Array1::from(a), Array1::from(b)),
            _ => {
                return Err(bad(
                    "an initial probability (numerator or denominator above 2^64)",
                ))
            }
        };
        let missions: Array1<u8> = missions.join("\n").into_bytes().into_iter().collect();
        let mission_id = Array1::from(mission_id);
        let mut z = ndarray_npy::NpzWriter::new(out);
        let e = |e: ndarray_npy::WriteNpzError| io::Error::other(e.to_string());
        z.add_array("state", &state).map_err(e)?;
        z.add_array("action", &action).map_err(e)?;
        z.add_array("next", &next).map_err(e)?;
        z.add_array("end", &end).map_err(e)?;
        z.add_array("image", &image).map_err(e)?;
        z.add_array("direction", &direction).map_err(e)?;
        z.add_array("mission_id", &mission_id).map_err(e)?;
        z.add_array("missions", &missions).map_err(e)?;
        z.add_array("full_image", &full).map_err(e)?;
        z.add_array("initial_p", &p_f64).map_err(e)?;
        z.add_array("initial_p_num", &num).map_err(e)?;
        z.add_array("initial_p_den", &den).map_err(e)?;
        let mut inner = z.finish().map_err(e)?;
        inner.flush()
    }
}

/// Global state ids by a 64-bit hash of the state, the states themselves kept once (in
/// `Pairs::states`); the rare hash collision falls back to a map keyed by the state.
///
/// Why not `HashMap<EnvState, u32>`: SipHash over the grid's cells one byte at a time and a
/// second copy of every state cost most of the enumeration of GoToDoor's 245,760 states.
#[derive(Default)]
struct StateIndex {
    by_hash: FibMap<u64, u32>,
    collided: HashMap<EnvState, u32>,
}

impl StateIndex {
    fn find(&self, states: &[EnvState], s: &EnvState, h: u64) -> Option<u32> {
        match self.by_hash.get(&h) {
            Some(&g) if states[g as usize] == *s => Some(g),
            Some(_) => self.collided.get(s).copied(),
            None => None,
        }
    }

    fn insert(&mut self, s: &EnvState, h: u64, g: u32) {
        match self.by_hash.entry(h) {
            std::collections::hash_map::Entry::Occupied(_) => {
                self.collided.insert(s.clone(), g);
            }
            std::collections::hash_map::Entry::Vacant(v) => {
                v.insert(g);
            }
        }
    }
}

/// A 64-bit hash of everything that identifies a state (multiply-rotate per byte, then a
/// final avalanche); collisions are handled by [`StateIndex`], so quality only affects speed.
fn state_hash(s: &EnvState) -> u64 {
    let mut h = Mix(0x243f_6a88_85a3_08d3);
    s.hash(&mut h);
    h.finish()
}

struct Mix(u64);

impl Hasher for Mix {
    fn finish(&self) -> u64 {
        let mut x = self.0;
        x ^= x >> 33;
        x = x.wrapping_mul(0xff51_afd7_ed55_8ccd);
        x ^= x >> 33;
        x
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(7) ^ b as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        }
    }
}

/// A hasher for integer keys (state hashes, value indices, f64 bits): Fibonacci hashing, one
/// multiply, so the high bits the table uses depend on every key bit. SipHash would dominate
/// the loops that intern millions of keys; the keys are not attacker-controlled.
#[derive(Default)]
pub(crate) struct FibHasher(u64);

impl Hasher for FibHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(self.0 ^ b as u64);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0 ^ x).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }
    fn write_u32(&mut self, x: u32) {
        self.write_u64(x as u64)
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64)
    }
}

/// A `HashMap` with [`FibHasher`].
pub(crate) type FibMap<K, V> = HashMap<K, V, BuildHasherDefault<FibHasher>>;

/// The layout's initial poses as component state ids.
fn initial_ids(mdp: &TaskMdp, raw: &RawLayout) -> Vec<(u32, BigRational)> {
    let comp = &mdp.components[raw.component];
    let by_pose: HashMap<((u8, u8), u8), u32> = comp
        .initial
        .iter()
        .map(|&(id, _)| {
            let s = &comp.states[id as usize];
            ((s.agent_pos, s.agent_dir), id)
        })
        .collect();
    raw.poses
        .iter()
        .map(|(pose, p)| (by_pose[pose], p.clone()))
        .collect()
}

/// `bytes` (C order, shape `(d0, d1, 3)`) as nested JSON lists, written without allocation.
fn nested_bytes(out: &mut Vec<u8>, bytes: &[u8], d0: usize, d1: usize) {
    out.push(b'[');
    for i in 0..d0 {
        if i > 0 {
            out.push(b',');
        }
        out.push(b'[');
        for j in 0..d1 {
            if j > 0 {
                out.push(b',');
            }
            out.push(b'[');
            for c in 0..3 {
                if c > 0 {
                    out.push(b',');
                }
                let v = bytes[(i * d1 + j) * 3 + c];
                if v >= 100 {
                    out.push(b'0' + v / 100);
                }
                if v >= 10 {
                    out.push(b'0' + v / 10 % 10);
                }
                out.push(b'0' + v % 10);
            }
            out.push(b']');
        }
        out.push(b']');
    }
    out.push(b']');
}

/// Every state's observations, flattened in state-id order ([`Pairs::state_observations`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StateObservations {
    /// The egocentric 7x7x3 images, `OBS_LEN` bytes a state.
    pub image: Vec<u8>,
    /// The fully observed grids (`FullyObsWrapper`), `w * h * 3` bytes a state.
    pub full_image: Vec<u8>,
    /// The distinct missions, in order of first appearance.
    pub missions: Vec<String>,
    /// Each state's mission, an index into `missions`.
    pub mission_id: Vec<u8>,
}
