//! The float functions the core calls that are methods of `f64` in std: std's
//! methods when `std` is on (so the default build computes exactly what it
//! always did), `libm`'s functions without it. Each pair below is bit-identical
//! (they only touch the sign bit or drop the fraction), so the result does not
//! depend on the feature set. `abs` and `signum` are in core only in recent
//! compilers; going through here keeps the `no_std` build off them.
//!
//! Functions whose std and libm versions may differ in the last bit (`exp`,
//! `cos`, ...) are not here: the core calls `libm` for those in every build.

/// `a * b + c`, rounded once when `FUSED` (with `std`; the caller then runs
/// with the `fma` target feature, or this is a slow library call), twice
/// otherwise (every build without `std`).
#[cfg(feature = "alloc")]
#[inline(always)]
pub(crate) fn mul_add<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    #[cfg(feature = "std")]
    if FUSED {
        return a.mul_add(b, c);
    }
    a * b + c
}

/// `|x|`.
#[cfg(feature = "std")]
#[inline(always)]
pub(crate) fn abs(x: f64) -> f64 {
    x.abs()
}

/// `|x|`.
#[cfg(not(feature = "std"))]
#[inline(always)]
pub(crate) fn abs(x: f64) -> f64 {
    libm::fabs(x)
}

/// `1.0` with the sign of `x` (`-1.0` for `-0.0`), NaN for NaN.
#[cfg(feature = "std")]
#[inline(always)]
pub(crate) fn signum(x: f64) -> f64 {
    x.signum()
}

/// `1.0` with the sign of `x` (`-1.0` for `-0.0`), NaN for NaN.
#[cfg(not(feature = "std"))]
#[inline(always)]
pub(crate) fn signum(x: f64) -> f64 {
    if x.is_nan() {
        f64::NAN
    } else {
        libm::copysign(1.0, x)
    }
}

/// The fractional part `x - trunc(x)` (same sign as `x`).
#[cfg(all(feature = "alloc", feature = "std"))]
#[inline(always)]
pub(crate) fn fract(x: f64) -> f64 {
    x.fract()
}

/// The fractional part `x - trunc(x)` (same sign as `x`).
#[cfg(all(feature = "alloc", not(feature = "std")))]
#[inline(always)]
pub(crate) fn fract(x: f64) -> f64 {
    x - libm::trunc(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values where the functions have edge cases: zeros of both signs,
    /// integers, halves, huge and tiny magnitudes, infinities.
    const XS: [f64; 14] = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        2.5,
        -2.5,
        0.75,
        -1e-310,
        1e300,
        -4503599627370497.0,
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];

    #[test]
    fn hand_worked_values() {
        assert_eq!(abs(-2.5), 2.5);
        assert_eq!(abs(-0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(signum(-0.0), -1.0);
        assert_eq!(signum(0.0), 1.0);
        assert_eq!(signum(-3.0), -1.0);
        assert!(signum(f64::NAN).is_nan());
    }

    /// Whichever branch this build compiled agrees bit for bit with the
    /// definition (std's documented semantics written out with bit operations).
    #[test]
    fn agrees_with_the_definitions_bitwise() {
        for &x in &XS {
            let sign = x.to_bits() & (1 << 63);
            assert_eq!(abs(x).to_bits(), x.to_bits() & !(1 << 63), "abs {x}");
            assert_eq!(signum(x).to_bits(), 1.0f64.to_bits() | sign, "signum {x}");
        }
    }

    /// The libm forms the `no_std` build uses equal std's methods bit for bit
    /// (checked where both exist), so no result depends on the feature set.
    #[cfg(feature = "std")]
    #[test]
    fn libm_forms_equal_std_methods() {
        let mut xs = std::vec::Vec::from(XS);
        // A sweep over magnitudes and fractions, both signs.
        for e in -40..40 {
            for f in [0.1, 0.5, 0.999, 1.0, 1.25, 7.0 / 3.0] {
                let x = f * libm::pow(2.0, e as f64);
                xs.extend([x, -x]);
            }
        }
        for &x in &xs {
            assert_eq!(libm::fabs(x).to_bits(), x.abs().to_bits(), "abs {x}");
            assert_eq!(libm::copysign(1.0, x).to_bits(), x.signum().to_bits());
            let (a, b) = (x - libm::trunc(x), x.fract());
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "fract {x}"
            );
        }
    }

    #[cfg(feature = "alloc")]
    #[test]
    fn fract_hand_worked() {
        assert_eq!(fract(2.75), 0.75);
        assert_eq!(fract(-2.75), -0.75);
        assert_eq!(fract(3.0), 0.0);
        assert_eq!(fract(1e300), 0.0);
        assert_eq!(fract(0.5), 0.5);
        assert!(fract(f64::INFINITY).is_nan());
        assert!(fract(f64::NAN).is_nan());
    }
}
