//! The helpers every table of the report shares: a row's label and a row x env table's
//! header. Its own file so that the sections import it and not each other.

use std::fmt::Write as _;

use super::super::scenario::Row;
use super::model::env_title;
use crate::envs::EnvKind;

/// A reward row as the tables label it (`*not in the paper*` for the rows the paper lacks).
pub(super) fn row_label(row: Row) -> String {
    match row.reward() {
        Some(crate::rewards::RewardFn::Dac) => format!("`{}` (the paper's DAC)", row.label()),
        Some(crate::rewards::RewardFn::DacLogit) => {
            format!("`{}` (published DAC, *not in the paper*)", row.label())
        }
        Some(r) if !crate::rewards::RewardFn::paper_rows().contains(&r) => {
            format!("`{}` (*not in the paper*)", row.label())
        }
        Some(_) => format!("`{}`", row.label()),
        None => format!("{} (*not in the paper*)", row.label()),
    }
}

/// The header of a row x env table.
pub(super) fn header(out: &mut String, cols: &[EnvKind]) {
    out.push_str("| reward |");
    for &c in cols {
        let _ = write!(out, " {} |", env_title(c));
    }
    out.push_str("\n|---|");
    for _ in cols {
        out.push_str("---|");
    }
    out.push('\n');
}
