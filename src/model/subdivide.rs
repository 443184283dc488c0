//! Blocks made by cutting one block at a time with randomly oriented planes (`model.random_planes`): the
//! paper's "an initial intact block subdivided by a set of randomly oriented joint planes". Geometry only
//! (no units beyond those of the coordinates, m); the cut faces get plane ids from the caller.

use super::geometry::{Plane, Polyhedron, Vec3};
use super::rng::SplitMix64;

/// Subdivides `blocks` by randomly oriented planes until there are `target` of them (the paper's "an
/// initial intact block subdivided by a set of randomly oriented joint planes … similar to a Voronoi
/// tessellation"): the largest block (lowest index among equals) is cut, by a plane of uniformly random
/// orientation through its centroid shifted by up to ±10 % of its width along the normal. Each cut ends
/// at the block it divides, so neighbours meet on partly overlapping faces (node-to-face contacts handle
/// them) and block sizes stay within a small factor of one another, unlike persistent planes, whose
/// crossings leave wedges of any size.
///
/// To keep blocks compact, a normal is drawn again (up to 64 draws, else the widest drawn) until the
/// block's width along it is at least 0.7 of its largest vertex-to-vertex distance, and a cut that leaves
/// a piece under 5 % of the block's volume is drawn again. Each cut's faces get the plane id `new_plane()`.
pub fn random_subdivision(
    mut blocks: Vec<Polyhedron>,
    target: usize,
    rng: &mut SplitMix64,
    eps: f64,
    mut new_plane: impl FnMut() -> u32,
) -> Result<Vec<Polyhedron>, String> {
    const DRAWS: usize = 64;
    /// A block's volume, ordered (volumes are finite and positive), then the lower index first.
    struct Largest(f64, std::cmp::Reverse<usize>);
    impl PartialEq for Largest {
        fn eq(&self, o: &Self) -> bool {
            self.cmp(o).is_eq()
        }
    }
    impl Eq for Largest {}
    impl PartialOrd for Largest {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Largest {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&o.0).then(self.1.cmp(&o.1))
        }
    }
    // A heap, not a scan per cut: a million blocks must not take 10^12 comparisons.
    let mut heap: std::collections::BinaryHeap<Largest> =
        blocks.iter().enumerate().map(|(i, b)| Largest(b.volume(), std::cmp::Reverse(i))).collect();
    while blocks.len() < target {
        let Some(Largest(_, std::cmp::Reverse(k))) = heap.pop() else { break };
        let b = &blocks[k];
        let (vol, c) = b.volume_centroid();
        let mut diameter: f64 = 0.0;
        for (i, p) in b.verts.iter().enumerate() {
            for q in &b.verts[i + 1..] {
                diameter = diameter.max((p - q).norm());
            }
        }
        let width = |n: &Vec3| {
            let (lo, hi) = b
                .verts
                .iter()
                .map(|v| n.dot(v))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
            hi - lo
        };
        // The cut's plane id: every pass of this loop either makes the cut or returns.
        let id = new_plane();
        let mut parts = None;
        let mut widest: Option<(f64, Vec3)> = None;
        for draw in 0..DRAWS {
            let n = if draw + 1 < DRAWS {
                let z = 2.0 * rng.next_f64() - 1.0;
                let phi = std::f64::consts::TAU * rng.next_f64();
                let r = (1.0 - z * z).max(0.0).sqrt();
                let n = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                let w = width(&n);
                if widest.map(|(bw, _)| w > bw).unwrap_or(true) {
                    widest = Some((w, n));
                }
                if w < 0.7 * diameter {
                    continue;
                }
                n
            } else {
                match widest {
                    Some((_, n)) => n,
                    None => break,
                }
            };
            let shift = (rng.next_f64() - 0.5) * 0.2 * width(&n);
            let plane = Plane { normal: n, offset: n.dot(&c) + shift };
            if let (Some(a), Some(p)) = b.split(&plane, id, eps) {
                let (va, vp) = (a.volume(), p.volume());
                if va >= 0.05 * vol && vp >= 0.05 * vol {
                    parts = Some((a, p, va, vp));
                    break;
                }
            }
        }
        let Some((a, p, va, vp)) = parts else {
            return Err(format!(
                "block {k} (volume {vol:.3e} m3) could not be cut into two parts of at least 5 % of it in {DRAWS} draws"
            ));
        };
        blocks[k] = a;
        heap.push(Largest(va, std::cmp::Reverse(k)));
        heap.push(Largest(vp, std::cmp::Reverse(blocks.len())));
        blocks.push(p);
    }
    Ok(blocks)
}
