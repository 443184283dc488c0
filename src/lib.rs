//! granite: a thermo-hydro-mechanical distinct element simulator for fractured crystalline rock.
//!
//! Rooms (see ARCHITECTURE.md): `model` (sets, geometry, zoning, contacts), `laws` (pure constitutive
//! kernels), `physics` (the stages of a step), `domain` (subdomains and transports), `io` (scenarios,
//! histories, summaries), `run` (the staged schedule).
#![warn(missing_docs)]
// Struct-of-arrays columns are walked by one index into several arrays at once.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod domain;
pub mod error;
pub mod io;
pub mod laws;
pub mod model;
pub mod physics;
pub mod run;
pub mod scenario;
pub mod validate;

pub use error::{Error, Failure, Result};
