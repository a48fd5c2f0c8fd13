//! A user's own finite MDP: the file format of docs/mdp-format.md, read, checked and written.
//!
//! - [`read`]: the reader (JSON; npz through [`npz`]) and its validator (every bad input is one line naming the
//!   file, the field, the state and the fix).
//! - [`write`]: the writer, of a [`FileMdp`] or of one of the five tasks (the merged MDP
//!   `verify` solves, so that re-importing it gives `verify`'s results byte for byte).
//! - [`det`]: a deterministic file as the solver inputs of `verify` (one [`crate::solve::DetMdp`]
//!   per independent component), with its expert.
//! - [`stoch`]: a stochastic file's rows, solved exactly by [`crate::solve::stochastic`].
//! - [`rows`]: `verify --mdp FILE`: the rows of a file, in the report `verify` prints.

pub mod command;
pub mod det;
pub mod npz;
pub mod read;
pub mod rows;
pub mod stoch;
pub mod stoch_equilibrium;
pub mod stoch_gamma;
pub mod write;

use num_rational::BigRational;

/// The format tag every file starts with (its version is the number after the slash).
pub const FORMAT: &str = "rewardbias-mdp/1";

/// The largest file [`read`] accepts (bytes): 1 GiB, about 10^8 deterministic pairs.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// The most actions a state may have (action sets are `u8` bitmasks in the solver).
pub const MAX_ACTIONS: usize = 8;

/// Where one outcome of a step leads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Target {
    /// A state, by index.
    State(u32),
    /// The episode ends with the env's success.
    Success,
    /// The episode ends without it.
    Failure,
}

/// One state-action pair's transition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Step {
    /// One successor, with probability 1.
    Det(Target),
    /// `outcomes[start..start + len]` of the file, each with its exact probability.
    Stoch {
        /// First outcome.
        start: u32,
        /// How many.
        len: u32,
    },
}

/// The expert, as the file gives it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Expert {
    /// None given: the env-optimal actions (shortest paths to success in a deterministic
    /// MDP, the optimal policy of the success reward in a stochastic one).
    Default,
    /// One set of equally good actions per state (bitmask; 0 = no expert action there).
    Policy(Vec<u8>),
    /// Demonstrated state-action pairs: the occupancy support.
    Demonstrations(Vec<(u32, u8)>),
}

/// A finite MDP read from a file (or built in memory), checked.
#[derive(Clone, Debug)]
pub struct FileMdp {
    /// The `name` field, or the file's stem: the `env` of the rows.
    pub name: String,
    /// Action names by index (empty: `0`, `1`, ...).
    pub action_names: Vec<String>,
    /// State `s`'s pairs are `pairs[start[s]..start[s + 1]]`, one per action.
    pub start: Vec<u32>,
    /// Every pair's transition.
    pub pairs: Vec<Step>,
    /// The outcomes of the stochastic pairs.
    pub outcomes: Vec<(Target, BigRational)>,
    /// The exact initial distribution, in file order.
    pub initial: Vec<(u32, BigRational)>,
    /// The expert.
    pub expert: Expert,
    /// What a witness shows of a state (default: its index).
    pub labels: Option<Vec<Box<serde_json::value::RawValue>>>,
    /// Observations per state (kept and written back, not used by the exact analysis).
    pub observations: Option<Vec<Box<serde_json::value::RawValue>>>,
    /// Distinct initial states of the env's `reset` before any merging (default:
    /// `initial.len()`).
    pub initial_states: Option<usize>,
    /// Sizes of consecutive blocks of states with no transition between blocks (default:
    /// the weakly connected components).
    pub components: Option<Vec<usize>>,
    /// The episode length of `--horizon episode`.
    pub max_steps: Option<u32>,
}

impl FileMdp {
    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.start.len() - 1
    }

    /// Number of actions of state `s`.
    pub fn n_actions(&self, s: usize) -> usize {
        (self.start[s + 1] - self.start[s]) as usize
    }

    /// The largest number of actions of any state.
    pub fn max_actions(&self) -> usize {
        (0..self.n_states())
            .map(|s| self.n_actions(s))
            .max()
            .unwrap_or(0)
    }

    /// The transition of action `a` in state `s`.
    pub fn step(&self, s: usize, a: usize) -> &Step {
        &self.pairs[self.start[s] as usize + a]
    }

    /// The outcomes of a step with their probabilities (a deterministic step: one of
    /// probability 1, `one`).
    pub fn outcomes_of<'a>(
        &'a self,
        step: &'a Step,
        one: &'a BigRational,
    ) -> Box<dyn Iterator<Item = (Target, &'a BigRational)> + 'a> {
        match step {
            Step::Det(t) => Box::new(std::iter::once((*t, one))),
            Step::Stoch { start, len } => Box::new(
                self.outcomes[*start as usize..(*start + *len) as usize]
                    .iter()
                    .map(|(t, p)| (*t, p)),
            ),
        }
    }

    /// Whether every step has one successor.
    pub fn is_deterministic(&self) -> bool {
        self.pairs.iter().all(|p| matches!(p, Step::Det(_)))
    }

    /// Action `a`'s name.
    pub fn action_name(&self, a: usize) -> String {
        self.action_names
            .get(a)
            .cloned()
            .unwrap_or_else(|| a.to_string())
    }

    /// State `s` as a witness shows it.
    pub fn label(&self, s: usize) -> serde_json::Value {
        match &self.labels {
            Some(l) => serde_json::from_str(l[s].get()).expect("a label is valid JSON"),
            None => serde_json::Value::from(s),
        }
    }

    /// Number of state-action pairs.
    pub fn n_pairs(&self) -> usize {
        self.pairs.len()
    }
}
