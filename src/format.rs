//! `--format table|csv|json`: the output format of the commands that print a table for a
//! person, CSV or JSON and nothing else (clap; the values carry no help of their own, so
//! `--help` lists them as `[possible values: table, csv, json]`).

use clap::builder::PossibleValue;

/// Output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Aligned columns for a terminal.
    Table,
    /// CSV with a header.
    Csv,
    /// JSON.
    Json,
}

// By hand rather than derived: a derived `ValueEnum` turns the doc comments above into each
// value's help, which would change the `--help` of every command using it.
impl clap::ValueEnum for Format {
    fn value_variants<'a>() -> &'a [Self] {
        &[Format::Table, Format::Csv, Format::Json]
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(match self {
            Format::Table => "table",
            Format::Csv => "csv",
            Format::Json => "json",
        }))
    }
}
