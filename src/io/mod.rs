//! Input and output: scenario files, histories (CSV), run summaries (JSON), state hashes.

pub mod checkpoint;
pub mod history;
pub mod profile;
pub mod scenario;
pub mod summary;
