//! The stages of a mechanical step, each one module; [`step`] lists them in order.

pub mod contacts;
pub mod coupling;
pub mod flow;
pub mod fluid_heat;
pub mod heat;
pub mod implicit_heat;
pub mod integrate;
#[cfg(target_arch = "x86_64")]
pub mod lanes;
pub mod loads;
pub mod rkl_heat;
pub mod timestep;
pub mod zones;

use crate::domain::subdomain::Subdomain;
use crate::domain::subdomain::{GridpointFields, ZoneFields};
use crate::domain::{Entity, Fields, Transport};
pub use integrate::Unbalance;
use std::time::Instant;

/// What a mechanical step refreshes at the ghosts: positions and velocities.
pub const KINEMATICS: Fields = Fields::of(Entity::Gridpoint, GridpointFields::COLUMNS, &["x", "v"]);
/// What a thermal step refreshes at the ghosts.
pub const TEMPERATURE: Fields = Fields::of(Entity::Gridpoint, GridpointFields::COLUMNS, &["temp"]);
/// The nodal volumetric means of the mixed discretisation.
pub const NODAL_STRAIN: Fields = Fields::of(Entity::Gridpoint, GridpointFields::COLUMNS, &["ev"]);

/// The fields of the probe round ([`StageTimes::second_round`](crate::domain::timers::StageTimes::second_round)): the forward round's and the temperature.
pub const SECOND_ROUND: Fields = Fields::of(Entity::Gridpoint, GridpointFields::COLUMNS, &["x", "v", "temp"]);

/// The contact forces on side a from the stored tractions and the current fluid pressures (and, with
/// large strain, the current frames): [`contacts::refresh_contact_forces`] on the subdomain.
pub fn refresh_contact_forces(sub: &mut Subdomain) {
    let x = sub.settings.large_strain.then_some(sub.gp.x.as_slice());
    contacts::refresh_contact_forces(&mut sub.sc, x, &sub.flow.p);
}

/// One explicit step: ghost zones; then block by block the owned zones' forces, the gather into that
/// block's gridpoints (with the contact forces of the previous step's end) and their integration (with a
/// force round, `domain::forces`, no ghost zone: the owned zones piece by piece, the round's message,
/// then the late gridpoints); rigid bodies; forward halo (kinematics of ghosts); then the joint laws on
/// the motion just made, which give the contact forces of the next step. Every force is computed from the velocities of the previous half
/// step, so the block order changes nothing but cache use. With `measure`, returns this subdomain's part of the unbalance; the
/// caller reduces it across subdomains.
pub fn step<T: Transport + ?Sized>(sub: &mut Subdomain, transport: &mut T, measure: bool) -> Unbalance {
    let dt = sub.settings.dt;
    let (alpha, gravity, elastic) = (sub.settings.damping, sub.settings.gravity, sub.settings.elastic);
    let reset = std::mem::take(&mut sub.settings.reset_velocities);
    let mut ub = Unbalance::default();
    let t1 = Instant::now();
    let (n_owned_zones, nz) = (sub.zones.n_owned, sub.zones.nodes.len());
    if sub.settings.mixed {
        // Strains of every zone, nodal volumetric means at owned gridpoints, those of ghosts from
        // their owners, then the mixed stress update block by block.
        zones::compute_strains(&mut sub.zones, &sub.gp.v, dt, 0..nz);
        let n_owned_gp = sub.gp.n_owned;
        zones::nodal_volumetric(&mut sub.gp, &sub.zones, 0..n_owned_gp);
        transport.exchange(sub, NODAL_STRAIN);
        zones::apply_mixed_strains(&mut sub.zones, &sub.gp.ev, &elastic, n_owned_zones, n_owned_zones..nz);
        for (chunk, zr, gr) in sub.pieces.iter().cloned() {
            zones::apply_mixed_strains(&mut sub.zones, &sub.gp.ev, &elastic, chunk, zr.clone());
            integrate::gather_forces(&mut sub.gp, &sub.zones, &sub.sc, gravity, measure, gr.clone());
            integrate::integrate_gridpoints(&mut sub.gp, gr, alpha, dt, measure, reset, &mut ub);
        }
    } else {
        let large = sub.settings.large_strain;
        let zone_forces = |z: &mut ZoneFields, gp: &GridpointFields, chunk: usize, range: std::ops::Range<usize>| {
            if large {
                zones::zone_forces_large(z, &gp.x, &gp.v, &elastic, dt, chunk, range);
            } else {
                zones::compute_zone_forces(z, &gp.v, &elastic, dt, chunk, range);
            }
        };
        if let Some(round) = sub.round.take() {
            // The ghost zones' forces come from their owners: each piece copies out of the ring what
            // must outlive it and moves its gridpoints but the late ones, which wait for the message.
            let mut next = 0;
            for (p, (chunk, zr, _)) in sub.pieces.iter().cloned().enumerate() {
                zone_forces(&mut sub.zones, &sub.gp, chunk, zr.clone());
                next = round.copy_out(&mut sub.zones, chunk, zr.end, next);
                for gr in round.early(p).iter().cloned() {
                    integrate::gather_forces(&mut sub.gp, &sub.zones, &sub.sc, gravity, measure, gr.clone());
                    integrate::integrate_gridpoints(&mut sub.gp, gr, alpha, dt, measure, reset, &mut ub);
                }
            }
            let t = Instant::now();
            transport.exchange_zone_forces(sub);
            sub.timers.force_round += t.elapsed().as_secs_f64();
            integrate::gather_late(&mut sub.gp, &sub.zones, &sub.sc, gravity, measure, &round);
            for gr in round.late.iter().cloned() {
                integrate::integrate_gridpoints(&mut sub.gp, gr, alpha, dt, measure, reset, &mut ub);
            }
            sub.round = Some(round);
        } else {
            zone_forces(&mut sub.zones, &sub.gp, n_owned_zones, n_owned_zones..nz);
            sub.timers.ghost_zones += t1.elapsed().as_secs_f64();
            for (chunk, zr, gr) in sub.pieces.iter().cloned() {
                zone_forces(&mut sub.zones, &sub.gp, chunk, zr);
                integrate::gather_forces(&mut sub.gp, &sub.zones, &sub.sc, gravity, measure, gr.clone());
                integrate::integrate_gridpoints(&mut sub.gp, gr, alpha, dt, measure, reset, &mut ub);
            }
        }
    }
    let kinetic = sub.settings.kinetic_bodies;
    integrate::integrate_bodies(&mut sub.gp, &mut sub.bodies, alpha, dt, gravity, measure, kinetic, &mut ub);
    let t2 = Instant::now();
    transport.exchange(sub, KINEMATICS);
    let t3 = Instant::now();
    let x = sub.settings.large_strain.then_some(sub.gp.x.as_slice());
    contacts::compute_contact_forces(&mut sub.sc, &sub.laws, &sub.gp.v, x, &sub.flow.p, dt);
    let t4 = Instant::now();
    let tm = &mut sub.timers;
    tm.contacts += (t4 - t3).as_secs_f64();
    tm.blocks += (t2 - t1).as_secs_f64();
    tm.halo += (t3 - t2).as_secs_f64();
    if sub.settings.second_round {
        // Values the ghosts already hold: the state is unchanged, only the round is paid for.
        let t5 = Instant::now();
        transport.exchange(sub, SECOND_ROUND);
        sub.timers.second_round += t5.elapsed().as_secs_f64();
    }
    sub.step += 1;
    sub.time += dt;
    ub
}

/// One thermal step (thermal stages; the conduction explicit, implicit or RKL2 by `thermal.scheme`). In a
/// model with a flow network — every subdomain holds all its nodes — the fluid first runs over the step:
/// pressures by backward Euler (`flow::implicit_flow_step`),
/// the fluid heat with its exchange to the faces (`fluid_heat::fluid_heat`), the contact forces rebuilt
/// with the new pressures; then the rock conducts (`heat::thermal_step`), taking the exchange the fluid
/// left in `flow.hx`. A flow failure is returned beside the unbalance (the same on every subdomain); the
/// rock's step is taken in any case, so every subdomain keeps to the same sequence of exchanges.
pub fn thermal_step(
    sub: &mut Subdomain,
    transport: &mut dyn Transport,
    measure: bool,
) -> (Unbalance, Result<(), crate::error::Failure>) {
    let mut result = Ok(());
    if !sub.flow.global.is_empty() {
        let dt = sub.settings.dt_th;
        let t0 = Instant::now();
        result = flow::implicit_flow_step(sub, transport, dt, true).map(|_| ());
        let t1 = Instant::now();
        sub.timers.flow += t1.duration_since(t0).as_secs_f64();
        if result.is_ok() {
            fluid_heat::fluid_heat(&mut sub.flow, &sub.settings.fluid, dt, true);
            sub.timers.fluid_heat += t1.elapsed().as_secs_f64();
        }
        refresh_contact_forces(sub);
    }
    let t2 = Instant::now();
    let ub = match sub.settings.heat_solver.scheme {
        crate::scenario::ThermalScheme::Explicit => heat::thermal_step(sub, transport, measure),
        crate::scenario::ThermalScheme::Implicit => {
            let (ub, iterations) = implicit_heat::implicit_thermal_step(sub, transport, measure);
            sub.thermal_iterations += iterations;
            ub
        }
        crate::scenario::ThermalScheme::Rkl2 => rkl_heat::rkl_thermal_step(sub, transport, measure),
    };
    sub.timers.conduction += t2.elapsed().as_secs_f64();
    (ub, result)
}

/// One hydro-mechanical step (hydro stages, the staggered scheme of `physics::flow`): a mechanical step
/// with the fluid pressures on the joints, then the flow over `interval` seconds of fluid time and, in a
/// run with heat, the heat the fluid carries over it (no exchange with the rock); then the contact forces
/// rebuilt with the new pressures (what a restart from that point rebuilds too). The fluid clock advances
/// only when the flow succeeded; a failure is returned beside the unbalance.
pub fn hydro_step(
    sub: &mut Subdomain,
    transport: &mut dyn Transport,
    interval: f64,
    measure: bool,
) -> (Unbalance, Result<(), crate::error::Failure>) {
    let ub = step(sub, transport, measure);
    let heat = sub.physics & crate::domain::columns::HEAT != 0;
    let t0 = Instant::now();
    let result = match sub.settings.fluid.scheme {
        crate::scenario::FlowScheme::Explicit => flow::flow_interval(sub, transport, interval, heat),
        crate::scenario::FlowScheme::Implicit => flow::implicit_flow_step(sub, transport, interval, false),
    }
    .map(|_| ());
    let t1 = Instant::now();
    sub.timers.flow += t1.duration_since(t0).as_secs_f64();
    if result.is_ok() {
        if heat {
            fluid_heat::fluid_heat(&mut sub.flow, &sub.settings.fluid, interval, false);
            sub.timers.fluid_heat += t1.elapsed().as_secs_f64();
        }
        sub.flow_time += interval;
    }
    refresh_contact_forces(sub);
    (ub, result)
}
