//! Drawing the facets a ray sees, one per sample of a Monte Carlo estimate (THEORY.md
//! Sec. 9 step 1), as rough-subsurface and radiative-transfer both do: exactly by
//! rejection, or from randomized quasi-random points through the smooth weighted map.

use super::{SmoothVisibleSlopes, VisibleSlopes};
use crate::sampling::{owen_uniform, sobol_bits};
use rand::Rng;
use rand_pcg::Pcg64;

/// How the facets seen by one ray are drawn, sample by sample: the slope `(ζ_x, ζ_y)` of
/// sample `index` and its importance weight.
pub(crate) enum FacetDrawer {
    /// Independent facets, each exact by rejection from the projected-area density, with
    /// uniforms from the caller's stream; weight 1.
    Independent(VisibleSlopes),
    /// Owen-scrambled Sobol points of two dimensions through the smooth weighted map of
    /// [`SmoothVisibleSlopes`], in `R` randomized replicates (a power of two): sample
    /// `index` is point `index / R` under the scramble of replicate `index mod R`.
    Sobol {
        smooth: Box<SmoothVisibleSlopes>,
        /// `log₂ R`.
        shift: u32,
        /// Each replicate's Owen scrambles of the two dimensions.
        seeds: Vec<[u32; 2]>,
        /// The bit-reversed Sobol points of the two dimensions, by point index.
        points: Vec<[u32; 2]>,
    },
}

impl FacetDrawer {
    /// Facets drawn exactly and independently from `visible`.
    pub(crate) fn independent(visible: VisibleSlopes) -> Self {
        FacetDrawer::Independent(visible)
    }

    /// Facets of `visible` from the first `points` Sobol points of dimensions `dim` and
    /// `dim + 1`, in `replicates` replicates (a power of two) whose scrambles are drawn from
    /// `scrambles`, two words a replicate.
    pub(crate) fn sobol(
        visible: VisibleSlopes,
        dim: usize,
        replicates: usize,
        points: usize,
        scrambles: &mut Pcg64,
    ) -> Self {
        assert!(replicates.is_power_of_two());
        FacetDrawer::Sobol {
            smooth: Box::new(SmoothVisibleSlopes::new(visible)),
            shift: replicates.trailing_zeros(),
            seeds: (0..replicates)
                .map(|_| [scrambles.gen(), scrambles.gen()])
                .collect(),
            points: (0..points as u32)
                .map(|q| {
                    [
                        sobol_bits(q, dim).reverse_bits(),
                        sobol_bits(q, dim + 1).reverse_bits(),
                    ]
                })
                .collect(),
        }
    }

    /// The facet slope of sample `index` and its importance weight. Independent: the next
    /// exact draw from `rng`. Sobol: point `index / R` under replicate `index mod R`'s
    /// scrambles (`rng` unused).
    #[inline]
    pub(crate) fn draw(&self, index: usize, rng: &mut Pcg64) -> ([f64; 2], f64) {
        match self {
            FacetDrawer::Independent(visible) => (visible.sample(|| rng.gen::<f64>()), 1.0),
            FacetDrawer::Sobol {
                smooth,
                shift,
                seeds,
                points,
            } => {
                let (rep, q) = (index & (seeds.len() - 1), index >> shift);
                let (p, seed) = (points[q], seeds[rep]);
                smooth.sample([owen_uniform(p[0], seed[0]), owen_uniform(p[1], seed[1])])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polar::Vec3;
    use crate::slope::{SlopeDistribution, SlopeFamily};

    #[test]
    fn quasi_random_facets_are_the_scrambled_points_through_the_smooth_map() {
        let slopes = SlopeDistribution::new(SlopeFamily::Gaussian, 0.4).unwrap();
        let k = Vec3::new(0.5, 0.1, -0.8).normalize();
        let visible = VisibleSlopes::incident(slopes, &k);
        let mut scrambles = crate::sampling::stream(&[3, 1]);
        let drawer = FacetDrawer::sobol(visible, 2, 16, 40, &mut scrambles);
        let mut again = crate::sampling::stream(&[3, 1]);
        let seeds: Vec<[u32; 2]> = (0..16).map(|_| [again.gen(), again.gen()]).collect();
        let smooth = SmoothVisibleSlopes::new(visible);
        let mut rng = crate::sampling::stream(&[0]);
        for index in [0, 1, 15, 16, 17, 300, 639] {
            let (q, rep) = ((index / 16) as u32, index % 16);
            let u = [
                owen_uniform(sobol_bits(q, 2).reverse_bits(), seeds[rep][0]),
                owen_uniform(sobol_bits(q, 3).reverse_bits(), seeds[rep][1]),
            ];
            assert_eq!(drawer.draw(index, &mut rng), smooth.sample(u));
        }
    }
}
