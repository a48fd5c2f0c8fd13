//! One module per export format (hyperfine's `src/export/`): [`csv`] for the per-run files and
//! the summary, [`markdown`] for RESULTS.md; the SVG plots are in [`super::plots`].

pub mod csv;
pub mod markdown;
