//! What the field frames hold (`docs/fields.md`): the layouts of the two grids — the blocks' zones and
//! rigid faces over the gridpoints, the sub-contact polygons over their faces — and the arrays of each
//! frame, derived ones (displacement, principal stresses, the joint states' openings, stresses, damage
//! and failure bits) and the columns declared with `frame = "..."` in `domain::fields`, written lane by
//! lane. The file format is the parent module's.

use super::{Array, Data, Layout, VTK_POLYGON, VTK_TETRA};
use crate::domain::columns::{ColumnSet, Scalar};
use crate::domain::subdomain::GlobalState;
use crate::laws::joint::JointLaw;
use crate::model::geometry::Vec3;
use crate::model::{Model, NONE};

/// The blocks' grid: gridpoints as points, zones as tetrahedra, rigid faces as polygons.
pub(super) fn blocks_layout(model: &Model) -> Layout {
    let n = model.gridpoints.len();
    let mut l = Layout {
        stencil_start: (0..=n as u32).collect(),
        stencil: (0..n as u32).map(|g| (g, 1.0)).collect(),
        reference: model.positions(),
        connectivity: Vec::new(),
        offsets: vec![0],
        types: Vec::new(),
        n_cells: 0,
    };
    model.each_zone(|_, z, _| {
        l.connectivity.extend(z.iter().map(|&g| i64::from(g)));
        l.offsets.push(l.connectivity.len() as i64);
        l.types.push(VTK_TETRA);
    });
    for (b, poly) in model.blocks.poly.iter().enumerate() {
        if !model.blocks.rigid[b] {
            continue;
        }
        let g0 = i64::from(model.blocks.gp_start[b]);
        for face in &poly.faces {
            l.connectivity.extend(face.verts.iter().map(|&v| g0 + v as i64));
            l.offsets.push(l.connectivity.len() as i64);
            l.types.push(VTK_POLYGON);
        }
    }
    l.n_cells = l.types.len();
    l
}

/// Rigid blocks of the model in cell order (after the zones), with their face counts.
pub(super) fn rigid_faces(model: &Model) -> impl Iterator<Item = (usize, usize)> + '_ {
    (0..model.blocks.poly.len()).filter(|&b| model.blocks.rigid[b]).map(move |b| (b, model.blocks.poly[b].faces.len()))
}

/// The joints' grid: one polygon per sub-contact (see the module doc).
pub(super) fn joints_layout(model: &Model) -> Layout {
    let mut l = Layout {
        stencil_start: vec![0],
        stencil: Vec::new(),
        reference: Vec::new(),
        connectivity: Vec::new(),
        offsets: vec![0],
        types: Vec::new(),
        n_cells: 0,
    };
    let push_point = |l: &mut Layout, terms: &[(u32, f64)]| {
        let p = terms.iter().fold(Vec3::zeros(), |acc, &(g, w)| acc + w * model.position(g));
        l.stencil.extend_from_slice(terms);
        l.stencil_start.push(l.stencil.len() as u32);
        l.reference.push(p);
        l.connectivity.push(l.points() as i64 - 1);
    };
    for (k, &g) in model.subcontacts.node.iter().enumerate() {
        let c = model.subcontacts.contact[k] as usize;
        let (b, f) = model.contacts.a[c];
        let (b, f) = (b as usize, f as usize);
        if model.blocks.rigid[b] {
            // Vertex v of the face polygon: [v, mid(v, next), centroid, mid(prev, v)].
            let face = &model.blocks.poly[b].faces[f];
            let g0 = model.blocks.gp_start[b];
            let verts: Vec<u32> = face.verts.iter().map(|&v| g0 + v as u32).collect();
            let m = verts.len();
            let i = verts.iter().position(|&v| v == g).unwrap_or(0);
            let (next, prev) = (verts[(i + 1) % m], verts[(i + m - 1) % m]);
            let pts: Vec<Vec3> = verts.iter().map(|&v| model.position(v)).collect();
            let (area, _) = crate::model::geometry::polygon_area_centroid(&pts, &face.normal);
            let centroid_terms = centroid_weights(&verts, &pts, area, &face.normal);
            push_point(&mut l, &[(g, 1.0)]);
            push_point(&mut l, &[(g, 0.5), (next, 0.5)]);
            push_point(&mut l, &centroid_terms);
            push_point(&mut l, &[(prev, 0.5), (g, 0.5)]);
        } else {
            // The triangles at g, chained counter-clockwise: each is (g, u, w) with u before w. An open
            // fan (g on the face's rim) starts at the triangle whose u no other triangle ends with.
            let fan: Vec<(u32, u32)> = model.blocks.face_tris[b][f]
                .iter()
                .filter_map(|t| {
                    let i = t.iter().position(|&v| v == g)?;
                    Some((t[(i + 1) % 3], t[(i + 2) % 3]))
                })
                .collect();
            let first = fan.iter().position(|&(u, _)| !fan.iter().any(|&(_, w)| w == u));
            let open = first.is_some();
            let mut order: Vec<usize> = Vec::with_capacity(fan.len());
            let mut cur = first.unwrap_or(0);
            while !fan.is_empty() && order.len() < fan.len() && !order.contains(&cur) {
                order.push(cur);
                match fan.iter().position(|&(u, _)| u == fan[cur].1) {
                    Some(next) => cur = next,
                    None => break,
                }
            }
            if open || order.is_empty() {
                push_point(&mut l, &[(g, 1.0)]);
            }
            if let Some(&t0) = order.first() {
                push_point(&mut l, &[(g, 0.5), (fan[t0].0, 0.5)]);
            }
            for (j, &t) in order.iter().enumerate() {
                let (u, w) = fan[t];
                push_point(&mut l, &[(g, 1.0 / 3.0), (u, 1.0 / 3.0), (w, 1.0 / 3.0)]);
                if open || j + 1 < order.len() {
                    push_point(&mut l, &[(g, 0.5), (w, 0.5)]);
                }
            }
        }
        l.offsets.push(l.connectivity.len() as i64);
        l.types.push(VTK_POLYGON);
    }
    l.n_cells = l.types.len();
    l
}

/// Weights of the face vertices whose combination is the polygon's area centroid (the fan triangles
/// about vertex 0, each weighted by its area, the centroid of each a third of its corners).
fn centroid_weights(verts: &[u32], pts: &[Vec3], area: f64, n: &Vec3) -> Vec<(u32, f64)> {
    let m = verts.len();
    let mut w = vec![0.0; m];
    if area.abs() > 0.0 {
        for k in 1..m.saturating_sub(1) {
            let a = 0.5 * (pts[k] - pts[0]).cross(&(pts[k + 1] - pts[0])).dot(n) / area;
            for i in [0, k, k + 1] {
                w[i] += a / 3.0;
            }
        }
    }
    if w.iter().sum::<f64>().abs() < 0.5 {
        // Degenerate polygon (no area): the plain vertex mean.
        w.fill(1.0 / m as f64);
    }
    verts.iter().copied().zip(w).collect()
}

/// Principal stresses (σ1 ≥ σ2 ≥ σ3) of `[xx, yy, zz, xy, yz, zx]`.
pub fn principal(s: &[f64; 6]) -> [f64; 3] {
    let m = nalgebra::Matrix3::new(s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2]);
    let e = m.symmetric_eigenvalues();
    let mut v = [e[0], e[1], e[2]];
    v.sort_by(|a, b| b.total_cmp(a));
    v
}

/// The arrays of the columns of `set` declared with `frame = "..."` (`domain::fields`), in declaration
/// order, lane by lane: row `k` of an array is row `row(k)` of its column, or NaN (0 for byte columns)
/// where that is `None`; `n` rows.
pub(super) fn declared(set: &dyn ColumnSet, n: usize, row: &dyn Fn(usize) -> Option<usize>) -> Vec<Array> {
    let mut out = Vec::new();
    for (k, c) in set.infos().iter().enumerate() {
        let Some(name) = c.frame else { continue };
        let lanes = set.column(k).to_lanes();
        let mut data = Vec::with_capacity(n * c.lanes);
        for r in 0..n {
            match row(r) {
                Some(i) => data.extend_from_slice(&lanes[i * c.lanes..(i + 1) * c.lanes]),
                None => data.extend(std::iter::repeat_n(f64::NAN, c.lanes)),
            }
        }
        let data = match c.scalar {
            Scalar::F64 => Data::F64(data),
            Scalar::U8 => Data::U8(data.iter().map(|&x| if x.is_nan() { 0 } else { x as u8 }).collect()),
        };
        out.push(Array { name, lanes: c.lanes, data });
    }
    out
}

/// The rows of a frame one writer fills, by global id, each list sorted: every row (one process
/// writes the whole frame), or those one MPI rank owns (`domain::state::merge_parts`).
pub struct FrameRows {
    /// Gridpoints: the points of `blocks.vtkhdf`.
    pub gridpoints: Vec<u32>,
    /// Zones: its first cells.
    pub zones: Vec<u32>,
    /// Rigid bodies: their faces are its last cells.
    pub bodies: Vec<u32>,
    /// Sub-contacts: the cells of `joints.vtkhdf`.
    pub subcontacts: Vec<u32>,
}

impl FrameRows {
    /// Every row of the model.
    pub fn all(model: &Model) -> Self {
        let ids = |n: usize| (0..n as u32).collect();
        Self {
            gridpoints: ids(model.gridpoints.len()),
            zones: ids(model.zones.len()),
            bodies: ids(model.bodies.block.len()),
            subcontacts: ids(model.subcontacts.node.len()),
        }
    }
}

/// Where entity `id` is in `set`: row `id` of a state in global order, else found among the set's
/// sorted global ids.
pub(super) fn at(set: &dyn ColumnSet, id: u32) -> Option<usize> {
    let g = set.global();
    if g.is_empty() {
        Some(id as usize)
    } else {
        g.binary_search(&id).ok()
    }
}

/// Consecutive runs of sorted row numbers.
pub(super) fn runs(rows: impl IntoIterator<Item = usize>) -> Vec<std::ops::Range<usize>> {
    let mut out: Vec<std::ops::Range<usize>> = Vec::new();
    for r in rows {
        match out.last_mut() {
            Some(last) if last.end == r => last.end = r + 1,
            _ => out.push(r..r + 1),
        }
    }
    out
}

/// The cell rows of `blocks.vtkhdf` that the rows `rows` fill: their zones, then their bodies' faces
/// (after every zone, body by body).
pub(super) fn blocks_cell_rows(model: &Model, rows: &FrameRows) -> Vec<std::ops::Range<usize>> {
    let mut face_start = Vec::with_capacity(model.bodies.block.len() + 1);
    face_start.push(model.zones.len());
    for (_, n) in rigid_faces(model) {
        face_start.push(face_start.last().copied().unwrap_or(0) + n);
    }
    let faces = rows.bodies.iter().flat_map(|&b| face_start[b as usize]..face_start[b as usize + 1]);
    runs(rows.zones.iter().map(|&z| z as usize).chain(faces))
}

/// The point rows of `joints.vtkhdf` that the rows `rows` fill: each sub-contact's polygon's points.
pub(super) fn joints_point_rows(l: &Layout, rows: &FrameRows) -> Vec<std::ops::Range<usize>> {
    let mut out: Vec<std::ops::Range<usize>> = Vec::new();
    for &k in &rows.subcontacts {
        let (a, b) = (l.offsets[k as usize] as usize, l.offsets[k as usize + 1] as usize);
        match out.last_mut() {
            Some(last) if last.end == a => last.end = b,
            _ => out.push(a..b),
        }
    }
    out
}

/// The frame's arrays of `blocks.vtkhdf` for the rows `rows`: point data (displacement, then the
/// declared gridpoint columns) and cell data (the declared zone columns, NaN on rigid faces, then the
/// principal stresses).
pub(super) fn blocks_frame(model: &Model, st: &GlobalState, l: &Layout, rows: &FrameRows) -> (Vec<Array>, Vec<Array>) {
    let (gp, zones) = (&st.gp, &st.zones);
    let np = rows.gridpoints.len();
    let mut disp = Vec::with_capacity(3 * np);
    for &g in &rows.gridpoints {
        let d = at(gp, g).map_or(Vec3::repeat(f64::NAN), |i| gp.x[i] - l.reference[g as usize]);
        disp.extend_from_slice(&[d.x, d.y, d.z]);
    }
    let mut points = vec![Array { name: "displacement", lanes: 3, data: Data::F64(disp) }];
    points.extend(declared(gp, np, &|r| at(gp, rows.gridpoints[r])));
    let faces: usize =
        rows.bodies.iter().map(|&b| model.blocks.poly[model.bodies.block[b as usize] as usize].faces.len()).sum();
    let nz = rows.zones.len();
    let mut cells = declared(zones, nz + faces, &|k| if k < nz { at(zones, rows.zones[k]) } else { None });
    let mut princ: Vec<f64> = Vec::with_capacity(3 * (nz + faces));
    for &z in &rows.zones {
        princ.extend(at(zones, z).map_or([f64::NAN; 3], |i| principal(&zones.stress[i])));
    }
    princ.resize(princ.len() + 3 * faces, f64::NAN);
    cells.push(Array { name: "principal_stress", lanes: 3, data: Data::F64(princ) });
    (points, cells)
}

pub(super) fn blocks_fixed(model: &Model) -> Vec<Array> {
    let mut block: Vec<i32> = (0..model.zones.len()).map(|z| model.zone_block(z) as i32).collect();
    for (b, n) in rigid_faces(model) {
        block.extend(std::iter::repeat_n(b as i32, n));
    }
    vec![Array { name: "block", lanes: 1, data: Data::I32(block) }]
}

/// The frame's cell arrays of `joints.vtkhdf` for the sub-contacts of `rows`: what the joint states
/// say, the declared sub-contact columns, then the declared flow-node columns at each sub-contact's
/// node (NaN where its joint carries no flow).
pub(super) fn joints_frame(model: &Model, st: &GlobalState, rows: &FrameRows) -> Vec<Array> {
    let n = rows.subcontacts.len();
    let (mut un, mut us, mut sn, mut ts, mut dmg) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let (mut now, mut ever) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let rest = crate::laws::joint::JointState::default();
    for &k in &rows.subcontacts {
        let s = at(&st.sc, k).map_or(&rest, |i| &st.sc.state[i]);
        un.push(s.u_n);
        us.push(s.s[0].hypot(s.s[1]));
        sn.push(s.sigma_n);
        ts.push(s.tau[0].hypot(s.tau[1]));
        let c = model.subcontacts.contact[k as usize] as usize;
        dmg.push(match &model.joints[model.contacts.joint[c] as usize].law {
            JointLaw::Cohesive(q) => s.damage(q.u_p, q.u_c),
            JointLaw::Coulomb(_) => f64::from(u8::from(s.broken)),
        });
        now.push(s.now);
        ever.push(s.past);
    }
    let mut out = vec![
        Array { name: "opening", lanes: 1, data: Data::F64(un) },
        Array { name: "shear_displacement", lanes: 1, data: Data::F64(us) },
        Array { name: "normal_stress", lanes: 1, data: Data::F64(sn) },
        Array { name: "shear_stress", lanes: 1, data: Data::F64(ts) },
        Array { name: "damage", lanes: 1, data: Data::F64(dmg) },
        Array { name: "state_now", lanes: 1, data: Data::U8(now) },
        Array { name: "state_ever", lanes: 1, data: Data::U8(ever) },
    ];
    out.extend(declared(&st.sc, n, &|r| at(&st.sc, rows.subcontacts[r])));
    let node = |r: usize| {
        let v = model.flow.of_sub.get(rows.subcontacts[r] as usize).copied().filter(|&v| v != NONE)?;
        at(&st.flow, v)
    };
    out.extend(declared(&st.flow, n, &node));
    out
}

pub(super) fn joints_fixed(model: &Model) -> Vec<Array> {
    let joint = model.subcontacts.contact.iter().map(|&c| model.contacts.joint[c as usize] as i32).collect();
    let contact = model.subcontacts.contact.iter().map(|&c| c as i32).collect();
    vec![
        Array { name: "joint", lanes: 1, data: Data::I32(joint) },
        Array { name: "contact", lanes: 1, data: Data::I32(contact) },
        Array { name: "area", lanes: 1, data: Data::F64(model.subcontacts.area.clone()) },
    ]
}

#[cfg(test)]
mod tests {
    use crate::domain::subdomain::{BodyFields, FlowFields, GridpointFields, SubContactFields, ZoneFields};

    /// Every column declared with `frame = "..."` is written (gridpoints as point data of the blocks,
    /// zones as their cell data, sub-contacts and flow nodes as cell data of the joints) and documented.
    #[test]
    fn the_fields_page_names_every_declared_frame_array() {
        let doc = include_str!("../../../docs/fields.md");
        let mut named = 0;
        for cols in [
            GridpointFields::COLUMNS,
            ZoneFields::COLUMNS,
            SubContactFields::COLUMNS,
            BodyFields::COLUMNS,
            FlowFields::COLUMNS,
        ] {
            for c in cols {
                if let Some(name) = c.frame {
                    assert!(doc.contains(&format!("| `{name}` |")), "docs/fields.md lacks a row for `{name}`");
                    named += 1;
                }
            }
        }
        // Rigid bodies have no dataset of their own (they move their vertices): none of theirs is declared.
        assert!(BodyFields::COLUMNS.iter().all(|c| c.frame.is_none()));
        assert_eq!(named, 6);
    }
}
