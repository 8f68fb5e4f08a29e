//! The binder surface in the adding–doubling solution: its internal reflection on the
//! nodes, and the facet rules of the entry and the exits (module docs of [`super`]).

use super::medium::{direction, operator};
use super::{a_block, Modes, Nodes, FACET_NODES};
use crate::model::radiative_transfer::RadiativeTransfer;
use crate::polar::fresnel::legendre_nodes;
use crate::polar::{Mueller, SpBasis, Vec3};
use crate::slope::{normal_of_tilt, SmoothVisibleSlopes, VisibleSlopes};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// The Fourier integrals `(Ĉ_m, Ŝ_m)` of a kernel, every mode.
type Integrals = Vec<(Mueller, Mueller)>;

/// The facets of one ray by a tensor Gauss–Legendre rule in the two uniforms of the smooth
/// map of their projected-area density: unit normals and weights (the weights sum to 1
/// up to the rule's error).
fn facet_rule(visible: VisibleSlopes) -> Vec<(Vec3, f64)> {
    let map = SmoothVisibleSlopes::new(visible);
    let (x, w) = legendre_nodes(FACET_NODES);
    let mut out = Vec::with_capacity(FACET_NODES * FACET_NODES);
    for (x0, w0) in x.iter().zip(&w) {
        for (x1, w1) in x.iter().zip(&w) {
            let (tilt, weight) = map.sample([0.5 * (x0 + 1.0), 0.5 * (x1 + 1.0)]);
            let weight = weight * 0.25 * w0 * w1;
            if weight > 0.0 {
                out.push((normal_of_tilt(tilt), weight));
            }
        }
    }
    out
}

impl RadiativeTransfer {
    /// The light the entry facets refract in at the angle of incidence `theta_i`: for each
    /// facet, its weight, the internal direction and the Mueller transmittance from the
    /// incident s/p basis to that direction's (one facet beneath a flat surface).
    pub(in crate::model::radiative_transfer) fn entry_facets(
        &self,
        theta_i: f64,
    ) -> Vec<(f64, Vec3, Mueller)> {
        let k_i = crate::geometry::Geometry {
            theta_i,
            theta_s: 0.0,
            phi_s: 0.0,
        }
        .k_incident();
        let b_i = SpBasis::of(&k_i);
        let facets = match self.slopes {
            None => vec![(Vec3::z(), 1.0)],
            Some(s) => facet_rule(VisibleSlopes::incident(s, &k_i)),
        };
        facets
            .into_iter()
            .filter_map(|(normal, weight)| {
                let (k, _, t1) = self.enter(&k_i, &b_i, &normal)?;
                Some((weight, k, t1))
            })
            .collect()
    }

    /// The exits towards `k_s` (basis `b_s`): for each exit facet, its weight, the internal
    /// direction it refracts into `k_s` and its Mueller transmittance binder → air.
    pub(in crate::model::radiative_transfer) fn exit_facets(
        &self,
        k_s: &Vec3,
        b_s: &SpBasis,
    ) -> Vec<(f64, Vec3, Mueller)> {
        let facets = match self.slopes {
            None => vec![(Vec3::z(), 1.0)],
            Some(s) => facet_rule(VisibleSlopes::exiting(s, k_s)),
        };
        facets
            .into_iter()
            .filter_map(|(normal, weight)| {
                let e = self.exit(&normal, k_s, b_s)?;
                Some((weight, e.k, e.t))
            })
            .collect()
    }

    /// The internal reflection `ρ_eff` on the nodes in every mode (an operator from the
    /// upward radiance to the downward one, quadrature weights included): Fresnel's
    /// binder-side reflection on the diagonal beneath a flat surface; beneath a rough one
    /// the facet-reflection kernel, each column scaled to the exact facet average of the
    /// reflectance, with what a facet reflects upward meeting the surface again.
    pub(in crate::model::radiative_transfer) fn internal_reflection_modes(
        &self,
        nodes: &Nodes,
        modes: &Modes,
    ) -> Vec<DMatrix<f64>> {
        let n = nodes.len();
        let Some(slopes) = self.slopes else {
            let mut rho = DMatrix::zeros(4 * n, 4 * n);
            for (i, &mu) in nodes.mu.iter().enumerate() {
                let k = direction(mu, 0.0, true);
                let (_, _, f) = self.internal_reflection(&k, &SpBasis::of(&k), &Vec3::z());
                let even = a_block(&f, &Mueller::zeros());
                rho.view_mut((4 * i, 4 * i), (4, 4)).copy_from(&even);
            }
            return vec![rho; modes.count()];
        };
        // Per upward node j: the kernel's Fourier integrals into every down (0) and up (1)
        // node, and its scale to the exact reflectance.
        let columns: Vec<(Vec<[Integrals; 2]>, f64)> = (0..n)
            .into_par_iter()
            .map(|j| {
                let k = direction(nodes.mu[j], 0.0, true);
                let b = SpBasis::of(&k);
                let visible = VisibleSlopes::exiting(slopes, &k);
                let z = visible.normalization();
                let kernels: Vec<[Integrals; 2]> = (0..n)
                    .map(|i| {
                        std::array::from_fn(|up| {
                            modes.analyse(|phi| {
                                self.reflection_kernel(
                                    &k,
                                    &b,
                                    &visible,
                                    z,
                                    nodes.mu[i],
                                    phi,
                                    up == 1,
                                )
                            })
                        })
                    })
                    .collect();
                let discrete: f64 = (0..n)
                    .map(|i| {
                        nodes.mu[i]
                            * nodes.w[i]
                            * (kernels[i][0][0].0[(0, 0)] + kernels[i][1][0].0[(0, 0)])
                    })
                    .sum();
                let exact: f64 = facet_rule(visible)
                    .iter()
                    .map(|(normal, w)| w * self.internal_reflection(&k, &b, normal).2[(0, 0)])
                    .sum();
                let scale = if discrete > 0.0 {
                    exact / discrete
                } else {
                    0.0
                };
                (kernels, scale)
            })
            .collect();
        let dim = 4 * n;
        let id = DMatrix::<f64>::identity(dim, dim);
        (0..modes.count())
            .into_par_iter()
            .map(|m| {
                let part = |up: usize| {
                    operator(nodes, |i, j| {
                        let (c, s) = &columns[j].0[i][up][m];
                        a_block(c, s) * columns[j].1
                    })
                };
                let (down, up) = (part(0), part(1));
                // ρ↓ (1 − ρ↑)⁻¹ = ((1 − ρ↑)ᵀ \ ρ↓ᵀ)ᵀ.
                (&id - &up)
                    .transpose()
                    .lu()
                    .solve(&down.transpose())
                    .expect("reflections of reflections converge")
                    .transpose()
            })
            .collect()
    }

    /// The internal reflection kernel from the upward `k` (basis `b`, facets `visible` of
    /// normalization `z`) into the direction of polar cosine `mu` at azimuth `phi`, downward
    /// or (`up`) upward again: the facet that mirrors one into the other, its projected-area
    /// density per solid angle of the reflected direction, `1/μ` (radiance per unit flux)
    /// and its Mueller reflectance.
    #[allow(clippy::too_many_arguments)]
    fn reflection_kernel(
        &self,
        k: &Vec3,
        b: &SpBasis,
        visible: &VisibleSlopes,
        z: f64,
        mu: f64,
        phi: f64,
        up: bool,
    ) -> Mueller {
        let k_r = direction(mu, phi, up);
        let h = k - k_r;
        if h.z <= 1e-12 {
            return Mueller::zeros();
        }
        let normal = h.normalize();
        let cos_i = k.dot(&normal);
        if cos_i <= 0.0 {
            return Mueller::zeros();
        }
        let tilt = [normal.x / normal.z, normal.y / normal.z];
        // Per d²t, then per dω_n (cos³θn), then per dω_r (1/(4 cos ι)).
        let density = visible.density(tilt, z) / (normal.z.powi(3) * 4.0 * cos_i);
        let (_, _, f) = self.internal_reflection(k, b, &normal);
        f * (density / mu)
    }
}
