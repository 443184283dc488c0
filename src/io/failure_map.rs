//! Failure maps of a fracture plane, to set beside the paper's Fig. 8 (`granite plot DIR`): for every
//! phase checkpoint a run kept (`checkpoints/phase-*.h5`, `[output] phase_checkpoints`), the sub-contacts
//! of the joints that carry fluid (`flow = true`), at their side-a gridpoints' reference positions
//! projected on the plane's two in-plane coordinate axes, coloured by their failure state — now: open
//! (`tension_open`), slipped (`slip`), softening (`tension_soft`), loading past the peak
//! (`tension_load`, on the softening envelope); and intact now but failed before (any flag ever set);
//! intact (none ever); the worst drawn last, on top. One PNG per
//! phase: `failure-<checkpoint name>.png`, each category's count in its legend entry.
//!
//! The same for a section of any model (`[output] failure_section`: the sub-contacts within a slab
//! about a plane, e.g. the axial section of a specimen, to tell a shear band from axial splitting):
//! `section-<checkpoint name>.png`.

use super::plot::{Figure, Panel, Series};
use crate::error::Result;
use crate::laws::joint::JointState;
use crate::model::geometry::Vec3;
use crate::model::Model;
use std::path::{Path, PathBuf};

/// The categories in the order drawn (so each keeps its colour), the worst last so that it is drawn
/// on top: where a crack has opened or slipped it shows through the softening around it.
const CATEGORIES: [&str; 6] =
    ["intact", "failed before, intact now", "loading past the peak now", "softening now", "slipped now", "open now"];

/// The category of a sub-contact's state (an index into [`CATEGORIES`]), by its worst flag now, then
/// ever. Bits: 1 tension_load, 2 tension_soft, 4 tension_open, 8 slip.
fn category(st: &JointState) -> usize {
    match st.now {
        n if n & 4 != 0 => 5,
        n if n & 8 != 0 => 4,
        n if n & 2 != 0 => 3,
        n if n & 1 != 0 => 2,
        _ if st.past != 0 => 1,
        _ => 0,
    }
}

/// The phase checkpoints of a run directory, in schedule order (their names number the entries).
pub fn phase_checkpoints(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("phase-") && n.ends_with(".h5"))
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// The failure maps of the run in `dir` over `model` (the model its scenario builds): one figure per
/// phase checkpoint; none when the model has no fluid-carrying joint or the run kept no phase
/// checkpoints. A checkpoint of another model (its fingerprint differs) is skipped with a note.
pub fn failure_maps(model: &Model, dir: &Path) -> Result<Vec<Figure>> {
    let subs: Vec<usize> = (0..model.contacts.a.len())
        .filter(|&c| model.joints.get(model.contacts.joint[c] as usize).is_some_and(|j| j.flow))
        .flat_map(|c| model.contacts.sub_start[c] as usize..model.contacts.sub_start[c + 1] as usize)
        .collect();
    let Some(&first) = subs.first() else { return Ok(Vec::new()) };
    // The in-plane axes: those of the first fluid-carrying contact's plane.
    let c0 = model.contacts.sub_start.partition_point(|&s| s as usize <= first) - 1;
    maps(model, dir, &subs, model.contacts.normal[c0], "failure", "failure states of the fracture plane")
}

/// The failure maps of a section (`[output] failure_section`): the sub-contacts whose side-a gridpoint
/// lies, in the reference configuration, within `half_width` of the plane through `point` normal to
/// `normal`, one figure per phase checkpoint (`section-<checkpoint>.png`).
pub fn section_maps(
    model: &Model,
    dir: &Path,
    point: [f64; 3],
    normal: [f64; 3],
    half_width: f64,
) -> Result<Vec<Figure>> {
    let len = normal.iter().map(|c| c * c).sum::<f64>().sqrt();
    let n = normal.map(|c| c / len);
    let subs: Vec<usize> = (0..model.subcontacts.node.len())
        .filter(|&s| {
            let p = model.position(model.subcontacts.node[s]);
            ((p[0] - point[0]) * n[0] + (p[1] - point[1]) * n[1] + (p[2] - point[2]) * n[2]).abs() <= half_width
        })
        .collect();
    if subs.is_empty() {
        return Ok(Vec::new());
    }
    let title = format!("failure states within {half_width} m of the section");
    maps(model, dir, &subs, Vec3::from(n), "section", &title)
}

/// One figure per phase checkpoint of `dir`: the sub-contacts `subs` at their side-a gridpoints'
/// reference positions on the two coordinate axes along which `normal` is smallest, by category.
fn maps(model: &Model, dir: &Path, subs: &[usize], normal: Vec3, prefix: &str, what: &str) -> Result<Vec<Figure>> {
    let files = phase_checkpoints(dir);
    if files.is_empty() {
        return Ok(Vec::new());
    }
    let n = normal;
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs()));
    let (u, v) = (axes[0].min(axes[1]), axes[0].max(axes[1]));
    let names = ["x (m)", "y (m)", "z (m)"];
    let fingerprint = super::checkpoint::fingerprint(model);
    let mut figs = Vec::new();
    for file in files {
        let ck = super::checkpoint::read(&file)?;
        let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("phase").to_string();
        if ck.model_fingerprint != fingerprint || ck.state.sc.state.len() != model.subcontacts.node.len() {
            eprintln!("granite plot: note: {} is of another model: no failure map drawn from it", file.display());
            continue;
        }
        let mut points: Vec<Vec<(f64, f64)>> = vec![Vec::new(); CATEGORIES.len()];
        for &s in subs {
            let p = model.position(model.subcontacts.node[s]);
            points[category(&ck.state.sc.state[s])].push((p[u], p[v]));
        }
        // Each category's count in its legend entry ("open now (153)").
        let series = CATEGORIES
            .iter()
            .zip(points)
            .map(|(c, p)| {
                let n = p.len();
                Series::dots(format!("{c} ({n})"), p, n.max(1))
            })
            .collect();
        figs.push(Figure {
            file: format!("{prefix}-{stem}.png"),
            panels: vec![Panel {
                title: format!("{stem}: {what}"),
                log_y: false,
                x: names[u].into(),
                y: names[v].into(),
                series,
            }],
        });
    }
    Ok(figs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_falls_in_one_category_by_its_worst_flag_now() {
        let st = |now, past| JointState { now, past, ..Default::default() };
        let of = |name: &str| CATEGORIES.iter().position(|c| *c == name).expect("a category");
        assert_eq!(category(&st(0, 0)), of("intact"));
        assert_eq!(category(&st(4 | 8, 15)), of("open now"), "open before slipped");
        assert_eq!(category(&st(8 | 2, 15)), of("slipped now"));
        assert_eq!(category(&st(2 | 1, 3)), of("softening now"));
        assert_eq!(category(&st(1, 1)), of("loading past the peak now"));
        assert_eq!(category(&st(0, 4)), of("failed before, intact now"), "closed again after opening");
    }
}
