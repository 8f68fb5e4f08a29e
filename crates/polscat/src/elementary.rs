//! Inlined elementary functions for the closed-form models' inner loops: `sin` and `cos`
//! of one angle together ([`sin_cos`]).
//!
//! The closed-form models spend a large part of an evaluation on the sines and cosines of
//! the three angles of a [`crate::Geometry`]; the platform `sin_cos` is an out-of-line
//! call with data-dependent branches. Here the angle is reduced to `r ∈ [−π/4, π/4]` by
//! the nearest multiple `q` of `π/2` (Cody–Waite: `π/2` split in three parts whose
//! leading two have 33 significant bits, so `q·part` is exact for `|q| < 2²⁰`), and
//! `sin r`, `cos r` are their Taylor series to `r¹⁵` and `r¹⁶` (truncation below
//! 5e-17 and 3e-18 on the interval), in Estrin form. The result is within a few units in the last
//! place of the correctly rounded values; angles beyond `|x| ≤ 10⁵` (and non-finite
//! ones) go to the platform function.

/// `1.5 · 2⁵²`: adding it rounds a double of magnitude below `2⁵¹` to an integer, held in
/// the low bits of the sum.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// The leading 33 bits of `π/2`.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
/// The next 33 bits of `π/2`.
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
/// `π/2 − PIO2_1 − PIO2_2`.
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;
/// Beyond this magnitude the platform function is used.
const FAST_LIMIT: f64 = 1e5;

/// `(sin x, cos x)`, equal to `f64::sin_cos` to a few ulp.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > FAST_LIMIT {
        return x.sin_cos();
    }
    let t = x * std::f64::consts::FRAC_2_PI + ROUNDER;
    // The low bits of `t` hold `q + 2⁵¹`; 2⁵¹ is a multiple of 4.
    let quadrant = t.to_bits() & 3;
    let q = t - ROUNDER;
    let r = ((x - q * PIO2_1) - q * PIO2_2) - q * PIO2_3;
    let z = r * r;
    let z2 = z * z;
    let z4 = z2 * z2;
    // sin r = r (1 + z·S(z)), cos r = 1 − z/2 + z²·C(z), S and C of degree 6 in z,
    // evaluated by Estrin's scheme (pairs, then pairs of pairs) for a short dependency
    // chain.
    let s01 = -1.0 / 6.0 + z * (1.0 / 120.0);
    let s23 = -1.0 / 5_040.0 + z * (1.0 / 362_880.0);
    let s45 = -1.0 / 39_916_800.0 + z * (1.0 / 6_227_020_800.0);
    let s6 = -1.0 / 1_307_674_368_000.0;
    let sp = (s01 + z2 * s23) + z4 * (s45 + z2 * s6);
    let s = r + r * z * sp;
    let c01 = 1.0 / 24.0 + z * (-1.0 / 720.0);
    let c23 = 1.0 / 40_320.0 + z * (-1.0 / 3_628_800.0);
    let c45 = 1.0 / 479_001_600.0 + z * (-1.0 / 87_178_291_200.0);
    let c6 = 1.0 / 20_922_789_888_000.0;
    let cp = (c01 + z2 * c23) + z4 * (c45 + z2 * c6);
    let c = 1.0 - 0.5 * z + z2 * cp;
    // x = qπ/2 + r: quadrant 1 swaps and negates the cosine's role, 2 negates both, 3 is
    // quadrant 1 negated.
    let (s, c) = if quadrant & 1 == 0 { (s, c) } else { (c, -s) };
    if quadrant & 2 == 0 {
        (s, c)
    } else {
        (-s, -c)
    }
}

/// `(sin_cos(a), sin_cos(b))` computed together, both lanes of an SSE2 register (part of
/// the x86-64 baseline, so no CPU feature is assumed): the same operations as [`sin_cos`]
/// and so bit-for-bit the same results, for about the price of one.
#[inline(always)]
pub(crate) fn sin_cos_pair(a: f64, b: f64) -> ((f64, f64), (f64, f64)) {
    #[cfg(target_arch = "x86_64")]
    {
        if a.abs() <= FAST_LIMIT && b.abs() <= FAST_LIMIT {
            return sse2::sin_cos_pair(a, b);
        }
    }
    (sin_cos(a), sin_cos(b))
}

#[cfg(target_arch = "x86_64")]
mod sse2 {
    use super::{PIO2_1, PIO2_2, PIO2_3, ROUNDER};
    use std::arch::x86_64::*;

    /// Two lanes of [`super::sin_cos`] for `|a|, |b| ≤ FAST_LIMIT`.
    #[inline(always)]
    pub(super) fn sin_cos_pair(a: f64, b: f64) -> ((f64, f64), (f64, f64)) {
        // SAFETY: these intrinsics need only SSE2, which every x86-64 processor has (it
        // is enabled for the target by default); none of them touches memory.
        unsafe {
            let k = _mm_set1_pd;
            let (add, sub, mul) = (_mm_add_pd, _mm_sub_pd, _mm_mul_pd);
            let x = _mm_set_pd(b, a);
            let t = add(mul(x, k(std::f64::consts::FRAC_2_PI)), k(ROUNDER));
            let bits = _mm_castpd_si128(t);
            let q = sub(t, k(ROUNDER));
            let r = sub(
                sub(sub(x, mul(q, k(PIO2_1))), mul(q, k(PIO2_2))),
                mul(q, k(PIO2_3)),
            );
            let z = mul(r, r);
            let z2 = mul(z, z);
            let z4 = mul(z2, z2);
            let pair = |c0: f64, c1: f64| add(k(c0), mul(z, k(c1)));
            let s01 = pair(-1.0 / 6.0, 1.0 / 120.0);
            let s23 = pair(-1.0 / 5_040.0, 1.0 / 362_880.0);
            let s45 = pair(-1.0 / 39_916_800.0, 1.0 / 6_227_020_800.0);
            let s6 = k(-1.0 / 1_307_674_368_000.0);
            let sp = add(add(s01, mul(z2, s23)), mul(z4, add(s45, mul(z2, s6))));
            let s = add(r, mul(mul(r, z), sp));
            let c01 = pair(1.0 / 24.0, -1.0 / 720.0);
            let c23 = pair(1.0 / 40_320.0, -1.0 / 3_628_800.0);
            let c45 = pair(1.0 / 479_001_600.0, -1.0 / 87_178_291_200.0);
            let c6 = k(1.0 / 20_922_789_888_000.0);
            let cp = add(add(c01, mul(z2, c23)), mul(z4, add(c45, mul(z2, c6))));
            let c = add(sub(k(1.0), mul(k(0.5), z)), mul(z2, cp));
            // Quadrant q: sin = (s, c, −s, −c), cos = (c, −s, −c, s). Odd q swaps (an all-ones
            // lane mask 0 − (q & 1)); bit 1 of q, and of q + 1, is the sign of sin, and of cos.
            let one = _mm_set1_epi64x(1);
            let two = _mm_set1_epi64x(2);
            let swap =
                _mm_castsi128_pd(_mm_sub_epi64(_mm_setzero_si128(), _mm_and_si128(bits, one)));
            let pick = |m: __m128d, yes: __m128d, no: __m128d| {
                _mm_or_pd(_mm_and_pd(m, yes), _mm_andnot_pd(m, no))
            };
            let sign = |v: __m128i| _mm_castsi128_pd(_mm_slli_epi64(_mm_and_si128(v, two), 62));
            let sin = _mm_xor_pd(pick(swap, c, s), sign(bits));
            let cos = _mm_xor_pd(pick(swap, s, c), sign(_mm_add_epi64(bits, one)));
            let lo = |v: __m128d| _mm_cvtsd_f64(v);
            let hi = |v: __m128d| _mm_cvtsd_f64(_mm_unpackhi_pd(v, v));
            ((lo(sin), lo(cos)), (hi(sin), hi(cos)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> f64 {
        // Error in units of the spacing at the larger magnitude (at least that of 2⁻¹⁰²²).
        let scale = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / (scale * f64::EPSILON)
    }

    #[test]
    fn sine_and_cosine_agree_with_the_platform_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            // Absolute error relative to 1 (the functions' scale), and relative error of
            // the small value near its zeros where the reduction matters.
            let e = (s - s0).abs().max((c - c0).abs()) / f64::EPSILON;
            assert!(e <= 2.0, "x = {x}: ({s}, {c}) vs ({s0}, {c0})");
            worst = worst.max(e);
            if s0.abs() < 1e-3 {
                assert!(ulps(s, s0) <= 4.0, "x = {x}: sin {s} vs {s0}");
            }
            if c0.abs() < 1e-3 {
                assert!(ulps(c, c0) <= 4.0, "x = {x}: cos {c} vs {c0}");
            }
        };
        for _ in 0..200_000 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            check((u - 0.5) * 40.0);
        }
        let pi = std::f64::consts::PI;
        for k in -64..=64 {
            let base = k as f64 * pi / 4.0;
            for d in [0.0, 1e-300, 1e-17, 1e-9, -1e-9, 1e-3] {
                check(base + d);
            }
        }
        for x in [0.0, -0.0, 1e-310, 5e4, -9.9e4, 1e5] {
            check(x);
        }
        assert!(worst <= 2.0);
    }

    #[test]
    fn paired_evaluation_equals_the_single_one_bit_for_bit() {
        let mut state = 0x0123_4567_89ab_cdef_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 30.0
        };
        let same = |x: (f64, f64), y: (f64, f64)| {
            x.0.to_bits() == y.0.to_bits() && x.1.to_bits() == y.1.to_bits()
        };
        let mut xs: Vec<f64> = (0..100_000).map(|_| next()).collect();
        xs.extend([
            0.0,
            -0.0,
            1e-300,
            1.5e5,
            f64::NAN,
            -2e5,
            std::f64::consts::PI,
        ]);
        for w in xs.windows(2) {
            let (p, q) = sin_cos_pair(w[0], w[1]);
            let (p0, q0) = (sin_cos(w[0]), sin_cos(w[1]));
            assert!(
                (same(p, p0) || w[0].is_nan()) && (same(q, q0) || w[1].is_nan()),
                "{w:?}: {p:?} {q:?} vs {p0:?} {q0:?}"
            );
        }
    }

    #[test]
    fn angles_outside_the_fast_range_use_the_platform_function() {
        for x in [1.5e5, -3e9, 1e300] {
            assert_eq!(sin_cos(x), x.sin_cos());
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }
}
