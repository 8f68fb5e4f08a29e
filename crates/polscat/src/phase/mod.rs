//! Phase functions of pigment scattering inside the binder (THEORY.md Sec. 3).

use crate::polar::{
    mueller_of_jones, mueller_of_real_jones, Complex, Jones, Mueller, RealJones, SpBasis, Vec3,
};
use nalgebra::Vector4;
use std::f64::consts::PI;

/// The Henyey–Greenstein phase function, normalized to 1 over the sphere, with asymmetry
/// `g = ⟨cos θ⟩ ∈ (−1, 1)`:
/// `p(θ) = (1 − g²) / (4π (1 + g² − 2g cos θ)^{3/2})`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HenyeyGreenstein {
    g: f64,
}

/// The error of building a phase function.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("asymmetry g must satisfy -1 < g < 1, got {0}")]
pub struct PhaseError(pub f64);

impl HenyeyGreenstein {
    /// A Henyey–Greenstein phase function of asymmetry `g`.
    ///
    /// # Errors
    /// [`PhaseError`] unless `−1 < g < 1`.
    pub fn new(g: f64) -> Result<Self, PhaseError> {
        if g > -1.0 && g < 1.0 {
            Ok(HenyeyGreenstein { g })
        } else {
            Err(PhaseError(g))
        }
    }

    /// The asymmetry parameter.
    pub fn g(&self) -> f64 {
        self.g
    }

    /// `p(θ)` (sr⁻¹) at `cos θ`.
    #[inline]
    pub fn eval(&self, cos_theta: f64) -> f64 {
        let g = self.g;
        // 1 + g² − 2g cos θ as a sum of non-negative terms: near the peak of a strongly
        // asymmetric function (|g| → 1, cos θ → sign g) the direct form cancels to a few
        // significant digits.
        let d = if g >= 0.0 {
            (1.0 - g) * (1.0 - g) + 2.0 * g * (1.0 - cos_theta)
        } else {
            (1.0 + g) * (1.0 + g) - 2.0 * g * (1.0 + cos_theta)
        };
        (1.0 - g) * (1.0 + g) / (4.0 * PI * d * d.sqrt())
    }

    /// The `cos θ` drawn from `p(θ)` by inversion of its distribution function, for a
    /// uniform `u ∈ [0, 1]` (`u = 0` gives `cos θ = −1`, `u = 1` gives `+1`).
    #[inline]
    pub fn sample_cos_theta(&self, u: f64) -> f64 {
        let g = self.g;
        if g.abs() < 1e-6 {
            // The isotropic limit; the general form cancels catastrophically as g → 0.
            return (2.0 * u - 1.0).clamp(-1.0, 1.0);
        }
        let t = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        ((1.0 + g * g - t * t) / (2.0 * g)).clamp(-1.0, 1.0)
    }
}

/// The normalization of true Rayleigh scattering, `3/(8π)`: `P = (3/8π) M(diag(1, cos θ))`
/// has `m00 = 3(1 + cos²θ)/(16π)`, whose integral over the sphere is 1 (THEORY.md Sec. 3).
pub const RAYLEIGH_NORM: f64 = 3.0 / (8.0 * PI);

/// The Rayleigh phase function of unpolarized light, `3(1 + cos²θ)/(16π)` (sr⁻¹).
#[inline]
pub fn rayleigh_density(cos_theta: f64) -> f64 {
    RAYLEIGH_NORM * 0.5 * (1.0 + cos_theta * cos_theta)
}

/// The `cos θ` drawn from [`rayleigh_density`] for a uniform `u ∈ [0, 1]`, by inversion of
/// its distribution function `u = (μ³ + 3μ + 4)/8`: with `w = 4u − 2`, the real root of the
/// cubic is `μ = A − 1/A`, `A = ∛(w + sqrt(w² + 1))` (Cardano), taken for `|w|` and given
/// the sign of `w` so that no digits cancel.
#[inline]
pub fn rayleigh_sample_cos_theta(u: f64) -> f64 {
    let w = 4.0 * u - 2.0;
    let a = (w.abs() + (w * w + 1.0).sqrt()).cbrt();
    ((a - 1.0 / a).copysign(w)).clamp(-1.0, 1.0)
}

/// How pigment scattering treats polarization.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseKind {
    /// The paper's Eq. 7: Rayleigh–Gans polarization, Henyey–Greenstein intensity.
    RayleighHg,
    /// Henyey–Greenstein intensity, ideal depolarizer.
    Hg,
    /// True Rayleigh scattering, `(3/8π) M(diag(1, cos θ))` (THEORY.md Sec. 3): the
    /// small-particle limit, with no asymmetry parameter.
    Rayleigh,
}

impl PhaseKind {
    /// The model-file name.
    pub fn name(&self) -> &'static str {
        match self {
            PhaseKind::RayleighHg => "rayleigh-hg",
            PhaseKind::Hg => "hg",
            PhaseKind::Rayleigh => "rayleigh",
        }
    }

    /// Whether the kind has a Henyey–Greenstein intensity, i.e. takes an asymmetry `g`.
    pub fn has_asymmetry(&self) -> bool {
        !matches!(self, PhaseKind::Rayleigh)
    }

    /// Parses a model-file name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "rayleigh-hg" => Some(PhaseKind::RayleighHg),
            "hg" => Some(PhaseKind::Hg),
            "rayleigh" => Some(PhaseKind::Rayleigh),
            _ => None,
        }
    }
}

/// A phase function acting on polarization: the Mueller probability of scattering from
/// internal direction `k₁` to `k₂`, per steradian.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseFunction {
    /// Intensity part of [`PhaseKind::RayleighHg`] and [`PhaseKind::Hg`]; not used by
    /// [`PhaseKind::Rayleigh`] ([`PhaseFunction::rayleigh`] sets `g = 0`).
    pub hg: HenyeyGreenstein,
    /// Polarization behaviour.
    pub kind: PhaseKind,
}

impl PhaseFunction {
    /// True Rayleigh scattering (THEORY.md Sec. 3), [`PhaseKind::Rayleigh`].
    pub fn rayleigh() -> Self {
        PhaseFunction {
            hg: HenyeyGreenstein { g: 0.0 },
            kind: PhaseKind::Rayleigh,
        }
    }

    /// The probability density (sr⁻¹) of scattering unpolarized light through the angle of
    /// cosine `cos θ`: `m00` of the phase matrix, `p_HG` for the Henyey–Greenstein kinds and
    /// `3(1 + cos²θ)/(16π)` for Rayleigh. It integrates to 1 over the sphere.
    #[inline]
    pub fn density(&self, cos_theta: f64) -> f64 {
        match self.kind {
            PhaseKind::RayleighHg | PhaseKind::Hg => self.hg.eval(cos_theta),
            PhaseKind::Rayleigh => rayleigh_density(cos_theta),
        }
    }

    /// The `cos θ` of a scattering angle drawn from [`PhaseFunction::density`], for a
    /// uniform `u ∈ [0, 1]` (the azimuth about the incident direction is uniform).
    #[inline]
    pub fn sample_cos_theta(&self, u: f64) -> f64 {
        match self.kind {
            PhaseKind::RayleighHg | PhaseKind::Hg => self.hg.sample_cos_theta(u),
            PhaseKind::Rayleigh => rayleigh_sample_cos_theta(u),
        }
    }

    /// The (real) Jones matrix of Rayleigh–Gans scattering from `k₁` to `k₂` expressed
    /// between the s/p bases of the two rays, `R_out diag(1, cos θ) R_in`, together with
    /// `cos θ` — the one Rayleigh rotation every model uses. The scattering-plane basis is
    /// `ê = unit(k₁ × k₂)`, `π̂ = k × ê`; at `θ = 0` or `π` it takes `ê = ŝ₁`. `R_in` and
    /// `R_out` are the [rotators](crate::polar::rotator) from the s/p basis of `k₁` to `(ê, π̂₁)` and from
    /// `(ê, π̂₂)` to the s/p basis of `k₂`; with `(ŝ, p̂, k)` right-handed, `π̂·ŝ = −ê·p̂` and
    /// `π̂·p̂ = ê·ŝ`, so both follow from `ê`'s components in the two bases.
    #[inline]
    pub fn rayleigh_jones(k1: &Vec3, b1: &SpBasis, k2: &Vec3, b2: &SpBasis) -> (RealJones, f64) {
        let (cos_theta, [a, b, c, d]) = Self::scattering_plane(k1, b1, k2, b2);
        // R_out = [[c, −d], [d, c]] times diag(1, cos θ) R_in = [[a, b], [−b cos θ, a cos θ]].
        let (ic, id) = (-b * cos_theta, a * cos_theta);
        let j = RealJones::new(
            c * a + -d * ic,
            c * b + -d * id,
            d * a + c * ic,
            d * b + c * id,
        );
        (j, cos_theta)
    }

    /// `cos θ` and the components `(ê·ŝ₁, ê·p̂₁, ê·ŝ₂, ê·p̂₂)` of the scattering plane's
    /// normal `ê = unit(k₁ × k₂)` in the two rays' s/p bases (`ê = ŝ₁` at `θ = 0` or `π`):
    /// the rotations of [`PhaseFunction::rayleigh_jones`].
    #[inline]
    fn scattering_plane(k1: &Vec3, b1: &SpBasis, k2: &Vec3, b2: &SpBasis) -> (f64, [f64; 4]) {
        let cos_theta = k1.dot(k2).clamp(-1.0, 1.0);
        let cross = k1.cross(k2);
        let len = cross.norm();
        // Below ~1e-9 the cross product has lost its direction to rounding; any ê ⊥ k₁
        // is then valid.
        let e = if len > 1e-9 {
            cross * (1.0 / len)
        } else {
            b1.s
        };
        (
            cos_theta,
            [e.dot(&b1.s), e.dot(&b1.p), e.dot(&b2.s), e.dot(&b2.p)],
        )
    }

    /// The Mueller phase matrix (sr⁻¹) from `k₁` to `k₂` between their s/p bases.
    /// For [`PhaseKind::RayleighHg`] it is `p_HG · 2 M(J)/(1 + cos²θ)`, so unpolarized light
    /// scatters with probability `p_HG`; for [`PhaseKind::Hg`] only `m00 = p_HG`; for
    /// [`PhaseKind::Rayleigh`] `(3/8π) M(J)`.
    pub fn mueller(&self, k1: &Vec3, b1: &SpBasis, k2: &Vec3, b2: &SpBasis) -> Mueller {
        match self.kind {
            PhaseKind::RayleighHg => {
                let (j, c) = Self::rayleigh_jones(k1, b1, k2, b2);
                mueller_of_real_jones(&j) * (self.hg.eval(c) * 2.0 / (1.0 + c * c))
            }
            PhaseKind::Rayleigh => {
                let (j, _) = Self::rayleigh_jones(k1, b1, k2, b2);
                mueller_of_real_jones(&j) * RAYLEIGH_NORM
            }
            PhaseKind::Hg => {
                let mut m = Mueller::zeros();
                m[(0, 0)] = self.hg.eval(k1.dot(k2).clamp(-1.0, 1.0));
                m
            }
        }
    }

    /// [`PhaseFunction::mueller`] with retardance: the amplitude scattered in the
    /// scattering plane (along `π̂`) carries the phase factor `e^{iδ(θ)}` relative to the
    /// one perpendicular to it (along `ê`), `δ(θ) = δ₀ sin θ` — the Jones matrix
    /// `R_out diag(1, cos θ e^{iδ}) R_in` of [`PhaseFunction::rayleigh_jones`]. Grains
    /// larger than the wavelength scatter their two amplitudes with different phases; the
    /// phase difference must vanish forward and backward, where the scattering plane is
    /// undefined and the matrix must commute with rotations about the ray, which
    /// `sin θ` ensures. The first row and column (what unpolarized light scatters into,
    /// and the diattenuation) are those of `δ₀ = 0`, since `J†J` and `JJ†` do not see the
    /// phase; in the scattering plane the retardance moves `m22 = m33` into
    /// `m23 = −m32 = p · 2 cos θ sin δ/(1 + cos²θ)` (for rayleigh-hg). [`PhaseKind::Hg`]
    /// has no polarization to retard.
    pub fn mueller_retarding(
        &self,
        k1: &Vec3,
        b1: &SpBasis,
        k2: &Vec3,
        b2: &SpBasis,
        delta_max: f64,
    ) -> Mueller {
        if delta_max == 0.0 || self.kind == PhaseKind::Hg {
            return self.mueller(k1, b1, k2, b2);
        }
        // The factors of rayleigh_jones, with the in-plane amplitude cos θ made complex.
        let (c, [a, b, cc, d]) = Self::scattering_plane(k1, b1, k2, b2);
        let sin_t = (1.0 - c * c).max(0.0).sqrt();
        let gamma = Complex::from_polar(c, delta_max * sin_t);
        // R_out = [[cc, −d], [d, cc]]; diag(1, γ) R_in = [[a, b], [−b γ, a γ]].
        let re = |x: f64| Complex::new(x, 0.0);
        let (ic, id) = (gamma * -b, gamma * a);
        let jr: Jones = Jones::new(
            re(cc * a) - ic * d,
            re(cc * b) - id * d,
            re(d * a) + ic * cc,
            re(d * b) + id * cc,
        );
        let m = mueller_of_jones(&jr);
        match self.kind {
            PhaseKind::RayleighHg => m * (self.hg.eval(c) * 2.0 / (1.0 + c * c)),
            _ => m * RAYLEIGH_NORM,
        }
    }

    /// The first column of [`PhaseFunction::mueller`]: the Stokes vector (sr⁻¹, in the s/p
    /// basis of `k₂`) into which unpolarized light scatters from `k₁` to `k₂`, without the
    /// full matrix. Unpolarized light is unchanged by a rotation of its basis, so only
    /// `R_out` matters: with `ê = cos χ ŝ₂ + sin χ p̂₂` the scattering plane's normal, the
    /// column is `m00 (1, P cos 2χ, P sin 2χ, 0)`, `P = sin²θ/(1 + cos²θ)` the degree of
    /// polarization of Rayleigh–Gans scattering (THEORY.md Sec. 3). `b₁` is used only to
    /// fix `ê` at `θ = 0` or `π`, where `P = 0`.
    #[inline]
    pub fn first_column(&self, k1: &Vec3, b1: &SpBasis, k2: &Vec3, b2: &SpBasis) -> Vector4<f64> {
        let c = k1.dot(k2).clamp(-1.0, 1.0);
        let m00 = match self.kind {
            PhaseKind::RayleighHg | PhaseKind::Hg => self.hg.eval(c),
            PhaseKind::Rayleigh => rayleigh_density(c),
        };
        if self.kind == PhaseKind::Hg {
            return Vector4::new(m00, 0.0, 0.0, 0.0);
        }
        let cross = k1.cross(k2);
        let len = cross.norm();
        let e = if len > 1e-9 { cross / len } else { b1.s };
        let (es, ep) = (e.dot(&b2.s), e.dot(&b2.p));
        let c2 = c * c;
        let q = m00 * (1.0 - c2) / (1.0 + c2);
        Vector4::new(m00, q * (es * es - ep * ep), q * 2.0 * es * ep, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integrate_over_sphere(f: impl Fn(f64) -> f64) -> f64 {
        // ∫ f(cos θ) dΩ = 2π ∫₋₁¹ f(μ) dμ, midpoint rule.
        let m = 400_000;
        let h = 2.0 / m as f64;
        2.0 * PI
            * (0..m)
                .map(|i| f(-1.0 + (i as f64 + 0.5) * h) * h)
                .sum::<f64>()
    }

    #[test]
    fn henyey_greenstein_is_normalized_with_mean_cosine_g() {
        for g in [-0.9, -0.2, 0.0, 0.3, 0.8] {
            let hg = HenyeyGreenstein::new(g).unwrap();
            let norm = integrate_over_sphere(|mu| hg.eval(mu));
            let mean = integrate_over_sphere(|mu| mu * hg.eval(mu));
            assert!((norm - 1.0).abs() < 1e-6, "g={g}: {norm}");
            assert!((mean - g).abs() < 1e-6, "g={g}: {mean}");
        }
    }

    #[test]
    fn rayleigh_hg_scatters_unpolarized_light_with_hg_probability() {
        let hg = HenyeyGreenstein::new(0.4).unwrap();
        let phase = PhaseFunction {
            hg,
            kind: PhaseKind::RayleighHg,
        };
        let k1 = Vec3::new(0.3, 0.0, -0.95).normalize();
        let k2 = Vec3::new(-0.2, 0.5, 0.7).normalize();
        let m = phase.mueller(&k1, &SpBasis::of(&k1), &k2, &SpBasis::of(&k2));
        assert!((m[(0, 0)] - hg.eval(k1.dot(&k2))).abs() < 1e-15);
        // At 90° scattering Rayleigh light is fully polarized: m01/m00 = sin²θ/(1+cos²θ) in
        // the scattering-plane basis, and the degree of polarization of the first column is 1.
        let k3 = Vec3::new(0.0, 0.0, 1.0);
        let k4 = Vec3::new(1.0, 0.0, 0.0);
        let m = phase.mueller(&k3, &SpBasis::of(&k3), &k4, &SpBasis::of(&k4));
        let col = m.column(0);
        let dop = (col[1].powi(2) + col[2].powi(2) + col[3].powi(2)).sqrt() / col[0];
        assert!((dop - 1.0).abs() < 1e-12);
    }

    #[test]
    fn unpolarized_light_scatters_into_the_first_column_of_the_phase_matrix() {
        let hg = HenyeyGreenstein::new(0.6).unwrap();
        let k1 = Vec3::new(0.3, -0.2, -0.9).normalize();
        for kind in [PhaseKind::RayleighHg, PhaseKind::Hg, PhaseKind::Rayleigh] {
            let phase = PhaseFunction { hg, kind };
            for k2 in [
                Vec3::new(-0.2, 0.5, 0.7),
                Vec3::new(0.9, 0.1, 0.2),
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(0.3, -0.2, -0.9),
                Vec3::new(-0.3, 0.2, 0.9),
            ] {
                let k2 = k2.normalize();
                let (b1, b2) = (SpBasis::of(&k1), SpBasis::of(&k2));
                let full = phase.mueller(&k1, &b1, &k2, &b2).column(0).into_owned();
                let column = phase.first_column(&k1, &b1, &k2, &b2);
                assert!(
                    (full - column).amax() < 1e-14 * full[0],
                    "{kind:?} {k2:?}: {full:?} vs {column:?}"
                );
            }
        }
    }

    #[test]
    fn rayleigh_phase_matrix_is_normalized_to_one_over_the_sphere() {
        let phase = PhaseFunction::rayleigh();
        let norm = integrate_over_sphere(|mu| phase.density(mu));
        assert!((norm - 1.0).abs() < 1e-10, "{norm}");
        // ⟨cos θ⟩ = 0: Rayleigh scattering is symmetric fore and aft.
        let mean = integrate_over_sphere(|mu| mu * phase.density(mu));
        assert!(mean.abs() < 1e-10, "{mean}");
        // m00 of the full matrix is the density whatever the two rays' s/p bases.
        let k1 = Vec3::new(0.3, -0.2, -0.9).normalize();
        for k2 in [
            Vec3::new(-0.2, 0.5, 0.7),
            Vec3::new(0.9, 0.1, 0.2),
            Vec3::new(0.3, -0.2, -0.9),
            Vec3::new(-0.3, 0.2, 0.9),
        ] {
            let k2 = k2.normalize();
            let m = phase.mueller(&k1, &SpBasis::of(&k1), &k2, &SpBasis::of(&k2));
            let c = k1.dot(&k2);
            let expect = 3.0 * (1.0 + c * c) / (16.0 * PI);
            assert!(
                (m[(0, 0)] - expect).abs() < 1e-15,
                "{} vs {expect}",
                m[(0, 0)]
            );
        }
    }

    #[test]
    fn rayleigh_light_is_polarized_perpendicular_to_the_scattering_plane() {
        // Both rays in the xz plane: ŝ of each is ±ŷ, the normal of the scattering plane,
        // so the s/p bases are the scattering-plane bases up to signs. With Q = |E_s|² −
        // |E_p|² (THEORY.md Sec. 1) unpolarized light scatters with
        // m10/m00 = +sin²θ/(1 + cos²θ): fully s- (perpendicular-) polarized at θ = 90°.
        let phase = PhaseFunction::rayleigh();
        let k1 = Vec3::new(0.5f64.sqrt(), 0.0, -(0.5f64.sqrt()));
        for deg in [10.0f64, 45.0, 90.0, 120.0, 170.0] {
            // k₂ rotated from k₁ by θ about ŷ.
            let (s, c) = deg.to_radians().sin_cos();
            let k2 = Vec3::new(c * k1.x + s * k1.z, 0.0, -s * k1.x + c * k1.z);
            let m = phase.mueller(&k1, &SpBasis::of(&k1), &k2, &SpBasis::of(&k2));
            let ratio = m[(1, 0)] / m[(0, 0)];
            let expect = (1.0 - c * c) / (1.0 + c * c);
            assert!(
                (ratio - expect).abs() < 1e-13,
                "{deg}°: {ratio} vs {expect}"
            );
            assert!((m[(0, 1)] - m[(1, 0)]).abs() < 1e-16);
            assert!((m[(1, 1)] - m[(0, 0)]).abs() < 1e-16);
            let m22 = m[(2, 2)] / m[(0, 0)];
            assert!((m22.abs() - 2.0 * c.abs() / (1.0 + c * c)).abs() < 1e-13);
            assert!((m[(3, 3)] - m[(2, 2)]).abs() < 1e-16);
            if deg == 90.0 {
                assert!((ratio - 1.0).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn sampled_scattering_cosines_follow_the_distribution_functions() {
        // u = CDF(cos θ) for each kind: Rayleigh's (μ³ + 3μ + 4)/8, HG's closed form.
        let rayleigh = PhaseFunction::rayleigh();
        for i in 0..=1000 {
            let u = i as f64 / 1000.0;
            let mu = rayleigh.sample_cos_theta(u);
            let cdf = (mu * mu * mu + 3.0 * mu + 4.0) / 8.0;
            assert!((cdf - u).abs() < 1e-14, "u {u}: μ {mu}, cdf {cdf}");
        }
        for g in [-0.9, -0.3, 1e-9, 0.0, 0.5, 0.95] {
            let phase = PhaseFunction {
                hg: HenyeyGreenstein::new(g).unwrap(),
                kind: PhaseKind::Hg,
            };
            for i in 0..=200 {
                let u = i as f64 / 200.0;
                let mu = phase.sample_cos_theta(u);
                let cdf = if g == 0.0 || g.abs() < 1e-6 {
                    0.5 * (mu + 1.0)
                } else {
                    (1.0 - g * g) / (2.0 * g)
                        * (1.0 / (1.0 + g * g - 2.0 * g * mu).sqrt() - 1.0 / (1.0 + g))
                };
                assert!((cdf - u).abs() < 1e-9, "g {g} u {u}: μ {mu}, cdf {cdf}");
            }
        }
    }

    #[test]
    fn phase_names_round_trip() {
        for kind in [PhaseKind::RayleighHg, PhaseKind::Hg, PhaseKind::Rayleigh] {
            assert_eq!(PhaseKind::from_name(kind.name()), Some(kind));
        }
        assert!(!PhaseKind::Rayleigh.has_asymmetry());
        assert!(PhaseKind::Hg.has_asymmetry() && PhaseKind::RayleighHg.has_asymmetry());
    }

    #[test]
    fn asymmetry_outside_the_open_interval_is_rejected() {
        assert!(HenyeyGreenstein::new(1.0).is_err());
        assert!(HenyeyGreenstein::new(-1.0).is_err());
        assert!(HenyeyGreenstein::new(f64::NAN).is_err());
    }
}
