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
        let mut w =
            Self { path: path.to_path_buf(), out: std::io::BufWriter::new(f), line: String::with_capacity(256) };
        let mut header = String::from("step,time,stage");
        for c in columns {
            header.push(',');
            header.push_str(c);
        }
        header.push('\n');
        w.out.write_all(header.as_bytes()).map_err(|e| Error::io(&w.path, e))?;
        Ok(w)
    }

    /// Continues a history after a restart from step `upto`: the rows of an existing file up to that
    /// step are kept (later ones were written after the checkpoint by the interrupted run), then new rows
    /// follow. Without an existing file (or with other columns) a new one is started.
    pub fn resume(path: &Path, columns: &[String], upto: u64) -> Result<Self> {
        let old = std::fs::read_to_string(path).ok();
        let mut w = Self::create(path, columns)?;
        if let Some(old) = old {
            let mut lines = old.lines();
            let header = lines.next().unwrap_or("");
            let expect = std::iter::once("step,time,stage".to_string())
                .chain(columns.iter().cloned())
                .collect::<Vec<_>>()
                .join(",");
            if header == expect {
                for l in lines {
                    let step: Option<u64> = l.split(',').next().and_then(|s| s.parse().ok());
                    match step {
                        Some(s) if s <= upto => {
                            w.out
                                .write_all(l.as_bytes())
                                .and_then(|_| w.out.write_all(b"\n"))
                                .map_err(|e| Error::io(&w.path, e))?;
                        }
                        _ => break,
                    }
                }
            }
        }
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
        self.out.write_all(self.line.as_bytes()).map_err(|e| Error::io(&self.path, e))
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
    let header: Vec<String> = lines.next().unwrap_or("").split(',').map(String::from).collect();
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
            vals.push(
                f.parse()
                    .map_err(|_| Error::Runtime(format!("{}:{}: '{f}' is not a number", path.display(), n + 2)))?,
            );
        }
        rows.push((vals, stage));
    }
    Ok((header, rows))
}
