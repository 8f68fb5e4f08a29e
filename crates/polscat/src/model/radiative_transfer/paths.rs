//! The incident side: paths traced once per angle of incidence, and the flights whose next
//! events they contribute (THEORY.md Sec. 13, "A path").

use super::*;
use rand_distr::Exp1;

/// A flight while its path is traced: where it starts, its direction, and the light it
/// carries (the path matrix, or for a depolarized path the intensity `s`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Flight {
    pub(super) z: f64,
    pub(super) k: Vec3,
    pub(super) basis: SpBasis,
    pub(super) w: Option<Mueller>,
    pub(super) s: f64,
    #[allow(dead_code)]
    pub(super) order: u32,
}

/// A flight carrying the full path matrix.
#[derive(Clone, Copy, Debug)]
pub(super) struct PolarizedFlight {
    pub(super) z: f64,
    pub(super) k: Vec3,
    pub(super) basis: SpBasis,
    pub(super) w: Mueller,
}

/// A flight of a depolarized path: its path matrix is `s · e₀ ⊗ row` (row of the path).
#[derive(Clone, Copy, Debug)]
pub(super) struct DepolarizedFlight {
    pub(super) z: f64,
    pub(super) k: Vec3,
    pub(super) basis: SpBasis,
    pub(super) s: f64,
}

/// The flights of one path, as index ranges into [`Paths`]' lists.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PathRecord {
    pub(super) polarized: (u32, u32),
    pub(super) depolarized: (u32, u32),
    /// The first row of `W` when the path was depolarized.
    pub(super) row: [f64; 4],
    /// The weight (times `row`) still inside after the last traced order, emitted as a
    /// diffuse source.
    pub(super) tail: f64,
}

/// The incident side of one angle of incidence: the flights of `samples` paths, traced
/// once and shared by every exit direction (THEORY.md Sec. 13, "A path").
#[derive(Clone, Debug)]
pub struct Paths {
    pub(super) theta_i: f64,
    pub(super) records: Vec<PathRecord>,
    pub(super) polarized: Vec<PolarizedFlight>,
    pub(super) depolarized: Vec<DepolarizedFlight>,
}

impl Paths {
    /// The angle of incidence (radians) the paths were traced for.
    pub fn theta_i(&self) -> f64 {
        self.theta_i
    }

    /// The number of paths.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether there are no paths.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Stored flights: (with the full path matrix, depolarized).
    pub fn flights(&self) -> (usize, usize) {
        (self.polarized.len(), self.depolarized.len())
    }

    /// The mean weight (incident intensity fraction) still inside after the last traced
    /// order, per path, for unpolarized incident light: what the diffuse tail emits.
    pub fn tail_weight(&self) -> f64 {
        self.records.iter().map(|r| r.tail * r.row[0]).sum::<f64>()
            / self.records.len().max(1) as f64
    }
}

/// One path's flights while it is traced.
#[derive(Default)]
pub(super) struct Traced {
    pub(super) polarized: Vec<PolarizedFlight>,
    pub(super) depolarized: Vec<DepolarizedFlight>,
    pub(super) row: [f64; 4],
    pub(super) tail: f64,
}

/// Russian roulette on a depolarized path's weight: `false` when the path ends.
#[inline]
pub(super) fn roulette(s: &mut f64, rng: &mut Pcg64) -> bool {
    if *s >= ROULETTE_WEIGHT {
        return true;
    }
    if rng.gen::<f64>() * ROULETTE_WEIGHT < *s {
        *s = ROULETTE_WEIGHT;
        true
    } else {
        false
    }
}

impl RadiativeTransfer {
    /// Traces the paths of angle of incidence `theta_i` (radians), in parallel, in order.
    pub fn trace_paths(&self, theta_i: f64) -> Paths {
        let k_i = Geometry {
            theta_i,
            theta_s: 0.0,
            phi_s: 0.0,
        }
        .k_incident();
        let b_i = SpBasis::of(&k_i);
        let facets = self.facets(&k_i, false, &[self.seed, 0x5f1f7, theta_i.to_bits()]);
        let traced: Vec<Traced> = (0..self.samples)
            .into_par_iter()
            .with_min_len(16)
            .map(|i| self.trace(i, theta_i, &k_i, &b_i, &facets))
            .collect();
        // Sized once: growing the lists flight by flight copies them again and again.
        let mut paths = Paths {
            theta_i,
            records: Vec::with_capacity(traced.len()),
            polarized: Vec::with_capacity(traced.iter().map(|t| t.polarized.len()).sum()),
            depolarized: Vec::with_capacity(traced.iter().map(|t| t.depolarized.len()).sum()),
        };
        for t in traced {
            let p0 = paths.polarized.len() as u32;
            paths.polarized.extend_from_slice(&t.polarized);
            let d0 = paths.depolarized.len() as u32;
            paths.depolarized.extend_from_slice(&t.depolarized);
            paths.records.push(PathRecord {
                polarized: (p0, paths.polarized.len() as u32),
                depolarized: (d0, paths.depolarized.len() as u32),
                row: t.row,
                tail: t.tail,
            });
        }
        paths
    }

    /// Whether the vertex of order `m` is kept.
    #[inline]
    pub(super) fn keeps(&self, m: u32) -> bool {
        m >= self.min_order && self.max_order.map_or(true, |x| m <= x)
    }

    /// Reflects the upward internal ray `k` at the interface (a facet drawn from the projected
    /// area it sees): the reflected direction, its basis, and the Mueller matrix of the
    /// internal reflection between the global bases (`None` when only `m00` is needed, which
    /// is returned beside it). Through a coated surface also the first row of the Mueller
    /// transmittance into the air in the global basis of `k` (with `polarized`): what leaves
    /// is then not all that is not reflected, since a film may absorb.
    #[allow(clippy::type_complexity)]
    #[inline]
    pub(super) fn reflect(
        &self,
        k: &Vec3,
        basis: &SpBasis,
        polarized: bool,
        rng: &mut Pcg64,
    ) -> (Vec3, SpBasis, Option<Mueller>, f64, Option<[f64; 4]>) {
        let normal = match self.slopes {
            None => Vec3::z(),
            Some(s) => normal_of_tilt(VisibleSlopes::exiting(s, k).sample(|| rng.gen::<f64>())),
        };
        let cos_i = k.dot(&normal).clamp(0.0, 1.0);
        let k_r = (k - normal * (2.0 * cos_i)).normalize();
        let b_r = SpBasis::of(&k_r);
        let f = self.binder_amplitudes(cos_i);
        let r00 = 0.5 * (f.r_s.norm_sqr() + f.r_p.norm_sqr());
        if !polarized {
            return (k_r, b_r, None, r00, None);
        }
        let (a, b) = facet_projections(k, basis, &k_r, &b_r, &normal);
        // The first row of M(J) depends on J only through J†J, which for the crossing is
        // T_s P_s + T_p P_p (P the projectors on the local s and p of k): the real Jones
        // matrix sqrt(T_s) A + sqrt(T_p) B has it.
        let transmitted = match &self.coated {
            Some(coated) => {
                let (t_s, t_p) = coated.internal_transmittance(cos_i);
                let m = mueller_of_real_jones(&(a * t_s.sqrt() + b * t_p.sqrt()));
                Some([m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(0, 3)]])
            }
            // Beyond the critical angle nothing crosses: exactly, rather than the rounding
            // left in 1 − |r|² (which would keep flights of weight ~1e-16).
            None if f.r_s.im != 0.0 || f.r_p.im != 0.0 => Some([0.0; 4]),
            None => None,
        };
        (
            k_r,
            b_r,
            Some(reflection_mueller(&a, &b, &f)),
            r00,
            transmitted,
        )
    }

    /// The binder-side reflection amplitudes at the local cosine `cos_i`: binder → air,
    /// relative index `1/n`, beyond the critical angle `|r| = 1` with a phase; the coated
    /// amplitudes beneath films.
    #[inline]
    pub(super) fn binder_amplitudes(&self, cos_i: f64) -> Fresnel {
        match &self.coated {
            None => fresnel_coefficients(cos_i, Complex::new(1.0 / self.n, 0.0)),
            Some(coated) => coated.amplitudes(Side::Binder, cos_i),
        }
    }

    /// The internal reflection of the upward ray `k` (basis `basis`) at the facet `normal`:
    /// the reflected direction, its basis, and the Mueller matrix between the global bases.
    pub(super) fn internal_reflection(
        &self,
        k: &Vec3,
        basis: &SpBasis,
        normal: &Vec3,
    ) -> (Vec3, SpBasis, Mueller) {
        let cos_i = k.dot(normal).clamp(0.0, 1.0);
        let k_r = (k - normal * (2.0 * cos_i)).normalize();
        let b_r = SpBasis::of(&k_r);
        let f = self.binder_amplitudes(cos_i);
        let (a, b) = facet_projections(k, basis, &k_r, &b_r, normal);
        (k_r, b_r, reflection_mueller(&a, &b, &f))
    }

    /// The light refracted in along `k_i` (basis `b_i`) through the facet `normal`: its
    /// internal direction, basis and the Mueller transmittance between the global bases;
    /// `None` when the refracted ray would point up.
    pub(super) fn enter(
        &self,
        k_i: &Vec3,
        b_i: &SpBasis,
        normal: &Vec3,
    ) -> Option<(Vec3, SpBasis, Mueller)> {
        let cos_i = (-k_i.dot(normal)).clamp(0.0, 1.0);
        let (k_t, cos_t) = RealInterface::new(self.n).refract(k_i, normal, cos_i);
        if k_t.z >= 0.0 {
            return None;
        }
        let k = k_t.normalize();
        let basis = SpBasis::of(&k);
        let t1 = self.crossing(k_i, b_i, &k, &basis, normal, cos_i, cos_t);
        Some((k, basis, t1))
    }

    /// A direction scattered from `k` with `cos θ` drawn from the phase function's `m00`
    /// and a uniform azimuth, and that `cos θ`, for unpolarized light, whose scattering
    /// needs no s/p basis: the azimuth is measured in the branchless orthonormal frame of
    /// Duff et al. (J. Comput. Graph. Tech. 6(1), 2017), its cosine and sine drawn by
    /// Marsaglia's polar rejection (no trigonometric call), and the unit length kept by one
    /// Newton step (`|k|² = 1 + ε` becomes `1 + O(ε²)`).
    #[inline]
    pub(super) fn scatter_unpolarized(&self, k: &Vec3, rng: &mut Pcg64) -> (Vec3, f64) {
        let cos_t = self.phase.sample_cos_theta(rng.gen::<f64>());
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (cos_p, sin_p) = unit_circle(rng);
        let sign = 1f64.copysign(k.z);
        let a = -1.0 / (sign + k.z);
        let b = k.x * k.y * a;
        let t1 = Vec3::new(1.0 + sign * k.x * k.x * a, sign * b, -sign * k.x);
        let t2 = Vec3::new(b, sign + k.y * k.y * a, -k.y);
        let v = k * cos_t + (t1 * cos_p + t2 * sin_p) * sin_t;
        (v * (1.5 - 0.5 * v.norm_squared()), cos_t)
    }

    /// A direction scattered from `k` (basis `basis`) with `cos θ` drawn from the phase
    /// function's `m00`, and that `cos θ`.
    #[inline]
    pub(super) fn scatter(&self, k: &Vec3, basis: &SpBasis, rng: &mut Pcg64) -> (Vec3, f64) {
        let cos_t = self.phase.sample_cos_theta(rng.gen::<f64>());
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (sin_p, cos_p) = (TAU * rng.gen::<f64>()).sin_cos();
        let k_new = (k * cos_t + (basis.s * cos_p + basis.p * sin_p) * sin_t).normalize();
        (k_new, cos_t)
    }

    /// A direction scattered from `k` drawn from the intensity that the light of the
    /// path's first column `W₀ = W[:, 0]` (unpolarized incident light) scatters into,
    /// `q(k') = [P(k → k') W₀]₀ / W₀₀`, with its basis, `P(k → k')` and `q`. Then
    /// `W ← ω P W / q` keeps `W₀₀ → ω W₀₀` exactly, and since `W` stays a realizable
    /// Mueller matrix times a positive number, `|W_ij| ≤ W₀₀`: the weights cannot grow with
    /// the order, as they do when directions follow `m00` alone (THEORY.md Sec. 13).
    ///
    /// `cos θ` is drawn from `m00` (the azimuth-average of `q`), the azimuth by rejection
    /// under the envelope `m00 (1 + |s|)`, `s` the polarized part of `W₀ / W₀₀`
    /// (`|[P s]₀ − m00| ≤ m00 |s|` for a realizable phase matrix): at least half the
    /// proposals are accepted. `∫ P₀ⱼ dΩ' = 0` for `j ≥ 1` (a phase matrix of randomly
    /// oriented particles), so `q` is normalized.
    #[inline]
    pub(super) fn scatter_polarized(
        &self,
        k: &Vec3,
        basis: &SpBasis,
        w: &Mueller,
        rng: &mut Pcg64,
    ) -> (Vec3, SpBasis, Mueller, f64) {
        let w00 = w[(0, 0)];
        let stokes = if w00 > 0.0 {
            Vector4::new(1.0, w[(1, 0)] / w00, w[(2, 0)] / w00, w[(3, 0)] / w00)
        } else {
            Vector4::new(1.0, 0.0, 0.0, 0.0)
        };
        let polarized = (stokes[1] * stokes[1] + stokes[2] * stokes[2] + stokes[3] * stokes[3])
            .sqrt()
            .min(1.0);
        loop {
            let (k_new, cos_t) = self.scatter(k, basis, rng);
            let b_new = SpBasis::of(&k_new);
            let p = self.phase_matrix(k, basis, &k_new, &b_new);
            let m00 = self.phase.density(cos_t);
            let q = (p.row(0) * stokes)[0];
            if rng.gen::<f64>() * m00 * (1.0 + polarized) <= q {
                return (k_new, b_new, p, q.max(1e-300));
            }
        }
    }

    /// Traces path `index` (THEORY.md Sec. 13, "A path"), storing the flights whose next
    /// events it contributes: each flight whose vertex is followed by light crossing the
    /// interface, weighted by the crossing's share, and every flight of order `max_order`
    /// (module docs, "Escape-weighted next events").
    pub(super) fn trace(
        &self,
        index: usize,
        theta_i: f64,
        k_i: &Vec3,
        b_i: &SpBasis,
        facets: &Facets,
    ) -> Traced {
        let mut out = Traced::default();
        let mut rng = stream(&[self.seed, 0x7a7e, theta_i.to_bits(), index as u64]);
        let (normal, weight) = facets.draw(index, &mut rng);
        if weight == 0.0 {
            return out;
        }
        let Some((mut k, mut basis, t1)) = self.enter(k_i, b_i, &normal) else {
            return out;
        };
        // The path matrix of the light travelling now, until the first vertex of order
        // above `polarized_orders` depolarizes it; from then on the light arriving at a
        // vertex has the intensity `s` (times the path's row) and the light leaving one the
        // Stokes vector `leaving`.
        let mut w = t1 * weight;
        // The entry's diattenuation: the first row of T₁ over its m00.
        let entry = [
            1.0,
            t1[(0, 1)] / t1[(0, 0)],
            t1[(0, 2)] / t1[(0, 0)],
            t1[(0, 3)] / t1[(0, 0)],
        ];
        let mut depolarized = false;
        let mut s = 0.0;
        let mut leaving = Vector4::<f64>::zeros();
        // For a depolarized path: the scattering that `leaving` is still to be computed from
        // (direction before it, cos θ), needed only if the light meets the interface before
        // the next vertex.
        let mut scattered: Option<(Vec3, f64)> = None;
        // Whether `basis` lags behind `k`: a depolarized path's steps draw directions
        // without it, and it is found again where it matters (the interface; the stored
        // flights find theirs in `store`).
        let mut stale = false;
        let mut z = 0.0;
        // The order of the vertex the current flight ends in.
        let mut m: u32 = 1;
        let tau = self.thickness;
        let last = self.max_order.unwrap_or(u32::MAX).min(self.traced_orders);
        let emits_tail = self.max_order.is_none() && self.lossless();
        // The flight whose vertex came last, while the light it sent on has not yet met
        // the interface or another vertex.
        let mut pending: Option<Flight> = None;
        // A flight length already drawn by the walk in depth alone, for the flight that
        // meets the interface.
        let mut drawn: Option<f64> = None;
        let in_depth = self.max_order.is_none() && self.thickness.is_infinite();
        loop {
            if m > last && !emits_tail {
                return out;
            }
            let flight = Flight {
                z,
                k,
                basis,
                w: if depolarized { None } else { Some(w) },
                s,
                order: m,
            };
            if m <= last && self.max_order == Some(m) && self.keeps(m) {
                self.store(&mut out, &flight, 1.0);
            }
            let ell = drawn.take().unwrap_or_else(|| rng.sample::<f64, _>(Exp1));
            let substrate = if k.z < 0.0 {
                let c = -k.z;
                if tau.is_finite() && z + ell * c >= tau {
                    z = tau;
                    true
                } else {
                    z += ell * c;
                    false
                }
            } else if ell * k.z >= z {
                // The interface from inside: the part transmitted leaves (counted by the
                // next events of the flight before); the reflected part flies on from z = 0.
                z = 0.0;
                let mut bounces = 0;
                while k.z > 0.0 {
                    if bounces == 64 {
                        return out;
                    }
                    if stale {
                        basis = SpBasis::of(&k);
                        stale = false;
                    }
                    let (k_r, b_r, mr, _, through) = self.reflect(&k, &basis, true, &mut rng);
                    let mr = mr.expect("asked for the full matrix");
                    let transmitted;
                    if let Some((k0, cos_t)) = scattered.take() {
                        leaving = self.phase_column(&k0, &SpBasis::of(&k0), &k, &basis)
                            * (s / self.phase.density(cos_t));
                    }
                    if depolarized {
                        let after = mr * leaving;
                        transmitted = match through {
                            None => leaving[0] - after[0],
                            Some(t) => (0..4).map(|j| t[j] * leaving[j]).sum(),
                        };
                        leaving = after;
                    } else {
                        let after = mr * w;
                        transmitted = match through {
                            None => w[(0, 0)] - after[(0, 0)],
                            Some(t) => (0..4).map(|j| t[j] * w[(j, 0)]).sum(),
                        };
                        w = after;
                    }
                    if let Some(p) = pending.take() {
                        // The first crossing after a vertex: what the flight's next events
                        // estimate in expectation (THEORY.md Sec. 13 step 2).
                        self.resolve(&mut out, &p, transmitted);
                    }
                    k = k_r;
                    basis = b_r;
                    bounces += 1;
                }
                if depolarized {
                    s = leaving[0];
                    if !roulette(&mut s, &mut rng) {
                        return out;
                    }
                    leaving *= s / leaving[0].max(1e-300);
                }
                continue;
            } else {
                z -= ell * k.z;
                false
            };
            // A vertex of order m: the light the pending flight sent on did not leave.
            pending = None;
            if !depolarized && m > self.polarized_orders {
                // The light arriving at a vertex of order above polarized_orders is taken as
                // unpolarized, and how its intensity depends on the incident polarization as
                // the entry's diattenuation alone: what the polarized orders added to the row
                // is a memory of the light's polarization inside, which those orders have
                // lost (module docs).
                let w00 = w[(0, 0)];
                out.row = [w00, w00 * entry[1], w00 * entry[2], w00 * entry[3]];
                if out.row[0] <= 0.0 {
                    return out;
                }
                depolarized = true;
                s = 1.0;
            }
            let arriving = Flight {
                w: if depolarized { None } else { Some(w) },
                s,
                ..flight
            };
            if m > last {
                // Light about to interact at an order beyond the traced ones: in a lossless
                // medium all of it eventually leaves (module docs).
                if depolarized {
                    out.tail = s;
                } else {
                    out.row = [w[(0, 0)], w[(0, 1)], w[(0, 2)], w[(0, 3)]];
                    out.tail = 1.0;
                }
                return out;
            }
            if self.max_order != Some(m) && self.keeps(m) {
                pending = Some(arriving);
            }
            if substrate {
                // A depolarizing Lambertian vertex of its own.
                if self.substrate == 0.0 {
                    return out;
                }
                if depolarized {
                    s *= self.substrate;
                    if !roulette(&mut s, &mut rng) {
                        return out;
                    }
                    leaving = Vector4::new(s, 0.0, 0.0, 0.0);
                    scattered = None;
                } else {
                    for col in 0..4 {
                        w[(0, col)] *= self.substrate;
                        for row in 1..4 {
                            w[(row, col)] = 0.0;
                        }
                    }
                }
                let u: f64 = rng.gen();
                let (cos_up, sin_up) = (u.sqrt(), (1.0 - u).sqrt());
                let (sp, cp) = (TAU * rng.gen::<f64>()).sin_cos();
                k = Vec3::new(sin_up * cp, sin_up * sp, cos_up);
                basis = SpBasis::of(&k);
                stale = false;
                m += 1;
                continue;
            }
            // Scatter at the vertex of order m.
            if depolarized && in_depth && m >= self.azimuth_orders && m >= self.min_order {
                let arriving_from = pending.map_or(z, |p| p.z);
                match self.walk_in_depth(z, arriving_from, k.z, s, m, last, &mut rng) {
                    Walk::Absorbed => return out,
                    Walk::Beyond { s: left } => {
                        if emits_tail {
                            out.tail = left;
                        }
                        return out;
                    }
                    Walk::Surfaces(w) => {
                        pending = Some(Flight {
                            z: w.from,
                            k: w.arriving,
                            basis: SpBasis::of(&w.arriving),
                            w: None,
                            s: w.s_arriving,
                            order: w.order,
                        });
                        z = w.z;
                        s = w.s;
                        m = w.order + 1;
                        scattered = Some((w.arriving, w.cos_t));
                        k = w.k;
                        stale = true;
                        drawn = Some(w.ell);
                        continue;
                    }
                }
            }
            if depolarized {
                let (k_new, cos_t) = self.scatter_unpolarized(&k, &mut rng);
                s *= self.albedo;
                if !roulette(&mut s, &mut rng) {
                    return out;
                }
                scattered = Some((k, cos_t));
                k = k_new;
                stale = true;
            } else {
                let (k_new, b_new, p, density) = self.scatter_polarized(&k, &basis, &w, &mut rng);
                w = p * w * (self.albedo / density);
                k = k_new;
                basis = b_new;
            }
            m += 1;
        }
    }

    /// Traces a depolarized path in depth alone (module docs) from its scattering at the
    /// vertex of order `m` at depth `z`, reached by a flight from depth `from` with direction
    /// cosine `kz` carrying weight `s`, until a flight meets the interface, the path is
    /// absorbed (Russian roulette), or it reaches an order beyond `last`. Each step is a
    /// scattering (`cos θ` from the phase function, the azimuth about the ray uniform, so
    /// the new direction cosine is `kz cos θ + sin θ sqrt(1 − kz²) cos φ`), the albedo and
    /// the roulette, and a flight of `Exp(1)` optical length. At the interface the two
    /// directions of the last scattering are made three-dimensional with a uniform azimuth,
    /// consistently with `cos θ` and `φ`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn walk_in_depth(
        &self,
        mut z: f64,
        mut from: f64,
        mut kz: f64,
        mut s: f64,
        mut m: u32,
        last: u32,
        rng: &mut Pcg64,
    ) -> Walk {
        loop {
            let s_arriving = s;
            let cos_t = self.phase.sample_cos_theta(rng.gen::<f64>());
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let (cos_p, sin_p) = unit_circle(rng);
            let rho = (1.0 - kz * kz).max(0.0).sqrt();
            let kz_new = (kz * cos_t + sin_t * rho * cos_p).clamp(-1.0, 1.0);
            s *= self.albedo;
            if !roulette(&mut s, rng) {
                return Walk::Absorbed;
            }
            let ell: f64 = rng.sample(Exp1);
            if kz_new > 0.0 && ell * kz_new >= z {
                let (ca, sa) = unit_circle(rng);
                let arriving = Vec3::new(rho * ca, rho * sa, kz);
                let e_h = Vec3::new(-kz * ca, -kz * sa, rho);
                let e_phi = Vec3::new(-sa, ca, 0.0);
                let k = (arriving * cos_t + (e_h * cos_p + e_phi * sin_p) * sin_t).normalize();
                return Walk::Surfaces(Surfacing {
                    from,
                    arriving,
                    s_arriving,
                    order: m,
                    z,
                    s,
                    cos_t,
                    k,
                    ell,
                });
            }
            if let Some(deep) = &self.deep {
                if kz_new < 0.0 && z <= deep.depth && z - ell * kz_new > deep.depth {
                    // The flight crosses the deep plane downward: the whole excursion
                    // beneath it is one draw of the half-space's return (module docs).
                    let (mu_out, returned) = deep.table.sample(-kz_new, rng.gen(), rng.gen());
                    s *= returned;
                    if !roulette(&mut s, rng) {
                        return Walk::Absorbed;
                    }
                    // The light comes back up across the plane and flies on afresh; with
                    // probability e^{−depth/μ} it would meet the interface straight from
                    // beneath the plane, which is dropped (module docs).
                    let ell_up: f64 = rng.sample(Exp1);
                    if ell_up * mu_out >= deep.depth {
                        return Walk::Absorbed;
                    }
                    from = deep.depth;
                    z = deep.depth - ell_up * mu_out;
                    kz = mu_out;
                    m += 1;
                    if m > last {
                        return Walk::Beyond { s };
                    }
                    continue;
                }
            }
            from = z;
            z -= ell * kz_new;
            kz = kz_new;
            m += 1;
            if m > last {
                return Walk::Beyond { s };
            }
        }
    }

    /// Stores a flight's next events scaled by `factor`.
    pub(super) fn store(&self, out: &mut Traced, f: &Flight, factor: f64) {
        match f.w {
            Some(w) => out.polarized.push(PolarizedFlight {
                z: f.z,
                k: f.k,
                basis: f.basis,
                w: w * factor,
            }),
            None => out.depolarized.push(DepolarizedFlight {
                z: f.z,
                k: f.k,
                basis: SpBasis::of(&f.k),
                s: f.s * factor,
            }),
        }
    }

    /// Stores the flight `f` whose vertex was followed by `transmitted` (of the light for
    /// unpolarized incidence, or of the path's row) crossing the interface, weighted by
    /// `transmitted / ε`, `ε` the flight's expected direct escape.
    pub(super) fn resolve(&self, out: &mut Traced, f: &Flight, transmitted: f64) {
        if transmitted <= 0.0 {
            return;
        }
        let (arriving, basis) = match f.w {
            Some(w) => (w.column(0).into_owned(), f.basis),
            None => (Vector4::new(f.s, 0.0, 0.0, 0.0), SpBasis::of(&f.k)),
        };
        let escape = self.escape_probability(f.z, &f.k, &basis, &arriving);
        if escape > 0.0 {
            self.store(out, f, transmitted / escape);
        }
    }
}

/// How a walk in depth alone ends ([`RadiativeTransfer::walk_in_depth`]).
pub(super) enum Walk {
    /// Russian roulette ended the path.
    Absorbed,
    /// The path reached an order beyond the traced ones, with weight `s`.
    Beyond {
        /// The weight still inside.
        s: f64,
    },
    /// The flight after a scattering meets the interface.
    Surfaces(Surfacing),
}

/// The scattering whose flight meets the interface, in three dimensions.
pub(super) struct Surfacing {
    /// The depth the flight arriving at the vertex started from.
    pub(super) from: f64,
    /// The arriving direction.
    pub(super) arriving: Vec3,
    /// The weight arriving at the vertex.
    pub(super) s_arriving: f64,
    /// The vertex's order.
    pub(super) order: u32,
    /// The vertex's depth.
    pub(super) z: f64,
    /// The weight leaving the vertex.
    pub(super) s: f64,
    /// The scattering angle's cosine.
    pub(super) cos_t: f64,
    /// The direction leaving the vertex.
    pub(super) k: Vec3,
    /// The optical length of the flight that meets the interface.
    pub(super) ell: f64,
}

/// The Mueller matrix of a reflection of amplitudes `f` with the facet projections `a`
/// (on the local s) and `b` (on the local p) between the global bases: real when neither
/// amplitude has a phase.
#[inline]
fn reflection_mueller(a: &RealJones, b: &RealJones, f: &Fresnel) -> Mueller {
    if f.r_s.im == 0.0 && f.r_p.im == 0.0 {
        mueller_of_real_jones(&(a * f.r_s.re + b * f.r_p.re))
    } else {
        let j: Jones =
            a.map(|x| Complex::new(x, 0.0)) * f.r_s + b.map(|x| Complex::new(x, 0.0)) * f.r_p;
        mueller_of_jones(&j)
    }
}

/// A uniform point `(cos φ, sin φ)` on the unit circle, by Marsaglia's polar rejection (no
/// trigonometric call): the angle of a uniform point of the unit disk, doubled.
#[inline]
pub(super) fn unit_circle(rng: &mut Pcg64) -> (f64, f64) {
    loop {
        let x = 2.0 * rng.gen::<f64>() - 1.0;
        let y = 2.0 * rng.gen::<f64>() - 1.0;
        let r2 = x * x + y * y;
        if r2 < 1.0 && r2 > 1e-12 {
            return ((x * x - y * y) / r2, 2.0 * x * y / r2);
        }
    }
}
