//! Pure constitutive kernels: joint laws and zone elasticity. No mesh, no halo, no files.

pub mod elastic;
pub mod joint;
