//! granite: a thermo-hydro-mechanical distinct element simulator for fractured crystalline rock.
//!
//! Layers, lowest first (ARCHITECTURE.md; `tests/layers.rs` holds each to importing only those below
//! it): `error`, `laws` (pure constitutive kernels and their scenario specs), `scenario` (the schema),
//! `model` (sets, geometry, zoning, contacts), `domain` (columns, subdomains, transports), `physics`
//! (the steps), `io` (outputs), `run` (the staged schedule), `validate` and `bench`.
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
