//! The root of a strictly increasing scalar function on a bracket, by Newton's
//! method safeguarded with bisection: the per-sample solve of the exact
//! inverses whose forward step has a closed form (Bouc-Wen, Duhem). Heap-free,
//! deterministic, at most [`ITERATIONS`] evaluations.
use crate::math::abs;

/// Relative width (of the bracket's current upper end, which closes on the
/// root) at which the root is accepted.
pub(crate) const TOLERANCE: f64 = 1e-14;

/// Most evaluations of the function.
pub(crate) const ITERATIONS: u32 = 100;

/// The exact inverses solved here (Bouc-Wen, Duhem) need the smallest slope of
/// the forward output along a path above this fraction of the largest. Below
/// it the inverse amplifies the rounding of each forward step by more than
/// the inverse of this ratio, and its round trip can no longer promise 1e-12
/// of the range; the constructors refuse such a model's inverse, naming the
/// slopes.
pub const SLOPE_RATIO: f64 = 1e-9;

/// The root in `[lo, hi]` of `f`, strictly increasing, with `f(lo) <= 0 <=
/// f(hi)` (not checked: the caller's bracket comes from slope bounds).
/// `f(x)` returns the value and the derivative at `x`. Each iteration takes
/// the Newton step from the last point when it stays strictly inside the
/// bracket and halves it at least as fast as bisection over two steps, else
/// the midpoint; the bracket shrinks on every evaluation. Stops when the
/// step or the bracket falls below [`TOLERANCE`] of the bracket's current
/// upper end, or at an exact zero. The tolerance follows the bracket, not its
/// first upper end: a bracket from slope bounds may start many orders of
/// magnitude wider than the root (an inverse near the edge of its condition,
/// where the smallest slope nearly vanishes), and a tolerance fixed to it would
/// accept a point far from the root.
pub(crate) fn increasing_root(mut f: impl FnMut(f64) -> (f64, f64), lo: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (lo, hi);
    let mut x = lo;
    let mut width = hi - lo;
    for _ in 0..ITERATIONS {
        let (v, slope) = f(x);
        if v == 0.0 {
            return x;
        }
        if v < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        if hi - lo <= TOLERANCE * abs(hi) {
            break;
        }
        let newton = x - v / slope;
        let next = if newton > lo && newton < hi && 2.0 * abs(newton - x) < width {
            newton
        } else {
            split(lo, hi)
        };
        width = abs(next - x);
        if width <= TOLERANCE * abs(hi) {
            return next;
        }
        x = next;
    }
    split(lo, hi)
}

/// The point that bisects `[lo, hi]`: the midpoint, or the geometric mean when
/// the bracket spans more than a factor of 8 above zero, so that a bracket
/// many orders of magnitude wide closes in as many steps as it has octaves'
/// logarithm rather than octaves.
#[inline]
fn split(lo: f64, hi: f64) -> f64 {
    if lo > 0.0 && hi > 8.0 * lo {
        libm::sqrt(lo) * libm::sqrt(hi)
    } else {
        lo + 0.5 * (hi - lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_roots_to_the_tolerance() {
        // x^3 + x - 3 = 0 at 1.2134116627622296...
        let want = 1.213_411_662_762_229_6;
        let x = increasing_root(|x| (x * x * x + x - 3.0, 3.0 * x * x + 1.0), 0.0, 3.0);
        assert!((x - want).abs() < 1e-14 * 3.0);
        // a kink (Newton alone would cycle on atan): bisection takes over
        let x = increasing_root(
            |x| (libm::atan(x - 0.7), 1.0 / (1.0 + (x - 0.7) * (x - 0.7))),
            -50.0,
            60.0,
        );
        assert!((x - 0.7).abs() < 1e-13 * 60.0);
        // the root at an end of the bracket
        let x = increasing_root(|x| (x - 2.0, 1.0), 2.0, 5.0);
        assert_eq!(x, 2.0);
    }

    #[test]
    fn a_bracket_far_wider_than_the_root_still_gives_the_root() {
        // The bracket of an inverse whose smallest slope is 1e-13: its upper end
        // is 1e13 times the root; the root must still come to 1e-14 of itself.
        let want = 0.731_f64;
        for hi in [1e3, 1e9, 1e13, 1e300] {
            let x = increasing_root(|x| (x - want, 1.0), 0.0, hi);
            assert!((x - want).abs() <= 1e-14 * want, "hi = {hi}: {x}");
            // a function that is flat far from the root (slopes between 1e-13 and 1)
            let g = |x: f64| {
                if x <= want {
                    (x - want, 1.0)
                } else {
                    (1e-13 * (x - want), 1e-13)
                }
            };
            let x = increasing_root(g, 0.0, hi);
            assert!((x - want).abs() <= 1e-13 * want, "hi = {hi}: {x}");
        }
    }
}
