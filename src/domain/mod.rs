//! Subdomains and the transports that move halo data between them.
//!
//! Physics never sees threads or MPI: a stage works on one [`Subdomain`] and the [`Transport`] moves what
//! crosses subdomain boundaries — partial forces of shared gridpoints (reverse), positions and velocities of
//! ghosts (forward), and collective reductions. [`Serial`] is the one-subdomain transport; the threaded
//! transport (crossbeam channels) and the MPI one implement the same trait.

pub mod exact;
pub mod subdomain;

pub use subdomain::Subdomain;

use crate::physics::Unbalance;

/// Moves halo data and reduces scalars across subdomains.
pub trait Transport {
    /// Adds the partial forces that other subdomains computed for this subdomain's owned gridpoints.
    fn reverse_forces(&mut self, sub: &mut Subdomain);
    /// Refreshes the positions and velocities of this subdomain's ghost gridpoints.
    fn forward_kinematics(&mut self, sub: &mut Subdomain);
    /// Combines the unbalance measures of all subdomains.
    fn reduce_unbalance(&mut self, local: Unbalance) -> Unbalance;
    /// Sum of `x` over subdomains, added in subdomain order (deterministic).
    fn sum(&mut self, x: f64) -> f64;
    /// Minimum over subdomains.
    fn min(&mut self, x: f64) -> f64;
}

/// The transport of a model that is one subdomain: nothing crosses, reductions are the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct Serial;

impl Transport for Serial {
    fn reverse_forces(&mut self, _sub: &mut Subdomain) {}
    fn forward_kinematics(&mut self, _sub: &mut Subdomain) {}
    fn reduce_unbalance(&mut self, local: Unbalance) -> Unbalance {
        local
    }
    fn sum(&mut self, x: f64) -> f64 {
        x
    }
    fn min(&mut self, x: f64) -> f64 {
        x
    }
}
