//! MiniGrid in Rust: the grid, its objects, and the five tasks of the paper, with the exact
//! semantics of the reference Python package (minigrid 3.2.0) and the paper's own variants.
//!
//! How the pieces fit:
//! - `spec`: the vocabulary, [`EnvKind`] (the five tasks), [`Variant`] (their rules),
//!   [`EnvSpec`] (the two together) and [`Action`].
//! - [`grid`]: [`Cell`] (a cell *is* its `(type, color, state)` encoding) and [`Grid`].
//! - [`EnvState`] (`state`): everything that changes during an episode (grid, agent pose, carried
//!   object, step count) plus the task's fixed facts (target door, red and blue doors).
//!   It is plain data: `step` is a pure function of it, which is what the exact MDP builder
//!   enumerates.
//! - [`Env`] (`env`): an [`EnvSpec`] (task + [`Variant`]) with its state and the reference RNG;
//!   `reset(seed)` is bit-exact with `gymnasium.make(id).reset(seed=seed)`.
//! - [`layout`]: each task's `_gen_grid`, written once over a [`layout::Draw`] trait that is
//!   implemented both by the numpy sampler ([`rng::NumpyRng`]) and by the exact support
//!   enumerator ([`initial_states`]).
//! - [`obs`]: the egocentric 7x7x3 observation with the reference's occlusion sweep, and the
//!   full-grid encoding.

pub mod args;
pub mod grid;
pub mod initial_states;
pub mod layout;
pub mod obs;
pub mod pixels;
pub mod render;
pub mod rng;

mod env;
mod spec;
mod state;

pub use env::Env;
pub use grid::{Cell, Grid};
pub use spec::{Action, EnvKind, EnvSpec, Variant};
pub use state::{adjacent, EnvState, StepOutcome};

/// A grid position `(x, y)`: x is the column, y the row (growing downwards).
pub type Pos = (u8, u8);
