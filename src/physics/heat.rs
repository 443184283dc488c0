//! Heat conduction in deformable blocks and across closed joints, and the thermal strain of zones
//! (paper eqs 3.1–3.4 and 3.17–3.19; SPEC.md "Rock and fluids").
//!
//! Temperatures live at gridpoints, linear in each tetrahedron; the heat capacity `ρ_s·C_s·V/4` is lumped
//! at the corners. A zone sends the corner heat flow `q_i = −k^T·V·∇N_i·∇T` (W). A closed sub-contact
//! (not fully open with its faces apart) conducts `Q = h·A·(T_b − T_a)` into side a (W), with `h` the
//! joint's conductance (W/(m²·K); default `k^T/Δz_min`, one layer of the adjoining zones), and `−w_j·Q`
//! into side b's points. The fluid in a wet flow node gives `h_x·(T_f − T_a)` to side a and
//! `h_x·(T_f − T_b)` to side b's points of its primary sub-contact (`physics::fluid_heat`, eq 3.7; `h_x =
//! h·A`, non-negative weights, so the maximum principle below still holds with `T_f` among the
//! external values). Boundary conditions: held temperature, heat flux (W/m² into the rock) and
//! convection `h·(T_ext − T)` on boundary faces, shared a third to each triangle corner. Rigid blocks do
//! not conduct.
//!
//! Scheme: explicit (forward Euler) with its own automatic stable step `Δt = safety·min_i 2·C_i/K_i`,
//! where `K_i` is the Gershgorin row bound of the conduction matrix (zones, contacts, convection). We chose
//! explicit over an implicit faer solve because it runs unchanged on subdomains with the same halo
//! (temperatures ride the forward exchange) and stays bitwise independent of the subdomain count; its
//! step, `~ρC·h²/k` (minutes to hours for granite at decimetre zones), is short against the seasons of an
//! FTES cycle. "Steady" is when the unbalanced-heat ratio — the largest net heat flow into a free
//! gridpoint over the mean summed magnitude of the heat flows at each gridpoint — is below a limit.
//!
//! Discrete maximum principle: one step is `T_i' = (1 − Δt·K_ii/C_i)·T_i + Σ_j (−Δt·K_ij/C_i)·T_j` plus the
//! boundary sources, a convex combination of the old temperatures and the held/external values whenever
//! (a) every off-diagonal `K_ij ≤ 0` and (b) `Δt ≤ C_i/K_ii`. (b) holds: with (a) the Gershgorin bound is
//! `2·K_ii`, so the step above with `thermal.safety` ≤ 1 (default 0.8) is at most `C_i/K_ii`. Joint
//! conductances couple a point to the opposite face with non-negative barycentric weights, keeping (a). For the zones, (a) is the
//! condition that no tetrahedron has an obtuse dihedral angle (`K_ij = −k·l_ij·cot θ_ij/6`): the
//! structured zoning (`model::mesh`) makes rectangular cells into Kuhn orthoschemes, so on box-shaped
//! blocks no temperature leaves the range of the initial, held and external values (a test checks it to
//! 1e-9 K on a 20 K step). Cells with corner angles away from 90° (annulus sectors: 90 ± 180°/2n for n
//! sectors a quarter) and the refined centroid fans of non-hexahedral blocks leave small positive entries:
//! measured 0.15 mK below the initial temperature on a 20 K step on a 6-sector annulus (the former
//! 12-tetrahedra cells: 0.22 K there, 0.51 K in a box).
//!
//! Coupling (3DEC's staggered scheme): thermal steps change temperatures only; when the mechanics is
//! relaxed, each zone's temperature change since the last relaxation enters as the thermal strain
//! `α_T·ΔT·δ_ij`, i.e. the stress increment `−3K·α_T·ΔT·δ_ij` (tension positive: heating compresses a
//! constrained zone), and the mechanics is stepped to equilibrium. Temperatures in K.

use crate::domain::subdomain::{FlowFields, GridpointFields, SubContactFields, ZoneFields};
use crate::domain::{Subdomain, Transport};
use crate::laws::joint::flags;
use crate::model::NONE;
use crate::physics::Unbalance;

/// Corner heat flows of the zones `range` (W; owned zones of the chunk starting at `chunk`, a piece of
/// it, or ghost zones), staged like the corner forces (`ZoneFields::slot`).
pub fn compute_zone_heat(z: &mut ZoneFields, temp: &[f64], k: f64, chunk: usize, range: std::ops::Range<usize>) {
    for i in range {
        let n = z.nodes[i];
        let g = &z.grads(i);
        let mut gt = [0.0f64; 3];
        for c in 0..4 {
            let t = temp[n[c] as usize];
            gt[0] += t * g[c][0];
            gt[1] += t * g[c][1];
            gt[2] += t * g[c][2];
        }
        let kv = k * z.volume[i];
        let slot = z.slot(i, chunk);
        for c in 0..4 {
            z.heat[slot][c] = -kv * (g[c][0] * gt[0] + g[c][1] * gt[1] + g[c][2] * gt[2]);
        }
    }
}

/// Heat flows of every sub-contact (W): into side a, `h·A·(T_b − T_a)` across a closed joint plus the
/// fluid's `h_x·(T_f − T_a)`; into side b's points (`heat_b`, shared by the weights), the opposite of
/// the conduction plus the fluid's `h_x·(T_f − T_b)`. The fluid exchanges through the primary
/// sub-contact of each wet flow node (`physics::fluid_heat`, with the node's `hx` and `tf` of this step),
/// its face temperatures taken from `fluid` — the step's start, which the fluid's own step used, while the
/// conduction takes `temp` (the same array in the explicit step; a stage's temperatures in
/// `physics::rkl_heat`). Without `fluid`, only the conduction across the joints (the part linear in
/// `temp`, which the implicit scheme's matrix holds; the fluid's exchange stays in its right-hand side).
pub fn compute_contact_heat(
    sc: &mut SubContactFields,
    temp: &[f64],
    conductance: &[f64],
    fl: &FlowFields,
    fluid: Option<&[f64]>,
) {
    for k in 0..sc.node.len() {
        let h = conductance[sc.joint[k] as usize];
        let open = sc.state[k].now & flags::TENSION_OPEN != 0;
        let (ta, tb) = super::coupling::face_temperatures(sc, k, temp);
        let q = if open || h == 0.0 { 0.0 } else { h * sc.area[k] * (tb - ta) };
        let (mut qa, mut qb) = (q, -q);
        if let Some(face) = fluid.filter(|_| sc.fprimary[k]) {
            let n = sc.fnode[k] as usize;
            let hx = fl.hx[n];
            if hx > 0.0 {
                let (fa, fb) =
                    if std::ptr::eq(face, temp) { (ta, tb) } else { super::coupling::face_temperatures(sc, k, face) };
                qa += hx * (fl.tf[n] - fa);
                qb += hx * (fl.tf[n] - fb);
            }
        }
        sc.heat[k] = qa;
        sc.heat_b[k] = qb;
    }
}

/// `q` plus the staged zone flows and the sub-contact flows into gridpoint `g`, in gather order, and
/// (with `measure`) the sum of their magnitudes with `|q|`.
#[inline(always)]
pub(crate) fn sum_flows(
    gp: &GridpointFields,
    zh: &[f64],
    sc: &SubContactFields,
    g: usize,
    mut q: f64,
    measure: bool,
) -> (f64, f64) {
    let mut mag = if measure { q.abs() } else { 0.0 };
    for &e in &gp.stage_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize] {
        let c = zh[e as usize];
        q += c;
        if measure {
            mag += c.abs();
        }
    }
    for &(s, w) in &gp.sc_csr[gp.sc_start[g] as usize..gp.sc_start[g + 1] as usize] {
        // Side a has factor 1, side b's points minus their weight.
        let c = if w > 0.0 { sc.heat[s as usize] * w } else { -w * sc.heat_b[s as usize] };
        q += c;
        if measure {
            mag += c.abs();
        }
    }
    (q, mag)
}

/// The heat the boundary conditions give gridpoint `g` at temperature `t` (W): applied flux and
/// convection.
#[inline(always)]
pub(crate) fn boundary_heat(gp: &GridpointFields, g: usize, t: f64) -> f64 {
    gp.heat_load[g] + gp.conv_ht[g] - gp.conv_h[g] * t
}

/// Net heat flow of the owned gridpoints `range` of one block chunk (its zones' flows staged, indexed by
/// `stage_csr`), gathered in global-id order (W).
pub fn gather_heat(
    gp: &mut GridpointFields,
    zones: &ZoneFields,
    sc: &SubContactFields,
    measure: bool,
    range: std::ops::Range<usize>,
) {
    let zh = zones.heat.as_flattened();
    for g in range {
        let (q, mag) = sum_flows(gp, zh, sc, g, boundary_heat(gp, g, gp.temp[g]), measure);
        gp.heat[g] = q;
        if measure {
            gp.scale[g] = mag;
        }
    }
}

/// Forward-Euler update of the owned deformable gridpoints `range`, and the heat the boundary conditions
/// gave (`heat_bc`): the applied flux and convection at a free point; at a held point, what holding it
/// took beyond the flows of the zones, the joints and the fluid.
pub fn integrate_temperature(
    gp: &mut GridpointFields,
    range: std::ops::Range<usize>,
    dt: f64,
    measure: bool,
    ub: &mut Unbalance,
) {
    for g in range {
        if gp.body[g] != NONE {
            continue;
        }
        let boundary = boundary_heat(gp, g, gp.temp[g]);
        if gp.tfix[g] {
            let t = gp.tfix_val[g];
            gp.heat_bc[g] += gp.capacity[g] * (t - gp.temp[g]) - dt * (gp.heat[g] - boundary);
            gp.temp[g] = t;
            continue;
        }
        gp.heat_bc[g] += dt * boundary;
        gp.temp[g] += dt * gp.heat[g] / gp.capacity[g];
        if measure {
            ub.max = ub.max.max(gp.heat[g].abs());
            ub.scale_sum.add(gp.scale[g]);
            ub.count += 1;
        }
    }
}

/// One thermal step: contact heat, ghost zones, then block by block zone heat, gather and update; then
/// the forward halo (temperatures of ghosts). With `measure`, this subdomain's part of the heat unbalance.
pub fn thermal_step<T: Transport + ?Sized>(sub: &mut Subdomain, transport: &mut T, measure: bool) -> Unbalance {
    let dt = sub.settings.dt_th;
    let k = sub.settings.thermal.conductivity;
    let mut ub = Unbalance::default();
    compute_contact_heat(&mut sub.sc, &sub.gp.temp, &sub.conductance, &sub.flow, Some(&sub.gp.temp));
    let (n_owned, nz) = (sub.zones.n_owned, sub.zones.nodes.len());
    compute_zone_heat(&mut sub.zones, &sub.gp.temp, k, n_owned, n_owned..nz);
    for (chunk, zr, gr) in sub.pieces.iter().cloned() {
        compute_zone_heat(&mut sub.zones, &sub.gp.temp, k, chunk, zr.clone());
        gather_heat(&mut sub.gp, &sub.zones, &sub.sc, measure, gr.clone());
        integrate_temperature(&mut sub.gp, gr, dt, measure, &mut ub);
    }
    transport.exchange(sub, crate::physics::TEMPERATURE);
    sub.step += 1;
    sub.thermal_time += dt;
    ub
}

/// Gershgorin row bounds `K_i` (W/K) of the owned gridpoints, summed in gather order (deterministic).
pub(crate) fn row_bounds(sub: &Subdomain, out: &mut Vec<f64>) {
    let k = sub.settings.thermal.conductivity;
    let gp = &sub.gp;
    out.clear();
    for g in 0..gp.n_owned {
        let mut r = gp.conv_h[g];
        for &e in &gp.zone_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize] {
            let (z, c) = ((e / 4) as usize, (e % 4) as usize);
            let gr = &sub.zones.grads(z);
            let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let sum: f64 = gr.iter().map(norm).sum();
            r += k * sub.zones.volume[z] * norm(&gr[c]) * sum;
        }
        for &(s, w) in &gp.sc_csr[gp.sc_start[g] as usize..gp.sc_start[g + 1] as usize] {
            let s = s as usize;
            let h = sub.conductance[sub.sc.joint[s] as usize];
            r += 2.0 * h * sub.sc.area[s] * w.abs();
            let n = sub.sc.fnode[s] as usize;
            if sub.sc.fprimary[s] && sub.flow.is_well.get(n) != Some(&true) {
                // The fluid's exchange, at most h·A of the node (none at a well's).
                r += sub.settings.fluid.heat_transfer * sub.flow.area[n] * w.abs();
            }
        }
        out.push(r);
    }
}

/// This subdomain's stable thermal step (s, infinite when nothing conducts) and, for capacity scaling,
/// its part of the sum and count of the gridpoint steps.
pub fn local_thermal_step(sub: &Subdomain, safety: f64) -> (f64, crate::domain::ExactSum, f64) {
    let mut rows = Vec::new();
    row_bounds(sub, &mut rows);
    let mut dt = f64::INFINITY;
    let mut sum = crate::domain::ExactSum::default();
    let mut n = 0.0;
    for g in 0..sub.gp.n_owned {
        if sub.gp.body[g] != NONE || rows[g] <= 0.0 || sub.gp.tfix[g] {
            continue;
        }
        let d = 2.0 * sub.gp.capacity[g] / rows[g];
        dt = dt.min(d);
        sum.add(d);
        n += 1.0;
    }
    (safety * dt, sum, n)
}

/// The thermal step of a thermal stage: the exact minimum over subdomains of their stable steps (times
/// `thermal.safety`), or with `thermal.capacity_scaling` the mean of every gridpoint's own step
/// (capacities then raised to be stable at it); with the implicit and RKL2 schemes that times
/// `thermal.step_factor`, at most `thermal.safety` times the fluid exchange's limit
/// (`implicit_heat::exchange_limit`). `None` when nothing conducts. Every subdomain calls it (one or two
/// reductions).
pub fn stage_thermal_step<T: Transport + ?Sized>(sub: &mut Subdomain, transport: &mut T) -> Option<f64> {
    let (safety, capacity_scaling) = (sub.settings.heat_solver.safety, sub.settings.heat_solver.capacity_scaling);
    let (dt_local, sum, n) = local_thermal_step(sub, safety);
    let mut r =
        crate::domain::Reduction { max: if dt_local.is_finite() { 1.0 / dt_local } else { 0.0 }, ..Default::default() };
    r.sums[0] = sum;
    r.sums[1].add(n);
    transport.reduce(&mut r);
    if r.max <= 0.0 {
        return None;
    }
    let mut dt = 1.0 / r.max;
    if capacity_scaling {
        // Every gridpoint stable at the mean of their own steps: far fewer steps to a steady state.
        dt = safety * r.sums[0].value() / r.sums[1].value().max(1.0);
        scale_capacities(sub, dt, safety);
    }
    let solver = sub.settings.heat_solver;
    if solver.scheme != crate::scenario::ThermalScheme::Explicit {
        // A multiple of the stable step, within the lagged fluid exchange's own limit.
        let limit = super::implicit_heat::exchange_limit(sub);
        let mut r =
            crate::domain::Reduction { max: if limit.is_finite() { 1.0 / limit } else { 0.0 }, ..Default::default() };
        transport.reduce(&mut r);
        dt = match solver.step {
            Some(step) => step.max(dt),
            None => dt * solver.step_factor,
        };
        if r.max > 0.0 {
            dt = dt.min(safety / r.max);
        }
    }
    Some(dt)
}

/// Capacity scaling: raises every owned capacity so that the gridpoint is stable at `dt`.
pub fn scale_capacities(sub: &mut Subdomain, dt: f64, safety: f64) {
    let mut rows = Vec::new();
    row_bounds(sub, &mut rows);
    for g in 0..sub.gp.n_owned {
        let need = rows[g] * dt / (2.0 * safety);
        if need > sub.gp.capacity[g] {
            sub.gp.capacity[g] = need;
        }
    }
}

/// Largest temperature change of a zone (K, by its corner mean) since its thermal strain was last
/// applied, over this subdomain's zones: what sizes the increments of [`apply_thermal_strain`].
pub fn largest_pending_change(sub: &Subdomain) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..sub.zones.nodes.len() {
        let n = sub.zones.nodes[i];
        let t = 0.25
            * (sub.gp.temp[n[0] as usize]
                + sub.gp.temp[n[1] as usize]
                + sub.gp.temp[n[2] as usize]
                + sub.gp.temp[n[3] as usize]);
        m = m.max((t - sub.zones.t_ref[i]).abs());
    }
    m
}

/// Applies the thermal strain of every local zone (owned and ghost, so that ghost copies stay equal):
/// `σ_ii −= 3K·α_T·ΔT`, with `ΔT` the part `1/parts` of `T_zone − T_ref` (`T_zone` the mean of the corner
/// temperatures), then `T_ref += ΔT` (`T_ref = T_zone` exactly when `parts = 1`). Called with
/// `parts = n, n − 1, …, 1`, each followed by a relaxation, it enters the strain in n equal increments
/// (issue 10: at once, the dynamic transient of a large increment breaks joints that the static field
/// leaves intact). With the mixed discretisation, ΔT goes through the same nodal averaging as the
/// volumetric strain (volume-weighted at the gridpoints, then the corner mean), so that the thermal and the
/// mechanical volumetric strains of a zone stay consistent.
pub fn apply_thermal_strain<T: Transport + ?Sized>(sub: &mut Subdomain, transport: &mut T, parts: u64) {
    let c = 3.0 * sub.settings.elastic.bulk * sub.settings.thermal.expansion;
    let nz = sub.zones.nodes.len();
    let mixed = sub.settings.mixed;
    for i in 0..nz {
        let n = sub.zones.nodes[i];
        let t = 0.25
            * (sub.gp.temp[n[0] as usize]
                + sub.gp.temp[n[1] as usize]
                + sub.gp.temp[n[2] as usize]
                + sub.gp.temp[n[3] as usize]);
        let (d, t_ref) = if parts <= 1 {
            (t - sub.zones.t_ref[i], t)
        } else {
            let d = (t - sub.zones.t_ref[i]) / parts as f64;
            (d, sub.zones.t_ref[i] + d)
        };
        sub.zones.t_ref[i] = t_ref;
        if mixed {
            // The strain scratch (allocated with the mixed discretisation only) holds ΔT, its trace
            // 3·ΔT for the nodal averaging below.
            sub.zones.de[i] = [d, d, d, 0.0, 0.0, 0.0];
        } else {
            let s = &mut sub.zones.stress[i];
            s[0] -= c * d;
            s[1] -= c * d;
            s[2] -= c * d;
        }
    }
    if !mixed {
        return;
    }
    let n_owned = sub.gp.n_owned;
    crate::physics::zones::nodal_volumetric(&mut sub.gp, &sub.zones, 0..n_owned);
    transport.exchange(sub, crate::physics::NODAL_STRAIN);
    for i in 0..nz {
        let n = sub.zones.nodes[i];
        let ev = &sub.gp.ev;
        let d = (ev[n[0] as usize] + ev[n[1] as usize] + ev[n[2] as usize] + ev[n[3] as usize]) / 12.0;
        let s = &mut sub.zones.stress[i];
        s[0] -= c * d;
        s[1] -= c * d;
        s[2] -= c * d;
    }
}
