//! A stochastic file's rows (placeholder).
use super::FileMdp;
use crate::error::{Error, Result};
use crate::verify::{Options, Row};

/// The rows of a stochastic file.
///
/// # Errors
/// Not yet.
pub fn rows(_opts: &Options, _m: &FileMdp, _progress: &(impl Fn(&str) + Sync)) -> Result<Vec<Row>> {
    Err(Error::Usage("stochastic files: not yet".into()))
}
