//! The stages of a mechanical step, each one module; [`step`] lists them in order.

pub mod contacts;
pub mod integrate;
pub mod timestep;
pub mod zones;

use crate::domain::subdomain::Subdomain;
use crate::domain::Transport;
pub use integrate::Unbalance;

/// One explicit step: zone forces, contact forces, reverse halo (partial forces of shared gridpoints),
/// gather and integrate, forward halo (kinematics of ghosts). With `measure`, returns the unbalance
/// (reduced over subdomains by the transport).
pub fn step<T: Transport>(sub: &mut Subdomain, transport: &mut T, measure: bool) -> Unbalance {
    let dt = sub.settings.dt;
    zones::compute_zone_forces(&mut sub.zones, &sub.gp.v, &sub.settings.elastic, dt);
    contacts::compute_contact_forces(&mut sub.sc, &sub.laws, &sub.gp.v, dt);
    transport.reverse_forces(sub);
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
    let ub = integrate::integrate(
        &mut sub.gp,
        &mut sub.bodies,
        sub.settings.damping,
        dt,
        gravity,
        if measure { Some(&scale) } else { None },
    );
    sub.gp.scale = scale;
    transport.forward_kinematics(sub);
    sub.step += 1;
    sub.time += dt;
    if measure {
        transport.reduce_unbalance(ub)
    } else {
        ub
    }
}
