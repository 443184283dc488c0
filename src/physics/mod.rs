//! The stages of a mechanical step, each one module; [`step`] lists them in order.

pub mod contacts;
pub mod integrate;
pub mod timestep;
pub mod zones;

use crate::domain::subdomain::Subdomain;
use crate::domain::Transport;
pub use integrate::Unbalance;
use std::time::Instant;

/// Wall seconds spent in each stage of the step, accumulated (scratch, not state).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct StageTimes {
    /// Zone forces.
    pub zones: f64,
    /// Contact forces.
    pub contacts: f64,
    /// Halo exchanges (reverse and forward).
    pub halo: f64,
    /// Gather and integration.
    pub motion: f64,
}

/// One explicit step: zone forces, contact forces, reverse halo (partial forces of shared gridpoints),
/// gather and integrate, forward halo (kinematics of ghosts). With `measure`, returns the unbalance
/// (reduced over subdomains by the transport).
pub fn step<T: Transport>(sub: &mut Subdomain, transport: &mut T, measure: bool) -> Unbalance {
    let dt = sub.settings.dt;
    let t0 = Instant::now();
    zones::compute_zone_forces(&mut sub.zones, &sub.gp.v, &sub.settings.elastic, dt);
    let t1 = Instant::now();
    contacts::compute_contact_forces(&mut sub.sc, &sub.laws, &sub.gp.v, dt);
    let t2 = Instant::now();
    transport.reverse_forces(sub);
    let t3 = Instant::now();
    let gravity = sub.settings.gravity;
    let mut scale = std::mem::take(&mut sub.gp.scale);
    integrate::gather_forces(
        &mut sub.gp,
        &sub.zones,
        &sub.sc,
        gravity,
        measure,
        &mut scale,
    );
    let measured = if measure {
        Some(scale.as_slice())
    } else {
        None
    };
    let ub = integrate::integrate(
        &mut sub.gp,
        &mut sub.bodies,
        sub.settings.damping,
        dt,
        gravity,
        measured,
    );
    sub.gp.scale = scale;
    let t4 = Instant::now();
    transport.forward_kinematics(sub);
    let t5 = Instant::now();
    let tm = &mut sub.timers;
    tm.zones += (t1 - t0).as_secs_f64();
    tm.contacts += (t2 - t1).as_secs_f64();
    tm.halo += (t3 - t2).as_secs_f64() + (t5 - t4).as_secs_f64();
    tm.motion += (t4 - t3).as_secs_f64();
    sub.step += 1;
    sub.time += dt;
    if measure {
        transport.reduce_unbalance(ub)
    } else {
        ub
    }
}
