//! CSV: writing the row types of [`super::super::run_files`] and reading CSVs back by column name.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::gail::UpdateStats;

/// The only machine-dependent column of the learning curve; it goes to `timing.csv`.
const MACHINE_COLUMNS: [&str; 1] = ["fps"];

/// Rows as CSV text with a header (floats in shortest round-trip form, `None` as empty).
pub fn rows<T: Serialize>(rows: &[T]) -> String {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).expect("flat rows serialise");
    }
    String::from_utf8(w.into_inner().expect("in-memory writer")).expect("CSV is UTF-8")
}

/// The learning curve: every [`UpdateStats`] column except the machine-dependent `fps`, so
/// that `curve.csv` is a deterministic function of scenario and seed.
///
/// The columns are whatever `UpdateStats` serialises (its doc comments document them), so a
/// new diagnostic of the learner shows up here without a change.
pub fn curve(stats: &[UpdateStats]) -> String {
    if stats.is_empty() {
        return String::new();
    }
    let full = rows(stats);
    let mut r = ::csv::Reader::from_reader(full.as_bytes());
    let header = r.headers().expect("own CSV").clone();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !MACHINE_COLUMNS.contains(&&header[i]))
        .collect();
    let mut w = ::csv::Writer::from_writer(Vec::new());
    let pick = |rec: &::csv::StringRecord| -> Vec<String> {
        keep.iter().map(|&i| rec[i].to_string()).collect()
    };
    w.write_record(pick(&header)).expect("in-memory writer");
    for rec in r.records() {
        w.write_record(pick(&rec.expect("own CSV")))
            .expect("in-memory writer");
    }
    String::from_utf8(w.into_inner().expect("in-memory writer")).expect("CSV is UTF-8")
}

/// Parses CSV text into rows; errors name the file and line.
pub fn read_rows<T: DeserializeOwned>(text: &str, path: &Path) -> Result<Vec<T>> {
    let mut r = ::csv::Reader::from_reader(text.as_bytes());
    let mut out = Vec::new();
    for rec in r.deserialize() {
        out.push(rec.map_err(|e| csv_error(path, &e))?);
    }
    Ok(out)
}

fn csv_error(path: &Path, e: &::csv::Error) -> Error {
    let line = e.position().map_or(1, |p| p.line() as usize);
    let field = match e.kind() {
        ::csv::ErrorKind::Deserialize { err, .. } => err
            .field()
            .map_or("(row)".to_string(), |f| format!("column {}", f + 1)),
        _ => "(row)".to_string(),
    };
    Error::Malformed {
        path: path.to_path_buf(),
        line,
        field,
        message: format!(
            "{e}: the file is damaged or from another version; regenerate it (rewardbias reproduce --resume redoes runs whose files are damaged once you delete their done.json)"
        ),
    }
}

/// A CSV held as text, read by column name (for files whose columns belong to another
/// module, such as `curve.csv` and `verify.csv`).
pub struct Table {
    header: Vec<String>,
    records: Vec<Vec<String>>,
}

impl Table {
    /// Parses CSV text with a header; `comment` lines starting with `#` are skipped.
    pub fn parse(text: &str, path: &Path) -> Result<Table> {
        let mut r = ::csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let header = r
            .headers()
            .map_err(|e| csv_error(path, &e))?
            .iter()
            .map(String::from)
            .collect();
        let mut records = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| csv_error(path, &e))?;
            records.push(rec.iter().map(String::from).collect());
        }
        Ok(Table { header, records })
    }

    /// The index of a column, or an error naming the file and the column.
    pub fn column(&self, name: &str, path: &Path) -> Result<usize> {
        self.header.iter().position(|h| h == name).ok_or_else(|| Error::Malformed {
            path: path.to_path_buf(),
            line: 1,
            field: name.to_string(),
            message: format!(
                "no column `{name}` in the header ({}); regenerate the file with this version of rewardbias",
                self.header.join(",")
            ),
        })
    }

    /// The data rows.
    pub fn records(&self) -> &[Vec<String>] {
        &self.records
    }
}

/// An optional float cell (empty = `None`).
pub fn opt_f64(s: &str) -> Option<f64> {
    if s.is_empty() {
        None
    } else {
        s.parse().ok()
    }
}

/// Writes `text` atomically to `path`.
pub fn write(path: &Path, text: &str) -> Result<()> {
    crate::fsutil::write(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::run_files::EvalRow;

    #[test]
    fn eval_rows_round_trip_exactly() {
        let r = vec![EvalRow {
            eval: "protocol".into(),
            episodes: 20,
            successes: 3,
            success_rate: 0.15,
            mean_return: 0.1 + 0.2,
            std_return: 1e-300,
        }];
        let text = rows(&r);
        assert_eq!(
            text,
            "eval,episodes,successes,success_rate,mean_return,std_return\n\
             protocol,20,3,0.15,0.30000000000000004,1e-300\n"
        );
        let back: Vec<EvalRow> = read_rows(&text, Path::new("e.csv")).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn bad_rows_name_the_file_and_line() {
        let text =
            "eval,episodes,successes,success_rate,mean_return,std_return\nprotocol,x,3,0.1,0,0\n";
        let e = read_rows::<EvalRow>(text, Path::new("e.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("e.csv:2: field `column 2`"), "{e}");
    }
}
