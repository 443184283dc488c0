//! Linear isotropic elasticity of a zone (constant-strain tetrahedron), incremental form.
//!
//! `Δσ = λ·tr(Δε)·I + 2G·Δε` with `λ = K − 2G/3`; stresses in Pa, tension positive, stored as the six
//! components `[xx, yy, zz, xy, yz, zx]`. Thermal strain (eqs 3.17–3.19) enters later as `Δε − α_T·ΔT·I`.

/// Isotropic elastic constants (Pa).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Elastic {
    /// Bulk modulus K (Pa).
    pub bulk: f64,
    /// Shear modulus G (Pa).
    pub shear: f64,
}

impl Elastic {
    /// From Young's modulus E (Pa) and Poisson's ratio ν.
    pub fn from_young_poisson(e: f64, nu: f64) -> Self {
        Self { bulk: e / (3.0 * (1.0 - 2.0 * nu)), shear: e / (2.0 * (1.0 + nu)) }
    }

    /// Lamé's first parameter λ (Pa).
    pub fn lame(&self) -> f64 {
        self.bulk - 2.0 * self.shear / 3.0
    }

    /// P-wave modulus `K + 4G/3` (Pa), the stiffness of eq 2.9 and of the time-step estimate.
    pub fn p_modulus(&self) -> f64 {
        self.bulk + 4.0 * self.shear / 3.0
    }

    /// Adds the stress increment for the strain increment `de` (`[xx, yy, zz, xy, yz, zx]`, tensor shear).
    #[inline(always)]
    pub fn add_increment(&self, sigma: &mut [f64; 6], de: &[f64; 6]) {
        let l = self.lame() * (de[0] + de[1] + de[2]);
        let g2 = 2.0 * self.shear;
        sigma[0] += l + g2 * de[0];
        sigma[1] += l + g2 * de[1];
        sigma[2] += l + g2 * de[2];
        sigma[3] += g2 * de[3];
        sigma[4] += g2 * de[4];
        sigma[5] += g2 * de[5];
    }
}
