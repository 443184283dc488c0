//! Fixed-length number arrays of a scenario (points, normals, boxes, stresses) that refuse a wrong
//! length either way. serde reads `[f64; N]` by taking N entries and leaving the rest unread, so
//! `gravity = [0, 0, -9.81, 5]` used to pass; these read the whole array and name both lengths.

use serde::{Deserialize, Deserializer};

/// `[f64; N]`, exactly N numbers.
pub fn array<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    exact(v)
}

/// `Option<[f64; N]>`: absent, or exactly N numbers (use with `#[serde(default)]`).
pub fn option<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Option<[f64; N]>, D::Error> {
    Option::<Vec<f64>>::deserialize(d)?.map(exact).transpose()
}

fn exact<E: serde::de::Error, const N: usize>(v: Vec<f64>) -> Result<[f64; N], E> {
    let n = v.len();
    v.try_into().map_err(|_| E::invalid_length(n, &format!("an array of exactly {N} numbers").as_str()))
}
