//! Input and output: scenario files, histories (CSV), run summaries (JSON), state hashes, checkpoints
//! (HDF5), the output-directory lock.

pub mod checkpoint;
pub mod history;
pub mod lock;
pub mod plot;
pub mod profile;
pub mod summary;
pub mod vtkhdf;
