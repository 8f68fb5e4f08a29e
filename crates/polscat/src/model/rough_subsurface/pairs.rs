//! How the facet pairs of one geometry are drawn and visited: independent pairs by
//! rejection, or scrambled Sobol points through the smooth weighted facet map (both by
//! [`FacetDrawer`], which radiative-transfer shares), each exit facet shared by [`FANOUT`]
//! (or [`FANOUT_HG`]) consecutive pairs of a replicate.

use super::coated::{CoatedCrossing, FullBlock, MIRROR_ODD};
use super::crossing::{Block, Crossed, Crossing};
use super::{
    Crossings, IncidentSide, RoughSubsurface, Sampling, EXIT_FACETS, FANOUT, FANOUT_HG, REPLICATES,
    SCRAMBLES,
};
use crate::geometry::{Geometry, Mode};
use crate::phase::PhaseKind;
use crate::polar::{SpBasis, Vec3};
use crate::sampling::StreamKey;
use crate::slope::{FacetDrawer, VisibleSlopes};

/// The elements of a [`Block`] that couple `(I, Q)` with `(U, V)` (`m02 m12 m20 m21`): those
/// the mirror image `y → −y` of a pair reverses.
const MIRROR_ODD_BLOCK: [usize; 4] = [2, 5, 6, 7];

impl RoughSubsurface {
    /// Runs the pairs of one geometry of a bare model through `visit`, with the incident
    /// side drawn for its angle of incidence by the same model.
    pub(super) fn for_each_pair(
        &self,
        side: &IncidentSide,
        g: &Geometry,
        visit: impl FnMut(usize, &Block),
    ) {
        let Crossings::Bare(crossings) = &side.crossings else {
            unreachable!("a bare model draws bare crossings")
        };
        self.visit_pairs(
            side.theta_i,
            crossings,
            g,
            |tilt, weight, k_s, b_s| Crossing::leaving(&self.surface, tilt, weight, k_s, b_s),
            |inc, out| self.pair(inc, out),
            &MIRROR_ODD_BLOCK,
            visit,
        );
    }

    /// [`RoughSubsurface::for_each_pair`] for a coated model: all sixteen elements of each
    /// pair.
    pub(super) fn for_each_coated_pair(
        &self,
        side: &IncidentSide,
        g: &Geometry,
        visit: impl FnMut(usize, &FullBlock),
    ) {
        let (Crossings::Coated(crossings), Some(coated)) = (&side.crossings, &self.coated) else {
            unreachable!("a coated model draws coated crossings")
        };
        self.visit_pairs(
            side.theta_i,
            crossings,
            g,
            |tilt, weight, k_s, b_s| {
                CoatedCrossing::leaving(&self.surface, coated, tilt, weight, k_s, b_s)
            },
            |inc, out| self.coated_pair(inc, out),
            &MIRROR_ODD,
            visit,
        );
    }

    /// The pairs of one geometry: each incident crossing of `crossings` (drawn for
    /// `theta_i`) with the exit crossing `leaving` draws for its replicate, combined by
    /// `pair` into `K` Mueller elements and weighted by the facets' importance; in the plane
    /// of incidence the elements `mirror_odd` are zeroed (see below).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn visit_pairs<C: Crossed, const K: usize>(
        &self,
        theta_i: f64,
        crossings: &[Option<C>],
        g: &Geometry,
        leaving: impl Fn([f64; 2], f64, &Vec3, &SpBasis) -> Option<C>,
        pair: impl Fn(&C, &C) -> [f64; K],
        mirror_odd: &[usize],
        mut visit: impl FnMut(usize, &[f64; K]),
    ) {
        debug_assert_eq!(theta_i.to_bits(), g.theta_i.to_bits());
        let k_s = g.k_scattered(Mode::Reflection);
        let b_s = SpBasis::of(&k_s);
        let visible = VisibleSlopes::exiting(self.slopes, &k_s);
        // sin φs is ~1e-16, not 0, at φs = 180° in radians.
        let in_plane = k_s.y.abs() < 1e-12;
        let key = StreamKey::geometry(self.seed, EXIT_FACETS, g);
        let mut rng = key.stream();
        let drawer = self.drawer(&visible, &key, 1);
        let fanout = self.fanout();
        let mut exits: [Option<C>; REPLICATES] = [None; REPLICATES];
        for (index, inc) in crossings.iter().enumerate() {
            // Every pair (or every `fanout`-th of a replicate) draws its exit facet, so the
            // streams do not depend on which incident rays were lost.
            let (rep, q) = (index % REPLICATES, index / REPLICATES);
            if q % fanout == 0 {
                let exit_index = (q / fanout) * REPLICATES + rep;
                let (tilt, weight) = drawer.draw(exit_index, &mut rng);
                exits[rep] = leaving(tilt, weight, &k_s, &b_s);
            }
            if let (Some(inc), Some(out)) = (inc, &exits[rep]) {
                let mut block = pair(inc, out);
                if self.sampling == Sampling::Sobol {
                    let w = inc.weight() * out.weight();
                    for x in &mut block {
                        *x *= w;
                    }
                }
                if in_plane {
                    // The mirror image y → −y of a pair is as likely as the pair, and its
                    // Mueller matrix is S M S, S = diag(1, 1, −1, −1); averaging the two
                    // (antithetic pairs, for free) cancels the elements coupling (I, Q)
                    // with (U, V), which vanish in the plane of incidence.
                    for &k in mirror_odd {
                        block[k] = 0.0;
                    }
                }
                visit(index, &block);
            }
        }
    }

    /// How many incident facets of a replicate share each of its exit facets: [`FANOUT`]
    /// or [`FANOUT_HG`] with quasi-random points, 1 for independent pairs.
    pub(super) fn fanout(&self) -> usize {
        match (self.uses_qmc(), self.phase.kind) {
            (false, _) => 1,
            (true, PhaseKind::RayleighHg | PhaseKind::Rayleigh) => FANOUT,
            (true, PhaseKind::Hg) => FANOUT_HG,
        }
    }

    /// The facets of one side (`side` 0: incident, 1: exit), seen as `visible`: independent
    /// pairs by rejection, or the side's two dimensions of the Sobol points under
    /// per-replicate scrambles from the side's key.
    pub(super) fn drawer(
        &self,
        visible: &VisibleSlopes,
        key: &StreamKey,
        side: usize,
    ) -> FacetDrawer {
        if !self.uses_qmc() {
            return FacetDrawer::independent(*visible);
        }
        let mut rng = key.derived(SCRAMBLES + side as u64).stream();
        // The exit side advances through its points `fanout` times slower.
        let fanout = if side == 1 { self.fanout() } else { 1 };
        let points = self.samples.div_ceil(REPLICATES).div_ceil(fanout);
        FacetDrawer::sobol(*visible, 2 * side, REPLICATES, points, &mut rng)
    }
}
