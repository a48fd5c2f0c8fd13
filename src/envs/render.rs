//! The reference's ASCII rendering (`MiniGridEnv.__str__`), to look at a layout.

pub mod command;

use super::grid::{color, door, obj};
use super::EnvState;

/// What `rewardbias render` prints: the layout after `reset(seed)` as [`ascii`], then the
/// mission.
pub fn after_reset(spec: super::EnvSpec, seed: u64) -> String {
    let mut env = super::Env::new(spec);
    env.reset(Some(seed));
    format!("{}\nmission: {}\n", ascii(&env.state), env.mission())
}

/// Two characters a cell; the agent as `>>`, `VV`, `<<` or `^^`; rows separated by newlines.
pub fn ascii(s: &EnvState) -> String {
    let g = &s.grid;
    let mut out = String::new();
    for y in 0..g.height {
        for x in 0..g.width {
            if (x as u8, y as u8) == s.agent_pos {
                let a = [">>", "VV", "<<", "^^"][s.agent_dir as usize];
                out.push_str(a);
                continue;
            }
            let c = g.get(x, y);
            let col = color::NAMES[c.color as usize][..1].to_ascii_uppercase();
            let tile = match c.kind {
                obj::EMPTY => "  ".to_string(),
                obj::DOOR => match c.state {
                    door::OPEN => "__".to_string(),
                    door::LOCKED => format!("L{col}"),
                    _ => format!("D{col}"),
                },
                k => {
                    let letter = match k {
                        obj::WALL => "W",
                        obj::FLOOR => "F",
                        obj::KEY => "K",
                        obj::BALL => "A",
                        obj::BOX => "B",
                        obj::GOAL => "G",
                        obj::LAVA => "V",
                        _ => "?",
                    };
                    format!("{letter}{col}")
                }
            };
            out.push_str(&tile);
        }
        if y + 1 < g.height {
            out.push('\n');
        }
    }
    out
}
