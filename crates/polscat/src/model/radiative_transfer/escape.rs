//! A flight's expected direct escape: the next-event weight integrated over the flight
//! ([`flight_escape`]) and over every exit direction (the quadrature of
//! [`RadiativeTransfer::escape_probability`]).

use super::*;

/// Nodes of the quadrature of a flight's direct escape in the internal direction cosine,
/// for a phase function no more peaked than Henyey–Greenstein with `|g| = 0.5`; more
/// peaked ones take proportionally more ([`quadrature_scale`]).
pub(super) const COSINES: usize = 10;

/// Nodes of that quadrature in the azimuth.
pub(super) const AZIMUTHS: usize = 12;

/// The nodes of the quadrature over upward internal directions of a flight's direct
/// escape ([`RadiativeTransfer::escape_probability`]), with the interface's transmittance.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct EscapeTable {
    pub(super) nodes: Vec<EscapeNode>,
    /// `2π ∫ (c′/π) e^{−τ/c′} τ₀(c′) dc′`: what leaves directly after a substrate vertex.
    pub(super) substrate_escape: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub(super) struct EscapeNode {
    /// The internal direction cosine `c′`.
    pub(super) c: f64,
    /// The quadrature weight in `c′`.
    pub(super) weight: f64,
    /// The first row `(τ₀, τ₁)` of the interface's power transmittance for internal light
    /// of direction cosine `c′` in its s/p basis (the `U`, `V` entries vanish by symmetry).
    pub(super) tau: [f64; 2],
    /// The directions and bases at the azimuths.
    pub(super) ring: Vec<(Vec3, SpBasis)>,
}

/// `(1 − e^{−x})/x`, 1 at `x = 0`, for `x ≥ 0`.
#[inline]
pub(super) fn phi(x: f64) -> f64 {
    if x < 1e-8 {
        1.0 - 0.5 * x
    } else {
        -(-x).exp_m1() / x
    }
}

/// The next-event weight of a flight, integrated over where along it the vertex lies:
/// `E = ∫₀^L e^{−ℓ} e^{−z(ℓ)/c₂} dℓ` for a flight from depth `z0` with direction cosine
/// `kz` (`z(ℓ) = z0 − ℓ kz`), ending at the interface (`kz > 0`, `L = z0/kz`) or at the
/// bottom of a layer of optical thickness `tau` (`kz < 0`, `L = (tau − z0)/|kz|`, infinite
/// for a half-space), and the probability `e^{−L}` that a downward flight reaches the
/// bottom times the substrate vertex's `e^{−τ/c₂}`.
///
/// Downward, `E = e^{−z0/c₂} L φ(aL)` with `a = 1 + |kz|/c₂`, `φ(x) = (1 − e^{−x})/x`
/// (`e^{−z0/c₂}/a` for `L = ∞`); upward, `E = L e^{−L min(1, r)} φ(|1 − r| L)`,
/// `r = kz/c₂`, a form with no overflow or cancellation whichever of `kz`, `c₂` is
/// larger. Both are at most `(1 + z0) e^{−z0}`: along the flight the integrand is at most
/// `min(e^{−ℓ}, e^{−z0})`, since `ℓ + z/c₂ ≥ ℓ kz + z = z0`.
#[inline]
pub fn flight_escape(z0: f64, kz: f64, c2: f64, tau: f64) -> (f64, f64) {
    if kz > 0.0 {
        if z0 <= 0.0 {
            return (0.0, 0.0);
        }
        let l = z0 / kz;
        let r = kz / c2;
        (l * (-l * r.min(1.0)).exp() * phi((1.0 - r).abs() * l), 0.0)
    } else {
        let c = -kz;
        let a = 1.0 + c / c2;
        let top = (-z0 / c2).exp();
        if tau.is_infinite() {
            return (top / a, 0.0);
        }
        let l = (tau - z0).max(0.0) / c;
        if l.is_infinite() {
            return (top / a, 0.0);
        }
        (top * l * phi(a * l), (-l - tau / c2).exp())
    }
}

/// The quadrature nodes of a flight's direct escape for binder index `n` under a smooth
/// (`slopes = None`) or rough surface, over a layer of optical thickness `tau`.
pub(super) fn escape_table(
    n: f64,
    slopes: Option<SlopeDistribution>,
    tau: f64,
    phase: &PhaseFunction,
) -> EscapeTable {
    let scale = quadrature_scale(phase);
    let cosines = (COSINES as f64 * scale).ceil() as usize;
    let azimuths = (AZIMUTHS as f64 * scale).ceil() as usize;
    let (x, wx) = legendre_nodes(cosines);
    let mut nodes = Vec::with_capacity(cosines);
    for (xi, wi) in x.iter().zip(&wx) {
        let u = 0.5 * (xi + 1.0);
        let (c, weight) = match slopes {
            // The air-side cosine μ: c′ = sqrt(1 − (1 − μ²)/n²), dc′ = μ dμ/(n² c′); the
            // transmittance vanishes beyond the critical angle (μ = 0).
            None if n > 1.0 => {
                let c = (1.0 - (1.0 - u * u) / (n * n)).sqrt();
                (c, 0.5 * wi * u / (n * n * c))
            }
            _ => (u, 0.5 * wi),
        };
        let tau_row = match slopes {
            None => {
                let f = fresnel_coefficients(c, Complex::new(1.0 / n, 0.0));
                let (rs, rp) = (f.r_s.norm_sqr(), f.r_p.norm_sqr());
                [1.0 - 0.5 * (rs + rp), -0.5 * (rs - rp)]
            }
            Some(s) => rough_transmittance(n, s, c),
        };
        let sin = (1.0 - c * c).max(0.0).sqrt();
        let ring = (0..azimuths)
            .map(|j| {
                let phi = TAU * j as f64 / azimuths as f64;
                let (sp, cp) = phi.sin_cos();
                let kp = Vec3::new(sin * cp, sin * sp, c);
                (kp, SpBasis::of(&kp))
            })
            .collect();
        nodes.push(EscapeNode {
            c,
            weight,
            tau: tau_row,
            ring,
        });
    }
    let substrate_escape = if tau.is_finite() {
        nodes
            .iter()
            .map(|nd| nd.weight * nd.c / PI * (-tau / nd.c).exp() * nd.tau[0])
            .sum::<f64>()
            * TAU
    } else {
        0.0
    };
    EscapeTable {
        nodes,
        substrate_escape,
    }
}

/// How many times [`COSINES`] and [`AZIMUTHS`] the escape quadrature of `phase` takes: the
/// width of a Henyey–Greenstein peak scales like `1 − |g|`; measured, the base nodes
/// integrate `|g| ≤ 0.5` to 1e-7 and this scaling `g = 0.8` likewise.
pub(super) fn quadrature_scale(phase: &PhaseFunction) -> f64 {
    (0.5 / (1.0 - phase.hg.g().abs())).max(1.0)
}

/// The first row `(τ₀, τ₁)` of the power transmittance of the rough interface for internal
/// light of direction cosine `c` (in its s/p basis), averaged over the facets that light
/// meets (projected-area density, as the traced paths draw them), by quadrature in polar
/// coordinates of the tilt: Gauss–Legendre in the slope, the trapezoidal rule in its azimuth.
pub(super) fn rough_transmittance(n: f64, slopes: SlopeDistribution, c: f64) -> [f64; 2] {
    let sin = (1.0 - c * c).max(0.0).sqrt();
    let k = Vec3::new(sin, 0.0, c);
    let b = SpBasis::of(&k);
    let visible = VisibleSlopes::exiting(slopes, &k);
    let z = visible.normalization();
    if z <= 0.0 {
        return [0.0, 0.0];
    }
    let s = slopes.rms();
    let extent = match slopes.family() {
        crate::slope::SlopeFamily::Gaussian => 7.0 * s,
        crate::slope::SlopeFamily::Exponential => 18.0 * s,
    };
    let (x, wx) = legendre_nodes(64);
    let alphas = 96;
    let mut acc = [0.0; 2];
    for (xi, wi) in x.iter().zip(&wx) {
        let zeta = 0.5 * extent * (xi + 1.0);
        let radial = slopes.density(zeta) * zeta * 0.5 * extent * wi;
        for j in 0..alphas {
            let (sa, ca) = (TAU * (j as f64 + 0.5) / alphas as f64).sin_cos();
            let tilt = [zeta * ca, zeta * sa];
            let facing = visible.projected_cosine(tilt);
            if facing <= 0.0 {
                continue;
            }
            let normal = normal_of_tilt(tilt);
            let cos_i = k.dot(&normal).clamp(0.0, 1.0);
            let f = fresnel_coefficients(cos_i, Complex::new(1.0 / n, 0.0));
            let (rs, rp) = (f.r_s.norm_sqr(), f.r_p.norm_sqr());
            // The facet's s direction against the ray's: the Q of the global basis is
            // Q cos 2ψ + U sin 2ψ in the local one.
            let cross = k.cross(&normal);
            let len = cross.norm();
            let cos2 = if len > 1e-12 {
                let sl = cross / len;
                let (cp, sp) = (sl.dot(&b.s), sl.dot(&b.p));
                cp * cp - sp * sp
            } else {
                1.0
            };
            let w = radial * facing * TAU / alphas as f64;
            acc[0] += w * (1.0 - 0.5 * (rs + rp));
            acc[1] += w * (-0.5 * (rs - rp) * cos2);
        }
    }
    [acc[0] / z, acc[1] / z]
}

impl RadiativeTransfer {
    pub(super) fn escape_table(&self) -> &EscapeTable {
        &self.escape
    }

    /// The expected intensity that leaves directly after the vertex of a flight from depth
    /// `z0` along `k` whose arriving light (for unpolarized incidence) has Stokes vector
    /// `arriving`: `ω ∫ E(z0, k_z, c′) [τ(c′) P(k → k′) arriving]₀ dΩ′` over upward
    /// internal directions `k′`, plus the substrate's `e^{−L} ρ_b arriving₀ ∫ (c′/π) e^{−τ/c′}
    /// τ₀(c′) dΩ′`; `τ(c′)` is the first row of the interface's transmittance for internal
    /// light of direction cosine `c′` (THEORY.md Sec. 13 step 2, integrated over the exit
    /// directions). By quadrature: Gauss–Legendre in `c′` (in the air-side cosine for the
    /// flat surface, whose transmittance vanishes beyond the critical angle) and the
    /// trapezoidal rule, exact for periodic integrands, in the azimuth.
    pub(super) fn escape_probability(
        &self,
        z0: f64,
        k: &Vec3,
        basis: &SpBasis,
        arriving: &Vector4<f64>,
    ) -> f64 {
        let table = self.escape_table();
        let unpolarized = arriving[1] == 0.0 && arriving[2] == 0.0 && arriving[3] == 0.0;
        let mut total = 0.0;
        for node in &table.nodes {
            let (escape, _) = flight_escape(z0, k.z, node.c, self.thickness);
            if escape <= 0.0 {
                continue;
            }
            let mut ring = 0.0;
            for &(kp, bp) in &node.ring {
                let out = if unpolarized {
                    self.phase_column(k, basis, &kp, &bp) * arriving[0]
                } else {
                    self.phase_matrix(k, basis, &kp, &bp) * arriving
                };
                ring += node.tau[0] * out[0] + node.tau[1] * out[1];
            }
            total += node.weight * escape * ring;
        }
        total *= self.albedo * TAU / table.nodes[0].ring.len() as f64;
        if self.thickness.is_finite() && k.z < 0.0 && self.substrate > 0.0 {
            let l = (self.thickness - z0).max(0.0) / -k.z;
            total += (-l).exp() * self.substrate * arriving[0] * table.substrate_escape;
        }
        total
    }
}
