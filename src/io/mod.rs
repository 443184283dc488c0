//! Input and output: scenario files, histories (CSV), run summaries (JSON), state hashes, checkpoints
//! (HDF5), the output-directory lock.

pub mod checkpoint;
pub mod failure_map;
pub mod history;
pub mod lock;
pub mod plot;
pub mod profile;
pub mod summary;
pub mod vtkhdf;

use crate::error::{Error, Result};
use std::path::Path;

pub use crate::error::ensure_regular;

/// [`ensure_regular`] for a file about to be written: nothing there is fine too.
pub fn ensure_regular_or_absent(path: &Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        _ => ensure_regular(path),
    }
}

/// The bytes of the regular file at `path` ([`ensure_regular`] first).
pub fn read_regular(path: &Path) -> Result<Vec<u8>> {
    ensure_regular(path)?;
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// The text of the regular file at `path` ([`ensure_regular`] first); invalid UTF-8 is an input error
/// with the byte's line.
pub fn read_regular_text(path: &Path) -> Result<String> {
    let bytes = read_regular(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let ok = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..ok].iter().filter(|&&b| b == b'\n').count() + 1;
        Error::Input {
            location: format!("{}:{line}", path.display()),
            message: format!("byte 0x{:02x} is not UTF-8 text", e.as_bytes()[ok]),
        }
    })
}
