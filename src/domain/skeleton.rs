//! Building a subdomain's skeleton from the model ([`Subdomain::skeleton`]): its owned and ghost
//! entities in local order with their global ids, the constants cut from the model, the step settings,
//! the scratch of the physics in use, the gather lists in contributor global-id order, and the block
//! chunks. The checkpointed columns are then filled from a `GlobalState` (`Subdomain::assemble`,
//! `Subdomain::distribute` in `subdomain.rs`).

use super::columns::{ColumnSet, Entity, HEAT, LARGE, MIXED, SCRATCH};
use super::subdomain::{
    local_in, BodyFields, FlowFields, GlobalState, GridpointFields, Lists, MechSettings, SubContactFields, Subdomain,
    ZoneFields,
};
use crate::model::geometry::plane_basis;
use crate::model::Model;

/// Merges the owned zones and owned gridpoints, both sorted by block, into per-block ranges.
fn block_chunks(
    nz: usize,
    ng: usize,
    zb: impl Fn(usize) -> u32,
    gb: impl Fn(usize) -> u32,
) -> Vec<(std::ops::Range<usize>, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    let (mut z, mut g) = (0usize, 0usize);
    while z < nz || g < ng {
        let b = match (z < nz, g < ng) {
            (true, true) => zb(z).min(gb(g)),
            (true, false) => zb(z),
            _ => gb(g),
        };
        let (z0, g0) = (z, g);
        while z < nz && zb(z) == b {
            z += 1;
        }
        while g < ng && gb(g) == b {
            g += 1;
        }
        out.push((z0..z, g0..g));
    }
    out
}

/// The chunks cut into pieces of at least `size` zones where the gridpoints allow (see
/// [`Subdomain::pieces`]): along each chunk's gridpoints in order, a piece ends at a gridpoint once the
/// owned zones its gridpoints so far need (the running largest of their zones) reach `size` past the
/// piece's first zone. Zones no gridpoint of the chunk needs go in its last piece.
pub(super) fn pieces(
    chunks: &[(std::ops::Range<usize>, std::ops::Range<usize>)],
    gp: &super::subdomain::GridpointFields,
    n_owned_zones: usize,
    size: usize,
) -> Vec<(usize, std::ops::Range<usize>, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    for (zr, gr) in chunks {
        let (mut z0, mut g0) = (zr.start, gr.start);
        let mut need = zr.start;
        for g in gr.clone() {
            for &e in &gp.zone_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize] {
                let k = (e / 4) as usize;
                if k < n_owned_zones {
                    need = need.max(k + 1);
                }
            }
            if need - z0 >= size && g + 1 < gr.end {
                out.push((zr.start, z0..need, g0..g + 1));
                (z0, g0) = (need, g + 1);
            }
        }
        out.push((zr.start, z0..zr.end, g0..gr.end));
    }
    out
}

impl Subdomain {
    /// Subdomain `id` holding `lists`, without its checkpointed columns (see [`Subdomain::distribute`]):
    /// global ids, constants built from the model, scratch of the physics `physics` ([`HEAT`], [`MIXED`], [`LARGE`])
    /// allocated zeroed, gather lists, block chunks, and the clocks of `state`. Local order: owned
    /// entities by global id, then ghosts by global id (sub-contacts: by joint definition, then global
    /// id, within each of the two ranges). Gather lists are sorted by the contributor's global id.
    pub fn skeleton(
        model: &Model,
        state: &GlobalState,
        lists: &Lists,
        id: u32,
        damping: f64,
        physics: u8,
    ) -> Subdomain {
        let gp_ids: Vec<u32> = lists.owned_gp.iter().chain(&lists.ghost_gp).copied().collect();
        let n_owned_gp = lists.owned_gp.len();
        let lg = |g: u32| -> u32 { local_in(&gp_ids, n_owned_gp, g).map(|l| l as u32).unwrap_or(u32::MAX) };
        let body_of_block = &model.blocks.body;
        let local_body = |b: u32| lists.owned_bodies.binary_search(&b).ok().map(|l| l as u32);
        let mut real_mass = vec![0.0; gp_ids.len()];
        model.lumped_of(&gp_ids, |i, _, m, _| real_mass[i] = m);
        let mut gp = GridpointFields {
            real_mass,
            body: gp_ids
                .iter()
                .map(|&g| {
                    let b = body_of_block[model.gp_block(g as usize) as usize];
                    if b == crate::model::NONE {
                        crate::model::NONE
                    } else {
                        local_body(b).unwrap_or(crate::model::NONE - 1)
                    }
                })
                .collect(),
            ..Default::default()
        };
        let zone_ids: Vec<u32> = lists.owned_zones.iter().chain(&lists.ghost_zones).copied().collect();
        let mut zones = ZoneFields::default();
        // Volume and gradients from one evaluation of the reference tetrahedron, as the build had them.
        // The owned zones, then the ghosts: fetched in ascending order over both, each block once.
        let n = zone_ids.len();
        (zones.nodes, zones.grad, zones.volume) = (vec![[0; 4]; n], vec![[[0.0; 3]; 3]; n], vec![0.0; n]);
        model.zones_of(&zone_ids, |i, c, x| {
            let (v, g) = crate::model::tetrahedron(x).unwrap_or_default();
            debug_assert!((0..3).all(|k| g[0][k].to_bits() == (((0.0 - g[1][k]) - g[2][k]) - g[3][k]).to_bits()));
            zones.nodes[i] = c.map(lg);
            zones.grad[i] = [g[1], g[2], g[3]];
            zones.volume[i] = v;
        });
        let ms = &model.subcontacts;
        let joint_of = |s: u32| model.contacts.joint[ms.contact[s as usize] as usize];
        let mut owned_sc = lists.owned_sc.clone();
        owned_sc.sort_by_key(|&s| (joint_of(s), s));
        let mut ghost_sc = lists.ghost_sc.clone();
        ghost_sc.sort_by_key(|&s| (joint_of(s), s));
        let mut sc = SubContactFields::default();
        for &s in owned_sc.iter().chain(&ghost_sc) {
            let k = s as usize;
            let c = ms.contact[k] as usize;
            let n = model.contacts.normal[c];
            let (t1, t2) = plane_basis(&n);
            sc.node.push(lg(ms.node[k]));
            sc.target.push(ms.target[k].map(lg));
            sc.weight.push(ms.weight[k]);
            sc.area.push(ms.area[k]);
            sc.frame.push([n, t1, t2]);
            if physics & LARGE != 0 {
                sc.tri_n0
                    .push(crate::model::geometry::triangle_normal(&ms.target[k].map(|g| model.position(g)), [0, 1, 2]));
            }
            sc.joint.push(model.contacts.joint[c]);
        }
        let sc_ids: Vec<u32> = owned_sc.iter().chain(&ghost_sc).copied().collect();
        let mut bodies = BodyFields::default();
        for &b in &lists.owned_bodies {
            let i = b as usize;
            let blk = model.bodies.block[i] as usize;
            bodies.real_mass.push(model.bodies.mass[i]);
            let (s0, s1) = (model.blocks.gp_start[blk], model.blocks.gp_start[blk + 1]);
            // A body's vertices are owned with it and contiguous in global order, so also locally.
            bodies.gp_range.push((lg(s0), lg(s0) + (s1 - s0)));
        }
        // Flow nodes: owned then ghosts, each range by global id; the owned nodes' pipes as a CSR list
        // by neighbour global id; each held sub-contact's node.
        let net = &model.flow;
        let fn_ids: Vec<u32> = lists.owned_fn.iter().chain(&lists.ghost_fn).copied().collect();
        let n_owned_fn = lists.owned_fn.len();
        let lf = |n: u32| local_in(&fn_ids, n_owned_fn, n).map(|l| l as u32).unwrap_or(crate::model::NONE);
        let mut sc_local: Vec<(u32, u32)> = sc_ids.iter().enumerate().map(|(l, &g)| (g, l as u32)).collect();
        sc_local.sort_unstable();
        let sc_of =
            |g: u32| sc_local.binary_search_by_key(&g, |e| e.0).map(|k| sc_local[k].1).unwrap_or(crate::model::NONE);
        let mut flow = FlowFields {
            area: fn_ids.iter().map(|&n| net.area[n as usize]).collect(),
            primary: fn_ids
                .iter()
                .enumerate()
                .map(|(l, &n)| if l < n_owned_fn { sc_of(net.primary[n as usize]) } else { crate::model::NONE })
                .collect(),
            ..Default::default()
        };
        flow.pipe_start.push(0);
        for &n in lists.owned_fn.iter().chain(&lists.ghost_fn) {
            let (a, b) = (net.adj_start[n as usize] as usize, net.adj_start[n as usize + 1] as usize);
            flow.pipes.extend(net.adj[a..b].iter().map(|&(m, g)| (lf(m), g)));
            flow.pipe_start.push(flow.pipes.len() as u32);
        }
        flow.cond = vec![0.0; flow.pipes.len()];
        flow.pvol = vec![0.0; flow.pipes.len()];
        if !net.wells.is_empty() {
            flow.is_well = lists.owned_fn.iter().chain(&lists.ghost_fn).map(|n| net.wells.contains(n)).collect();
            for &n in lists.owned_fn.iter().chain(&lists.ghost_fn) {
                let (a, b) = (net.adj_start[n as usize] as usize, net.adj_start[n as usize + 1] as usize);
                let into = !net.wells.contains(&n);
                flow.well_pipe.extend(net.adj[a..b].iter().map(|&(m, _)| into && net.wells.contains(&m)));
            }
        }
        sc.fprimary = sc_ids
            .iter()
            .map(|&k| match net.of_sub.get(k as usize) {
                Some(&n) if n != crate::model::NONE => net.primary[n as usize] == k,
                _ => false,
            })
            .collect();
        sc.fnode = sc_ids
            .iter()
            .map(|&k| match net.of_sub.get(k as usize) {
                Some(&n) if n != crate::model::NONE => lf(n),
                _ => crate::model::NONE,
            })
            .collect();
        flow.by_global = (0..fn_ids.len() as u32).collect();
        flow.by_global.sort_unstable_by_key(|&l| fn_ids[l as usize]);
        flow.set_global(fn_ids, n_owned_fn);
        gp.set_global(gp_ids, n_owned_gp);
        zones.set_global(zone_ids, lists.owned_zones.len());
        sc.set_global(sc_ids, owned_sc.len());
        bodies.set_global(lists.owned_bodies.clone(), lists.owned_bodies.len());
        let mut sub = Subdomain {
            id,
            gp,
            zones,
            sc,
            bodies,
            flow,
            flow_time: state.flow_time,
            servo: state.servo,
            laws: model.joints.iter().map(|j| j.law).collect(),
            joint_k_max: (0..model.joints.len())
                .map(|j| {
                    let law = &model.joints[j].law;
                    let later =
                        model.stage_laws.iter().flatten().filter(|c| c.0 as usize == j).map(|c| c.1.kn().max(c.1.ks()));
                    // The fluid in a flow-carrying joint is a further normal spring of K_w/b per area.
                    let fluid = if model.joints[j].flow {
                        model.fluid.bulk_modulus / model.fluid.residual_aperture
                    } else {
                        0.0
                    };
                    later.fold(law.kn().max(law.ks()), f64::max) + fluid
                })
                .collect(),
            conductance: model.joints.iter().map(|j| j.conductance).collect(),
            thermal_time: state.thermal_time,
            settings: MechSettings {
                damping,
                dt: state.dt,
                gravity: model.gravity,
                elastic: model.elastic,
                thermal: model.thermal,
                dt_th: state.dt_th,
                mixed: physics & MIXED != 0,
                large_strain: physics & LARGE != 0,
                kinetic_bodies: true,
                fluid: model.fluid,
                heat_solver: model.heat_solver,
                second_round: false,
                kinetic_relaxation: false,
                reset_velocities: false,
                rkl_stages: 0,
            },
            step: state.step,
            time: state.time,
            physics,
            timers: Default::default(),
            thermal_iterations: 0,
            chunks: Vec::new(),
            pieces: Vec::new(),
            round: None,
        };
        // Scratch zeroed, for every declared column of the physics in use.
        for e in Entity::ALL {
            let dst = sub.set_mut(e);
            let n = dst.global().len();
            for (k, c) in dst.infos().iter().enumerate() {
                if c.has(SCRATCH) {
                    dst.column_mut(k).reset(if c.allocated(physics) { n } else { 0 });
                }
            }
        }
        let sc = &mut sub.sc;
        let mut k = 0;
        while k < sc.joint.len() {
            let j = sc.joint[k];
            let mut e = k + 1;
            while e < sc.joint.len() && sc.joint[e] == j && (e < sc.n_owned) == (k < sc.n_owned) {
                e += 1;
            }
            sc.batches.push((j, k as u32, e as u32));
            k = e;
        }
        // Gather lists for owned gridpoints, sorted by the contributor's global id: counted, filled in
        // local order, then each gridpoint's short list sorted in place (no per-gridpoint allocation).
        let (gp, zones, sc) = (&mut sub.gp, &sub.zones, &sub.sc);
        let n_owned = gp.n_owned;
        let owned = |g: u32| (g as usize) < n_owned;
        let mut zone_start = vec![0u32; n_owned + 1];
        for n in &zones.nodes {
            for &g in n.iter().filter(|&&g| owned(g)) {
                zone_start[g as usize + 1] += 1;
            }
        }
        let mut sc_start = vec![0u32; n_owned + 1];
        for i in 0..sc.node.len() {
            if owned(sc.node[i]) {
                sc_start[sc.node[i] as usize + 1] += 1;
            }
            for t in 0..3 {
                if sc.weight[i][t] != 0.0 && owned(sc.target[i][t]) {
                    sc_start[sc.target[i][t] as usize + 1] += 1;
                }
            }
        }
        for g in 0..n_owned {
            zone_start[g + 1] += zone_start[g];
            sc_start[g + 1] += sc_start[g];
        }
        let mut cursor: Vec<u32> = zone_start[..n_owned].to_vec();
        let mut zone_csr = vec![0u32; zone_start[n_owned] as usize];
        for (z, n) in zones.nodes.iter().enumerate() {
            for (c, &g) in n.iter().enumerate().filter(|(_, &g)| owned(g)) {
                zone_csr[cursor[g as usize] as usize] = (z * 4 + c) as u32;
                cursor[g as usize] += 1;
            }
        }
        cursor.copy_from_slice(&sc_start[..n_owned]);
        let mut sc_csr = vec![(0u32, 0.0f64); sc_start[n_owned] as usize];
        for i in 0..sc.node.len() {
            let mut put = |g: u32, f: f64| {
                sc_csr[cursor[g as usize] as usize] = (i as u32, f);
                cursor[g as usize] += 1;
            };
            if owned(sc.node[i]) {
                put(sc.node[i], 1.0);
            }
            for t in 0..3 {
                if sc.weight[i][t] != 0.0 && owned(sc.target[i][t]) {
                    put(sc.target[i][t], -sc.weight[i][t]);
                }
            }
        }
        drop(cursor);
        for g in 0..n_owned {
            let (a, b) = (zone_start[g] as usize, zone_start[g + 1] as usize);
            zone_csr[a..b].sort_unstable_by_key(|&e| (zones.global[(e / 4) as usize], e));
            let (a, b) = (sc_start[g] as usize, sc_start[g + 1] as usize);
            sc_csr[a..b]
                .sort_by(|x, y| sc.global[x.0 as usize].cmp(&sc.global[y.0 as usize]).then(x.1.total_cmp(&y.1)));
        }
        (gp.zone_start, gp.zone_csr, gp.sc_start, gp.sc_csr) = (zone_start, zone_csr, sc_start, sc_csr);
        let block_of_zone = |l: usize| model.zone_block(zones.global[l] as usize);
        let block_of_gp = |l: usize| model.gp_block(gp.global[l] as usize);
        sub.chunks = block_chunks(zones.n_owned, gp.n_owned, block_of_zone, block_of_gp);
        sub.stage(super::subdomain::PIECE_ZONES, physics & HEAT != 0);
        sub
    }
}
