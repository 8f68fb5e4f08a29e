//! `sin` and `cos` of one angle together, inlined and branch-free for the angles that
//! geometries hold.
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
    // `!(a <= b)` also sends NaN to the platform function.
    if !(x.abs() <= FAST_LIMIT) {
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
