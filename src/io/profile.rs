//! `profile.csv`: the radial profile of temperature and cylindrical stresses around a vertical axis
//! (the hollow-cylinder benchmark's output).
//!
//! Columns `r,T,sigma_r,sigma_theta,sigma_z`: r (m) from the axis through `center` along z, T (K) above
//! the reference temperature, and the zone stress rotated to cylindrical axes at the zone centroid (Pa,
//! tension positive). One row per zone sorted by r, or volume-weighted means over `bins` radial bins (the
//! `r` column is then the volume-weighted mean radius of the bin). Zone T is the mean of its corners.

use crate::domain::subdomain::GlobalState;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::scenario::ProfileSpec;
use std::io::Write;
use std::path::Path;

/// One row: r, T, σ_r, σ_θ, σ_z.
pub type Row = [f64; 5];

/// The profile rows of the model's zones.
pub fn rows(model: &Model, state: &GlobalState, spec: &ProfileSpec, t_ref: f64) -> Vec<Row> {
    let c = nalgebra::Vector3::new(spec.center[0], spec.center[1], spec.center[2]);
    let mut out: Vec<(Row, f64)> = Vec::with_capacity(model.zones.len());
    model.each_zone(|z, n, x| {
        let p = crate::model::centroid(x);
        let d = p - c;
        let r = (d.x * d.x + d.y * d.y).sqrt();
        if r <= 0.0 {
            return;
        }
        let (cs, sn) = (d.x / r, d.y / r);
        let s = state.zones.stress[z];
        let (sxx, syy, sxy) = (s[0], s[1], s[3]);
        let sr = cs * cs * sxx + sn * sn * syy + 2.0 * cs * sn * sxy;
        let st = sn * sn * sxx + cs * cs * syy - 2.0 * cs * sn * sxy;
        let t = n.iter().map(|&g| state.gp.temp[g as usize]).sum::<f64>() / 4.0 - t_ref;
        out.push(([r, t, sr, st, s[2]], crate::model::tetrahedron(x).unwrap_or_default().0));
    });
    out.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
    if spec.bins == 0 {
        return out.into_iter().map(|x| x.0).collect();
    }
    let lo = spec.r_min.unwrap_or_else(|| out.first().map(|x| x.0[0]).unwrap_or(0.0));
    let hi = spec.r_max.unwrap_or_else(|| out.last().map(|x| x.0[0]).unwrap_or(1.0));
    let w = (hi - lo) / spec.bins as f64;
    let mut acc = vec![([0.0; 5], 0.0); spec.bins];
    for (row, v) in out {
        if row[0] < lo || row[0] > hi || w <= 0.0 {
            continue;
        }
        let k = (((row[0] - lo) / w) as usize).min(spec.bins - 1);
        for i in 0..5 {
            acc[k].0[i] += v * row[i];
        }
        acc[k].1 += v;
    }
    acc.into_iter().filter(|a| a.1 > 0.0).map(|(s, v)| s.map(|x| x / v)).collect()
}

/// Writes `profile.csv`.
pub fn write(path: &Path, rows: &[Row]) -> Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| Error::io(path, e))?);
    let mut text = String::from("r,T,sigma_r,sigma_theta,sigma_z\n");
    for r in rows {
        text.push_str(&format!("{},{},{},{},{}\n", r[0], r[1], r[2], r[3], r[4]));
    }
    f.write_all(text.as_bytes()).and_then(|_| f.flush()).map_err(|e| Error::io(path, e))
}

/// `fracture.csv` rows `(s, width, pressure, temperature)`: the flow nodes within 1e-6 of the model size
/// of the line through `point` along axis `axis` (0–2), sorted by `s`, the coordinate along the axis from
/// the point; the temperature is the fluid's (K; the initial one where no fluid has been).
pub fn fracture_rows(model: &Model, state: &GlobalState, point: [f64; 3], axis: usize) -> Vec<[f64; 4]> {
    let tol = 1e-6 * model.domain_volume.cbrt().max(1.0);
    let mut rows: Vec<[f64; 4]> = model
        .flow
        .pos
        .iter()
        .enumerate()
        .filter(|(_, x)| (0..3).all(|k| k == axis || (x[k] - point[k]).abs() <= tol))
        .map(|(n, x)| [x[axis] - point[axis], state.flow.b[n], state.flow.p[n], state.flow.tf[n]])
        .collect();
    rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
    rows
}

/// Writes `fracture.csv` (`s,width,pressure,temperature`).
pub fn write_fracture(path: &Path, rows: &[[f64; 4]]) -> Result<()> {
    let mut text = String::from("s,width,pressure,temperature\n");
    for r in rows {
        text.push_str(&format!("{},{},{},{}\n", r[0], r[1], r[2], r[3]));
    }
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}
