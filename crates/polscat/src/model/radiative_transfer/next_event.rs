//! The exit side: the next events of the stored flights towards one scattered direction,
//! through its exit facets, and the estimate with its standard errors.

use super::paths::PathRecord;
use super::*;

/// The per-replicate randomization of one side's Sobol points (dimensions `dim`, `dim + 1`).
pub(super) struct Scramble {
    pub(super) dim: usize,
    pub(super) seeds: Vec<[u32; 2]>,
}

impl Scramble {
    pub(super) fn new(key: &[u64], dim: usize) -> Self {
        let mut rng = stream(key);
        Scramble {
            dim,
            seeds: (0..REPLICATES).map(|_| [rng.gen(), rng.gen()]).collect(),
        }
    }

    /// The uniforms of path `index`: point `index / R` under replicate `index mod R`'s scramble.
    #[inline]
    pub(super) fn point(&self, index: usize) -> [f64; 2] {
        let (rep, q) = (index % REPLICATES, (index / REPLICATES) as u32);
        let s = self.seeds[rep];
        [
            owen_uniform(sobol_bits(q, self.dim).reverse_bits(), s[0]),
            owen_uniform(sobol_bits(q, self.dim + 1).reverse_bits(), s[1]),
        ]
    }
}

/// How the facets of one side are drawn.
pub(super) enum Facets {
    /// The flat surface.
    Smooth,
    /// Exactly, by rejection, from the side's stream.
    Independent(VisibleSlopes),
    /// Quasi-random points through the smooth weighted map.
    Sobol(Box<SmoothVisibleSlopes>, Scramble),
}

impl Facets {
    /// The facet normal of path `index` and its importance weight.
    #[inline]
    pub(super) fn draw(&self, index: usize, rng: &mut Pcg64) -> (Vec3, f64) {
        match self {
            Facets::Smooth => (Vec3::z(), 1.0),
            Facets::Independent(v) => (normal_of_tilt(v.sample(|| rng.gen::<f64>())), 1.0),
            Facets::Sobol(smooth, scramble) => {
                let (tilt, w) = smooth.sample(scramble.point(index));
                (normal_of_tilt(tilt), w)
            }
        }
    }
}

/// An exit crossing: the internal direction that leaves along `k_s`, its basis, the Mueller
/// transmittance binder → air between the global s/p bases, and `c₂`.
pub(super) struct Exit {
    pub(super) k: Vec3,
    pub(super) basis: SpBasis,
    pub(super) t: Mueller,
    pub(super) c2: f64,
}

impl RadiativeTransfer {
    /// The exit crossing through the facet `normal` for the scattered direction `k_s`
    /// (THEORY.md Sec. 9 step 3); `None` when its internal direction points down.
    #[inline]
    pub(super) fn exit(&self, normal: &Vec3, k_s: &Vec3, b_s: &SpBasis) -> Option<Exit> {
        let n = self.n;
        let cos_a = k_s.dot(normal).clamp(0.0, 1.0);
        let surface = RealInterface::new(n);
        let (back, cos_b) = surface.refract(&-k_s, normal, cos_a);
        if back.z >= 0.0 {
            return None;
        }
        let k = -back.normalize();
        let basis = SpBasis::of(&k);
        let (a_s, a_p) = surface.power_transmission(cos_a, cos_b);
        let t = mueller_of_real_jones(&crossing_jones(&k, &basis, k_s, b_s, normal, a_s, a_p));
        Some(Exit {
            k,
            basis,
            t,
            c2: k.z,
        })
    }

    /// `Σ` over the flights of one path of their next events towards the exit `e`, before
    /// the exit transmittance and the `1/(n² c₂)` (THEORY.md Sec. 13 step 2).
    #[inline]
    pub(super) fn path_sum(&self, paths: &Paths, record: &PathRecord, e: &Exit) -> Mueller {
        let c2 = e.c2;
        let tau = self.thickness;
        let lambert = self.substrate / PI * c2;
        let mut sum = Mueller::zeros();
        for f in &paths.polarized[record.polarized.0 as usize..record.polarized.1 as usize] {
            let (escape, bottom) = flight_escape(f.z, f.k.z, c2, tau);
            if escape > 0.0 {
                let p = self.phase_matrix(&f.k, &f.basis, &e.k, &e.basis);
                sum += p * f.w * (self.albedo * escape);
            }
            if bottom > 0.0 && lambert > 0.0 {
                let x = lambert * bottom;
                for col in 0..4 {
                    sum[(0, col)] += x * f.w[(0, col)];
                }
            }
        }
        let (d0, d1) = record.depolarized;
        if d1 > d0 || record.tail > 0.0 {
            let mut column = Vector4::<f64>::zeros();
            for f in &paths.depolarized[d0 as usize..d1 as usize] {
                let (escape, bottom) = flight_escape(f.z, f.k.z, c2, tau);
                if escape > 0.0 {
                    column += self.phase_column(&f.k, &f.basis, &e.k, &e.basis)
                        * (f.s * self.albedo * escape);
                }
                if bottom > 0.0 {
                    column[0] += f.s * lambert * bottom;
                }
            }
            // The tail: a Lambertian source under the interface, (1/π) c₂ D/(1 − R).
            column[0] += record.tail * c2 / (PI * (1.0 - self.internal_reflectance));
            let row = Vector4::from(record.row);
            sum += column * row.transpose();
        }
        sum
    }

    /// The per-replicate sums of the per-path estimates at one geometry.
    pub(super) fn replicate_sums(&self, paths: &Paths, g: &Geometry) -> Vec<Mueller> {
        debug_assert_eq!(paths.theta_i.to_bits(), g.theta_i.to_bits());
        let r = self.replicates();
        let mut sums = vec![Mueller::zeros(); r];
        let k_s = g.k_scattered(Mode::Reflection);
        let b_s = SpBasis::of(&k_s);
        let key = [
            self.seed,
            0xe417,
            g.theta_i.to_bits(),
            g.theta_s.to_bits(),
            g.phi_s.to_bits(),
        ];
        let scale = 1.0 / (self.n * self.n);
        match self.slopes {
            None => {
                // One exit crossing for every path: sum first, transmit once.
                if let Some(e) = self.exit(&Vec3::z(), &k_s, &b_s) {
                    for (i, rec) in paths.records.iter().enumerate() {
                        sums[i % r] += self.path_sum(paths, rec, &e);
                    }
                    let factor = scale / e.c2;
                    for s in &mut sums {
                        *s = e.t * *s * factor;
                    }
                }
            }
            Some(_) => {
                let facets = self.facets(&k_s, true, &key);
                let mut rng = stream(&key);
                for (i, rec) in paths.records.iter().enumerate() {
                    let (normal, weight) = facets.draw(i, &mut rng);
                    if weight == 0.0
                        || (rec.polarized.1 == rec.polarized.0
                            && rec.depolarized.1 == rec.depolarized.0
                            && rec.tail == 0.0)
                    {
                        continue;
                    }
                    if let Some(e) = self.exit(&normal, &k_s, &b_s) {
                        let sum = self.path_sum(paths, rec, &e);
                        sums[i % r] += e.t * sum * (weight * scale / e.c2);
                    }
                }
            }
        }
        // sin φs is ~1e-16, not 0, at φs = 180° in radians.
        if k_s.y.abs() < 1e-12 {
            // The mirror image y → −y of a path is as likely as the path: averaging the two
            // cancels the elements coupling (I, Q) with (U, V), zero in the plane.
            for s in &mut sums {
                for a in 0..2 {
                    for b in 2..4 {
                        s[(a, b)] = 0.0;
                        s[(b, a)] = 0.0;
                    }
                }
            }
        }
        sums
    }

    /// The estimate at one geometry from the paths traced for `g.theta_i`: the mean over the
    /// paths and the standard error of every element (from the spread of the replicates).
    pub fn estimate_with(&self, paths: &Paths, g: &Geometry) -> Estimate {
        let sums = self.replicate_sums(paths, g);
        let n = paths.records.len();
        let r = sums.len();
        let total: Mueller = sums.iter().sum();
        let value = total / n as f64;
        let mut var = Mueller::zeros();
        if r > 1 {
            for (j, s) in sums.iter().enumerate() {
                let c = ((n - j).div_ceil(r)) as f64;
                let d = (s / c - value) * (c / n as f64);
                var += d.component_mul(&d);
            }
            var *= r as f64 / (r - 1) as f64;
        }
        Estimate {
            value,
            stderr: var.map(f64::sqrt),
        }
    }

    /// The estimate at one geometry (traces the paths itself).
    pub fn estimate(&self, g: &Geometry) -> Estimate {
        self.estimate_with(&self.paths(g.theta_i), g)
    }

    /// The scattered Stokes vector `F S` for incident Stokes `s_in` and the covariance of its
    /// estimate, from the spread of the replicates' Stokes vectors.
    pub fn stokes_with(
        &self,
        paths: &Paths,
        g: &Geometry,
        s_in: &Stokes,
    ) -> (Stokes, Matrix4<f64>) {
        let sums = self.replicate_sums(paths, g);
        let n = paths.records.len();
        let r = sums.len();
        let total: Mueller = sums.iter().sum();
        let mean = total * s_in / n as f64;
        let mut cov = Matrix4::<f64>::zeros();
        if r > 1 {
            for (j, s) in sums.iter().enumerate() {
                let c = ((n - j).div_ceil(r)) as f64;
                let d = (s * s_in / c - mean) * (c / n as f64);
                cov += d * d.transpose();
            }
            cov *= r as f64 / (r - 1) as f64;
        }
        (mean, cov)
    }
}
