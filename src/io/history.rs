//! `history.csv`: a header row, then one row per recorded step: `step,time,stage,<columns>`.
//! Numbers are written in Rust's shortest round-trip form, so a row read back gives the same bits.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A CSV history file being written.
pub struct HistoryWriter {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    line: String,
}

impl HistoryWriter {
    /// Creates the file and writes the header.
    pub fn create(path: &Path, columns: &[String]) -> Result<Self> {
        let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        let mut w = Self {
            path: path.to_path_buf(),
            out: std::io::BufWriter::new(f),
            line: String::with_capacity(256),
        };
        let mut header = String::from("step,time,stage");
        for c in columns {
            header.push(',');
            header.push_str(c);
        }
        header.push('\n');
        w.out
            .write_all(header.as_bytes())
            .map_err(|e| Error::io(&w.path, e))?;
        Ok(w)
    }

    /// Writes one row.
    pub fn row(&mut self, step: u64, time: f64, stage: &str, values: &[f64]) -> Result<()> {
        use std::fmt::Write as _;
        self.line.clear();
        let _ = write!(self.line, "{step},{time},{stage}");
        for v in values {
            let _ = write!(self.line, ",{v}");
        }
        self.line.push('\n');
        self.out
            .write_all(self.line.as_bytes())
            .map_err(|e| Error::io(&self.path, e))
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.path, e))
    }
}

/// Rows of a history file: the numbers (NaN in the `stage` column) and the stage name.
pub type Rows = Vec<(Vec<f64>, String)>;

/// Reads a history file back: header and rows.
pub fn read(path: &Path) -> Result<(Vec<String>, Rows)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(String::from)
        .collect();
    let mut rows = Vec::new();
    for (n, l) in lines.enumerate() {
        let mut vals = Vec::new();
        let mut stage = String::new();
        for (i, f) in l.split(',').enumerate() {
            if i == 2 {
                stage = f.to_string();
                vals.push(f64::NAN);
                continue;
            }
            vals.push(f.parse().map_err(|_| {
                Error::Runtime(format!(
                    "{}:{}: '{f}' is not a number",
                    path.display(),
                    n + 2
                ))
            })?);
        }
        rows.push((vals, stage));
    }
    Ok((header, rows))
}
