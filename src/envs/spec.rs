//! The vocabulary of the tasks: which task ([`EnvKind`]), under which rules ([`Variant`]),
//! the two together ([`EnvSpec`]) with the sizes and limits they fix, and the seven
//! [`Action`]s.

use std::fmt;
use std::str::FromStr;

/// The five tasks.
#[derive(
    Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum EnvKind {
    /// MiniGrid-Empty-Random-6x6-v0: reach the goal from a random pose.
    Empty,
    /// MiniGrid-DoorKey-6x6-v0: pick up the key, unlock the door, reach the goal.
    DoorKey,
    /// MiniGrid-DistShift1-v0: reach the goal, avoiding lava.
    DistShift1,
    /// MiniGrid-GoToDoor-6x6-v0: go to the door named by the mission.
    GoToDoor,
    /// MiniGrid-RedBlueDoors-6x6-v0: open the red door, then the blue one.
    RedBlueDoors,
}

impl EnvKind {
    /// All five, in the paper's column order of the analysis.
    pub const ALL: [EnvKind; 5] = [
        EnvKind::Empty,
        EnvKind::DoorKey,
        EnvKind::DistShift1,
        EnvKind::GoToDoor,
        EnvKind::RedBlueDoors,
    ];

    /// The gymnasium id.
    pub fn gym_id(self) -> &'static str {
        match self {
            EnvKind::Empty => "MiniGrid-Empty-Random-6x6-v0",
            EnvKind::DoorKey => "MiniGrid-DoorKey-6x6-v0",
            EnvKind::DistShift1 => "MiniGrid-DistShift1-v0",
            EnvKind::GoToDoor => "MiniGrid-GoToDoor-6x6-v0",
            EnvKind::RedBlueDoors => "MiniGrid-RedBlueDoors-6x6-v0",
        }
    }
    /// The short name accepted on the command line.
    pub fn short_name(self) -> &'static str {
        match self {
            EnvKind::Empty => "empty",
            EnvKind::DoorKey => "doorkey",
            EnvKind::DistShift1 => "distshift1",
            EnvKind::GoToDoor => "gotodoor",
            EnvKind::RedBlueDoors => "redbluedoors",
        }
    }
    /// Width and height of the grid object.
    #[inline]
    pub fn grid_size(self, v: Variant) -> (usize, usize) {
        match (self, v) {
            (EnvKind::DistShift1, Variant::Reference) => (9, 7),
            (EnvKind::DistShift1, Variant::Paper) => (7, 7),
            (EnvKind::RedBlueDoors, _) => (12, 6),
            _ => (6, 6),
        }
    }
    /// The episode's step limit.
    #[inline]
    pub fn max_steps(self, v: Variant) -> u32 {
        let (w, h) = self.grid_size(v);
        let area = (w * h) as u32;
        match (self, v) {
            (EnvKind::Empty, _) => 4 * area,
            (EnvKind::DoorKey, _) => 10 * area,
            (EnvKind::DistShift1, _) => 4 * area,
            (EnvKind::GoToDoor, Variant::Reference) => 4 * area,
            // gym-minigrid 2020 used 5 * size^2 (docs/minigrid.md §9).
            (EnvKind::GoToDoor, Variant::Paper) => 5 * area,
            // 20 * size^2 with size = 6 (the grid is 2 * size wide).
            (EnvKind::RedBlueDoors, _) => 20 * 36,
        }
    }
    /// Whether occlusion is off (`see_through_walls`).
    #[inline]
    pub fn see_through_walls(self) -> bool {
        !matches!(self, EnvKind::DoorKey | EnvKind::RedBlueDoors)
    }
}

impl fmt::Display for EnvKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.short_name())
    }
}

impl FromStr for EnvKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        EnvKind::ALL
            .into_iter()
            .find(|k| k.short_name().eq_ignore_ascii_case(s) || k.gym_id() == s)
            .ok_or_else(|| {
                format!(
                    "unknown env '{s}': use one of empty, doorkey, distshift1, gotodoor, redbluedoors \
                     (or their gymnasium ids, e.g. MiniGrid-DoorKey-6x6-v0)"
                )
            })
    }
}

/// Which rules a task follows.
#[derive(
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Debug,
    Default,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// The paper authors' fork (`docs/protocol.md` §1): `done` is a no-op except in GoToDoor;
    /// GoToDoor has a fixed room, locked doors, a red target and `done` ending next to any
    /// door; DistShift1 is 7x7.
    #[default]
    #[value(help = "The paper authors' fork (docs/protocol.md §1)")]
    Paper,
    /// minigrid 3.2.0 exactly.
    Reference,
}

impl Variant {
    /// The lowercase name.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Paper => "paper",
            Variant::Reference => "reference",
        }
    }
}

impl FromStr for Variant {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(Variant::Paper),
            "reference" => Ok(Variant::Reference),
            _ => Err(format!("unknown variant '{s}': use paper or reference")),
        }
    }
}

/// A task together with the rules it follows.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct EnvSpec {
    /// The task.
    pub kind: EnvKind,
    /// Its rules.
    pub variant: Variant,
}

impl EnvSpec {
    /// A task with the given rules.
    pub fn new(kind: EnvKind, variant: Variant) -> EnvSpec {
        EnvSpec { kind, variant }
    }
    /// The episode's step limit.
    #[inline]
    pub fn max_steps(self) -> u32 {
        self.kind.max_steps(self.variant)
    }
    /// Width and height of the grid.
    #[inline]
    pub fn grid_size(self) -> (usize, usize) {
        self.kind.grid_size(self.variant)
    }

    /// `f(self)` with `self` a constant: one copy of `f` per spec, so that a loop in `f`
    /// that passes its spec to [`crate::envs::Env::step_as`] and
    /// [`crate::envs::Env::obs_image_as`] dispatches once instead of once a step. Give `f`
    /// `#[inline(always)]`, or the copies are one call that takes the spec as a value.
    #[inline(always)]
    pub fn specialise<R>(self, f: impl FnOnce(EnvSpec) -> R) -> R {
        use EnvKind as K;
        use Variant as V;
        let with = |kind, variant| EnvSpec { kind, variant };
        match (self.kind, self.variant) {
            (K::Empty, V::Paper) => f(with(K::Empty, V::Paper)),
            (K::Empty, V::Reference) => f(with(K::Empty, V::Reference)),
            (K::DoorKey, V::Paper) => f(with(K::DoorKey, V::Paper)),
            (K::DoorKey, V::Reference) => f(with(K::DoorKey, V::Reference)),
            (K::DistShift1, V::Paper) => f(with(K::DistShift1, V::Paper)),
            (K::DistShift1, V::Reference) => f(with(K::DistShift1, V::Reference)),
            (K::GoToDoor, V::Paper) => f(with(K::GoToDoor, V::Paper)),
            (K::GoToDoor, V::Reference) => f(with(K::GoToDoor, V::Reference)),
            (K::RedBlueDoors, V::Paper) => f(with(K::RedBlueDoors, V::Paper)),
            (K::RedBlueDoors, V::Reference) => f(with(K::RedBlueDoors, V::Reference)),
        }
    }
}

/// The 7 actions.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
#[repr(u8)]
pub enum Action {
    /// Turn counter-clockwise.
    Left = 0,
    /// Turn clockwise.
    Right = 1,
    /// Move forward.
    Forward = 2,
    /// Pick up the object in front.
    Pickup = 3,
    /// Drop the carried object in front.
    Drop = 4,
    /// Toggle (open, close, unlock) the object in front.
    Toggle = 5,
    /// Declare the task done.
    Done = 6,
}

impl Action {
    /// All seven, by index.
    pub const ALL: [Action; 7] = [
        Action::Left,
        Action::Right,
        Action::Forward,
        Action::Pickup,
        Action::Drop,
        Action::Toggle,
        Action::Done,
    ];
    /// Number of actions.
    pub const COUNT: usize = 7;
    /// The action with index `i` (0..7).
    pub fn from_index(i: u8) -> Option<Action> {
        Action::ALL.get(i as usize).copied()
    }
    /// The reference's name.
    pub fn name(self) -> &'static str {
        [
            "left", "right", "forward", "pickup", "drop", "toggle", "done",
        ][self as usize]
    }
}
