//! The weight grid over the Preisach plane and its Everett table.
//!
//! The plane `u_min <= beta <= alpha <= u_max` is cut into an `L x L` grid of
//! cells of side `d = (u_max - u_min) / L`; cell `(i, j)` (row `i` in alpha,
//! column `j` in beta, `i >= j`) covers `alpha in [g_i, g_{i+1}]`,
//! `beta in [g_j, g_{j+1}]` with grid lines `g_k = u_min + k d`, and its relay
//! sits at the centre, `alpha_i = u_min + (i + 0.5) d`, `beta_j = u_min + (j + 0.5) d`.
//!
//! Everything the simulation needs from the weights is one function,
//! `G(a, b)` = the weight of the relays with `alpha` below `a` and `beta` above
//! `b` (zero unless `a > b`), evaluated in O(1) from a 2-D prefix-sum table:
//!
//! * `Relay`: `G(a, b) = sum { w_ij : alpha_i < a, beta_j > b }`, a table lookup.
//! * `Cell`: `G(a, b) = integral of mu over { alpha <= a, beta >= b, alpha >= beta }`
//!   with each off-diagonal cell's weight spread uniformly (density `w / d^2`)
//!   and each diagonal cell's weight spread uniformly over its upper-left half
//!   `alpha >= beta` (density `2 w / d^2`). The off-diagonal part is separable in
//!   each cell, so it is exactly the bilinear interpolation of the prefix table;
//!   a diagonal cell contributes `w (X - Y)^2` for the local coordinates
//!   `X, Y in [0, 1]` of `a` and `b` in it (`X >= Y`).
use alloc::vec::Vec;

use crate::error::{Error, Result};

/// Largest grid accepted (`levels`): the tables hold `(L + 1)^2` values.
pub const MAX_LEVELS: usize = 4096;

/// How the weight of a grid cell is spread over the Preisach plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Density {
    /// Uniformly over the cell (over its upper-left half on the diagonal):
    /// continuous output, piecewise quadratic in `u` on monotone stretches.
    Cell,
    /// On the cell's centre relay: exactly `sum w_ij R_ij`, a staircase in `u`.
    Relay,
}

impl Density {
    /// The names a model file and the bindings use, in order.
    pub const NAMES: &'static str = "\"cell\" or \"relay\"";

    /// The density named `name` (`"cell"` or `"relay"`).
    pub fn from_name(name: &str) -> crate::error::Result<Density> {
        match name {
            "cell" => Ok(Density::Cell),
            "relay" => Ok(Density::Relay),
            _ => Err(crate::Error::NotOneOf("density", Self::NAMES)),
        }
    }

    /// The density's name.
    pub fn name(self) -> &'static str {
        match self {
            Density::Cell => "cell",
            Density::Relay => "relay",
        }
    }
}

/// Validated weights and the tables derived from them.
#[derive(Clone, PartialEq)]
pub(crate) struct Grid {
    pub levels: usize,
    pub u_min: f64,
    pub u_max: f64,
    pub d: f64,
    pub inv_d: f64,
    /// `L x L` row-major, row = alpha index, zero above the diagonal.
    pub weights: Vec<f64>,
    /// `w_ii`.
    pub diag: Vec<f64>,
    /// `D[r] = sum_{i < r} w_ii`, length `L + 1`.
    pub diag_prefix: Vec<f64>,
    /// `P[r][c] = sum_{i < r, c <= j < i} w_ij` (off-diagonal only), `(L+1)^2` row-major.
    pub prefix: Vec<f64>,
    /// Relay thresholds `c_k = u_min + (k + 0.5) d` (alpha_k = beta_k = c_k).
    pub thresholds: Vec<f64>,
    /// Sum of all weights (the output is `-total` in negative saturation).
    pub total: f64,
    /// `levels` as a float.
    pub levels_f: f64,
}

/// `k as f64` for an index or count (below `2^53` here: the same value) by
/// way of `i64`, which x86-64 converts in one instruction (`usize` takes
/// several).
#[inline(always)]
pub(crate) fn index_f64(k: usize) -> f64 {
    k as i64 as f64
}

/// `x as usize` for a float in `[0, 2^53)` (the same value) by way of `i64`,
/// as [`index_f64`].
#[inline(always)]
pub(crate) fn f64_index(x: f64) -> usize {
    x as i64 as usize
}

impl Grid {
    /// Validate an `L x L` row-major lower-triangular grid and build the tables.
    pub fn new(weights: &[f64], levels: usize, u_min: f64, u_max: f64) -> Result<Self> {
        crate::error::check_finite1("u_min", u_min)?;
        crate::error::check_finite1("u_max", u_max)?;
        if u_min >= u_max {
            return Err(Error::Expected("u_max", "u_min < u_max"));
        }
        if levels == 0 || weights.is_empty() {
            return Err(Error::Empty("weights"));
        }
        if levels > MAX_LEVELS {
            return Err(Error::AtMost("weights", MAX_LEVELS, "levels"));
        }
        if weights.len() != levels * levels {
            return Err(Error::LengthMismatch("weights"));
        }
        crate::error::check_finite("weights", weights)?;
        if weights.iter().any(|&w| w < 0.0) {
            return Err(Error::Negative("weights"));
        }
        for i in 0..levels {
            if weights[i * levels + i + 1..(i + 1) * levels]
                .iter()
                .any(|&w| w != 0.0)
            {
                return Err(Error::NotLowerTriangular("weights"));
            }
        }
        let span = u_max - u_min;
        if !span.is_finite() {
            return Err(Error::NonFinite("u_max"));
        }
        let l = levels;
        let d = span / l as f64;
        let n = l + 1;
        let mut prefix = alloc::vec![0.0; n * n];
        for r in 0..l {
            // row r+1 = row r + suffix sums of the off-diagonal part of weight row r
            let mut acc = 0.0;
            for c in (0..n).rev() {
                if c < r {
                    acc += weights[r * l + c];
                }
                prefix[(r + 1) * n + c] = prefix[r * n + c] + acc;
            }
        }
        let diag: Vec<f64> = (0..l).map(|i| weights[i * l + i]).collect();
        let mut diag_prefix = alloc::vec![0.0; n];
        for i in 0..l {
            diag_prefix[i + 1] = diag_prefix[i] + diag[i];
        }
        let total = prefix[l * n] + diag_prefix[l];
        if !total.is_finite() {
            return Err(Error::NonFinite("weights"));
        }
        // The output is formed from sums and differences of Everett values up
        // to `total` (e.g. `2 E - total`); keep all of them finite.
        if !(4.0 * total).is_finite() {
            return Err(Error::TooLarge("weights"));
        }
        let thresholds = (0..l).map(|k| u_min + (k as f64 + 0.5) * d).collect();
        Ok(Grid {
            levels: l,
            u_min,
            u_max,
            d,
            inv_d: l as f64 / span,
            weights: weights.to_vec(),
            diag,
            diag_prefix,
            prefix,
            thresholds,
            total,
            levels_f: l as f64,
        })
    }

    /// Grid coordinate of `x`: cell index in `0..L` and local position in `[0, 1]`.
    #[inline(always)]
    pub fn coord(&self, x: f64) -> (usize, f64) {
        let p = (x - self.u_min) * self.inv_d;
        let lf = self.levels_f;
        let p = if p > 0.0 { p } else { 0.0 };
        let p = if p < lf { p } else { lf };
        let mut i = f64_index(p);
        if i >= self.levels {
            i = self.levels - 1;
        }
        (i, p - index_f64(i))
    }

    /// The grid line `g_k`.
    #[inline(always)]
    pub fn line(&self, k: usize) -> f64 {
        if k >= self.levels {
            self.u_max
        } else {
            self.u_min + index_f64(k) * self.d
        }
    }

    #[inline(always)]
    fn p(&self, r: usize, c: usize) -> f64 {
        // r, c <= L by construction of the callers; `get` keeps this panic-free.
        *self.prefix.get(r * (self.levels + 1) + c).unwrap_or(&0.0)
    }

    #[inline(always)]
    fn dp(&self, r: usize) -> f64 {
        *self.diag_prefix.get(r).unwrap_or(&0.0)
    }

    #[inline(always)]
    fn dg(&self, i: usize) -> f64 {
        *self.diag.get(i).unwrap_or(&0.0)
    }

    /// `G(a, b)` for the uniform-cell density.
    #[inline(always)]
    pub fn g_cell(&self, a: f64, b: f64) -> f64 {
        if !(a > b) {
            return 0.0;
        }
        let (ip, fp) = self.coord(a);
        let (jq, fq) = self.coord(b);
        if ip < jq {
            return 0.0;
        }
        let p00 = self.p(ip, jq);
        let p10 = self.p(ip + 1, jq);
        let p01 = self.p(ip, jq + 1);
        let p11 = self.p(ip + 1, jq + 1);
        let off = p00 + fp * (p10 - p00) + fq * (p01 - p00) + fp * fq * (p11 - p10 - p01 + p00);
        let diag = if ip > jq {
            let gq = 1.0 - fq;
            self.dp(ip) - self.dp(jq + 1) + self.dg(ip) * fp * fp + self.dg(jq) * gq * gq
        } else {
            let t = fp - fq;
            if t > 0.0 {
                self.dg(ip) * t * t
            } else {
                0.0
            }
        };
        off + diag
    }

    /// A memo of [`Grid::g_cell`] for a run of evaluations.
    pub fn cell_memo(&self) -> CellMemo<'_> {
        CellMemo {
            grid: self,
            a: (f64::NAN, 0, 0.0),
            b: (f64::NAN, 0, 0.0),
            cell: (usize::MAX, usize::MAX),
            v: [0.0; 7],
            quad: (false, usize::MAX, f64::NAN, (0.0, 0.0, 0.0)),
        }
    }

    /// Number of relay thresholds strictly below `a`.
    #[inline(always)]
    pub fn count_lt(&self, a: f64) -> usize {
        let l = self.levels;
        let t = (a - self.u_min) * self.inv_d - 0.5;
        let mut k = if t >= self.levels_f {
            l
        } else if t > 0.0 {
            (f64_index(t) + 1).min(l)
        } else {
            0
        };
        while k > 0 && !(self.thresholds[k - 1] < a) {
            k -= 1;
        }
        while k < l && self.thresholds[k] < a {
            k += 1;
        }
        k
    }

    /// Number of relay thresholds at or below `b`.
    #[inline(always)]
    pub fn count_le(&self, b: f64) -> usize {
        let l = self.levels;
        let t = (b - self.u_min) * self.inv_d + 0.5;
        let mut k = if t >= self.levels_f {
            l
        } else if t > 0.0 {
            f64_index(t).min(l)
        } else {
            0
        };
        while k > 0 && !(self.thresholds[k - 1] <= b) {
            k -= 1;
        }
        while k < l && self.thresholds[k] <= b {
            k += 1;
        }
        k
    }

    /// `G` from the relay class counts: relays `i < ia`, `j >= jb`.
    #[inline(always)]
    pub fn g_relay_counts(&self, ia: usize, jb: usize) -> f64 {
        let off = self.p(ia, jb);
        if ia > jb {
            off + self.dp(ia) - self.dp(jb)
        } else {
            off
        }
    }

    /// `G(a, b)` for the relay density.
    #[inline(always)]
    pub fn g_relay(&self, a: f64, b: f64) -> f64 {
        if !(a > b) {
            return 0.0;
        }
        self.g_relay_counts(self.count_lt(a), self.count_le(b))
    }

    /// `G` for a density.
    #[inline(always)]
    pub fn g(&self, density: Density, a: f64, b: f64) -> f64 {
        match density {
            Density::Cell => self.g_cell(a, b),
            Density::Relay => self.g_relay(a, b),
        }
    }

    /// `P` at the corners of cell `(i, j)`: `[(i, j), (i + 1, j), (i, j + 1),
    /// (i + 1, j + 1)]`.
    #[inline(always)]
    fn corners(&self, i: usize, j: usize) -> [f64; 4] {
        [
            self.p(i, j),
            self.p(i + 1, j),
            self.p(i, j + 1),
            self.p(i + 1, j + 1),
        ]
    }

    /// Coefficients `(a, b, c)` of `G(x, lo) = a + b t + c t^2` for `x` in cell
    /// `ic` at local position `t` (cell density, `lo` fixed, `x >= lo`).
    pub fn quad_in_alpha(&self, ic: usize, lo: f64) -> (f64, f64, f64) {
        let (jq, fq) = self.coord(lo);
        let [p00, p10, p01, p11] = self.corners(ic, jq);
        let a_off = (1.0 - fq) * p00 + fq * p01;
        let b_off = (1.0 - fq) * (p10 - p00) + fq * (p11 - p01);
        if ic > jq {
            let gq = 1.0 - fq;
            let a_d = self.dp(ic) - self.dp(jq + 1) + self.dg(jq) * gq * gq;
            (a_off + a_d, b_off, self.dg(ic))
        } else {
            let w = self.dg(ic);
            (a_off + w * fq * fq, b_off - 2.0 * w * fq, w)
        }
    }

    /// Coefficients `(a, b, c)` of `G(hi, x) = a + b t + c t^2` for `x` in cell
    /// `ic` at local position `t` (cell density, `hi` fixed, `x <= hi`).
    pub fn quad_in_beta(&self, ic: usize, hi: f64) -> (f64, f64, f64) {
        let (ip, fp) = self.coord(hi);
        let [p00, p10, p01, p11] = self.corners(ip, ic);
        let a0 = (1.0 - fp) * p00 + fp * p10;
        let a1 = (1.0 - fp) * p01 + fp * p11;
        if ip > ic {
            let w = self.dg(ic);
            let a_d = self.dp(ip) - self.dp(ic + 1) + self.dg(ip) * fp * fp + w;
            (a0 + a_d, a1 - a0 - 2.0 * w, w)
        } else {
            let w = self.dg(ic);
            (a0 + w * fp * fp, a1 - a0 - 2.0 * w * fp, w)
        }
    }

    /// Bounds of the density over the plane, per unit area of `(alpha, beta)`:
    /// `w / d^2` on off-diagonal cells, `2 w / d^2` on diagonal cells.
    pub fn mu_bounds(&self) -> (f64, f64) {
        let l = self.levels;
        let a = self.d * self.d;
        let mut lo = f64::INFINITY;
        let mut hi = 0.0f64;
        for i in 0..l {
            for j in 0..=i {
                let w = self.weights[i * l + j];
                let mu = if i == j { 2.0 * w / a } else { w / a };
                lo = lo.min(mu);
                hi = hi.max(mu);
            }
        }
        (lo, hi)
    }

    /// Largest vertical width of the major loop, `max_u 2 M(u)`, where `M(u)` is
    /// the weight of the relays with `beta <= u <= alpha` (the ones in which the
    /// ascending branch from negative saturation and the descending branch from
    /// positive saturation differ). Returns `(width, u at the maximum)`.
    pub fn major_loop_width(&self, density: Density) -> (f64, f64) {
        let m =
            |u: f64| self.total - self.g(density, self.u_max, u) - self.g(density, u, self.u_min);
        let mut best = (f64::NEG_INFINITY, self.u_min);
        let mut consider = |u: f64, val: f64| {
            if val > best.0 {
                best = (val, u);
            }
        };
        match density {
            Density::Cell => {
                // M is exactly quadratic on each cell: fit it from three values.
                for k in 0..self.levels {
                    let x0 = self.line(k);
                    let x1 = self.line(k + 1);
                    let xh = 0.5 * (x0 + x1);
                    let (m0, mh, m1) = (m(x0), m(xh), m(x1));
                    consider(x0, m0);
                    consider(x1, m1);
                    let c = 2.0 * (m0 + m1 - 2.0 * mh);
                    let b = m1 - m0 - c;
                    if c < 0.0 {
                        let t = -b / (2.0 * c);
                        if t > 0.0 && t < 1.0 {
                            let x = x0 + t * (x1 - x0);
                            consider(x, m(x));
                        }
                    }
                }
            }
            Density::Relay => {
                for k in 0..=self.levels {
                    let x = self.line(k);
                    consider(x, m(x));
                }
                for k in 0..self.levels {
                    let x = self.thresholds[k];
                    consider(x, m(x));
                }
            }
        }
        (2.0 * best.0, best.1)
    }
}

/// [`Grid::g_cell`] memoised: the coordinates of the last `a` and the last
/// `b`, and the table values of the last cell pair `(ip, jq)`. Along a
/// monotone stretch one argument is the stretch's start and the other moves
/// inside one grid cell for many samples, so most evaluations load nothing.
/// The arithmetic is that of `g_cell`, term for term: the results are the
/// same bit for bit.
pub(crate) struct CellMemo<'g> {
    grid: &'g Grid,
    /// `(value, cell, position)` of the last `a` and `b`.
    a: (f64, usize, f64),
    b: (f64, usize, f64),
    /// The cell pair of `v`.
    cell: (usize, usize),
    /// `p00, p10 - p00, p01 - p00, p11 - p10 - p01 + p00, D(ip) - D(jq + 1),
    /// w(ip), w(jq)`.
    v: [f64; 7],
    /// The last quadratic: `(in alpha, cell, fixed end, coefficients)`.
    quad: (bool, usize, f64, (f64, f64, f64)),
}

/// `G` of a density for the per-sample code: the grid's own ([`DensityG`])
/// or the "cell" density's memo. A trait with inlined methods (not a
/// closure) so that the step inlines it.
pub(crate) trait Everett {
    /// `G(a, b)`.
    fn g(&mut self, a: f64, b: f64) -> f64;
}

/// The grid's `G` for one density ([`Grid::g`]).
pub(crate) struct DensityG<'g>(pub &'g Grid, pub Density);

impl Everett for DensityG<'_> {
    #[inline(always)]
    fn g(&mut self, a: f64, b: f64) -> f64 {
        self.0.g(self.1, a, b)
    }
}

impl Everett for CellMemo<'_> {
    #[inline(always)]
    fn g(&mut self, a: f64, b: f64) -> f64 {
        CellMemo::g_cell(self, a, b)
    }
}

/// What the inverse's search needs of `G` ("cell" density): `G` itself and
/// its quadratic in one argument over a cell, from the grid or a memo.
pub(crate) trait CellEverett {
    /// [`Grid::g_cell`].
    fn g_cell(&mut self, a: f64, b: f64) -> f64;
    /// [`Grid::quad_in_alpha`] (`alpha`) or [`Grid::quad_in_beta`].
    fn quad(&mut self, alpha: bool, ic: usize, end: f64) -> (f64, f64, f64);
}

impl CellEverett for &Grid {
    #[inline(always)]
    fn g_cell(&mut self, a: f64, b: f64) -> f64 {
        Grid::g_cell(self, a, b)
    }
    #[inline(always)]
    fn quad(&mut self, alpha: bool, ic: usize, end: f64) -> (f64, f64, f64) {
        if alpha {
            self.quad_in_alpha(ic, end)
        } else {
            self.quad_in_beta(ic, end)
        }
    }
}

impl CellEverett for CellMemo<'_> {
    #[inline(always)]
    fn g_cell(&mut self, a: f64, b: f64) -> f64 {
        CellMemo::g_cell(self, a, b)
    }
    #[inline(always)]
    fn quad(&mut self, alpha: bool, ic: usize, end: f64) -> (f64, f64, f64) {
        let (qa, qi, qe, _) = self.quad;
        if qa != alpha || qi != ic || qe != end {
            let mut g = self.grid;
            self.quad = (alpha, ic, end, g.quad(alpha, ic, end));
        }
        self.quad.3
    }
}

impl CellMemo<'_> {
    #[inline(always)]
    fn coord(grid: &Grid, slot: &mut (f64, usize, f64), x: f64) -> (usize, f64) {
        if slot.0 != x {
            let (i, f) = grid.coord(x);
            *slot = (x, i, f);
        }
        (slot.1, slot.2)
    }

    /// `G(a, b)` for the uniform-cell density, as [`Grid::g_cell`].
    #[inline(always)]
    pub fn g_cell(&mut self, a: f64, b: f64) -> f64 {
        if !(a > b) {
            return 0.0;
        }
        let g = self.grid;
        let (ip, fp) = Self::coord(g, &mut self.a, a);
        let (jq, fq) = Self::coord(g, &mut self.b, b);
        if ip < jq {
            return 0.0;
        }
        if self.cell != (ip, jq) {
            let p00 = g.p(ip, jq);
            let p10 = g.p(ip + 1, jq);
            let p01 = g.p(ip, jq + 1);
            let p11 = g.p(ip + 1, jq + 1);
            self.v = [
                p00,
                p10 - p00,
                p01 - p00,
                p11 - p10 - p01 + p00,
                g.dp(ip) - g.dp(jq + 1),
                g.dg(ip),
                g.dg(jq),
            ];
            self.cell = (ip, jq);
        }
        let [p00, d10, d01, dd, dpa, wi, wj] = self.v;
        let off = p00 + fp * d10 + fq * d01 + fp * fq * dd;
        let diag = if ip > jq {
            let gq = 1.0 - fq;
            dpa + wi * fp * fp + wj * gq * gq
        } else {
            let t = fp - fq;
            if t > 0.0 {
                wi * t * t
            } else {
                0.0
            }
        };
        off + diag
    }
}

impl core::fmt::Debug for Grid {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let mut d = f.debug_struct("Grid");
        self.debug_range(&mut d);
        d.field("total", &self.total).finish_non_exhaustive()
    }
}

impl Grid {
    /// The size and the range, the fields of the grid that `Debug` outputs
    /// show (its tables are left out).
    pub(crate) fn debug_range(&self, d: &mut core::fmt::DebugStruct<'_, '_>) {
        d.field("levels", &self.levels)
            .field("u_min", &self.u_min)
            .field("u_max", &self.u_max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid3() -> Grid {
        // L = 3 on [0, 3]: d = 1, thresholds 0.5, 1.5, 2.5.
        #[rustfmt::skip]
        let w = [
            1.0, 0.0, 0.0,
            2.0, 3.0, 0.0,
            4.0, 5.0, 6.0,
        ];
        Grid::new(&w, 3, 0.0, 3.0).unwrap()
    }

    #[test]
    fn hand_computed_everett() {
        let g = grid3();
        assert_eq!(g.total, 21.0);
        // relay: alpha < a and beta > b
        assert_eq!(g.g_relay(3.0, 0.0), 21.0);
        assert_eq!(g.g_relay(1.0, 0.0), 1.0);
        assert_eq!(g.g_relay(2.0, 0.0), 1.0 + 2.0 + 3.0);
        assert_eq!(g.g_relay(3.0, 1.0), 3.0 + 5.0 + 6.0);
        assert_eq!(g.g_relay(2.6, 1.6), 6.0);
        assert_eq!(g.g_relay(2.5, 1.6), 0.0); // alpha = 2.5 is not < 2.5
        assert_eq!(g.g_relay(2.6, 1.5), 6.0 + 0.0); // beta = 1.5 not > 1.5
                                                    // cell: full cells and partial ones
        assert_eq!(g.g_cell(3.0, 0.0), 21.0);
        assert!((g.g_cell(1.0, 0.0) - 1.0).abs() < 1e-15);
        // a = 0.5 in the first diagonal cell: w00 * 0.5^2
        assert!((g.g_cell(0.5, 0.0) - 0.25).abs() < 1e-15);
        // a = 1.5, b = 0: cell (0,0) full 1, cell (1,0) half 1, diagonal (1,1) 3*0.25
        assert!((g.g_cell(1.5, 0.0) - 2.75).abs() < 1e-15);
        // a = 2.5, b = 0.5: (0,0): (1-0.5)^2*1 = 0.25; (1,0): 1*0.5*2 = 1; (1,1): 3;
        // (2,0): 0.5*0.5*4 = 1; (2,1): 0.5*5 = 2.5; (2,2): 0.25*6 = 1.5
        assert!((g.g_cell(2.5, 0.5) - (0.25 + 1.0 + 3.0 + 1.0 + 2.5 + 1.5)).abs() < 1e-14);
        // within one diagonal cell: w (X - Y)^2
        assert!((g.g_cell(1.75, 1.25) - 3.0 * 0.25).abs() < 1e-15);
        assert_eq!(g.g_cell(1.0, 2.0), 0.0);
    }

    #[test]
    fn quadratic_coefficients_match() {
        let g = grid3();
        type Quad = fn(&Grid, usize, f64) -> (f64, f64, f64);
        // Each quadratic with its fixed ends; `true` when x is alpha (x >= lo).
        let sides: [(Quad, [f64; 4], bool); 2] = [
            (Grid::quad_in_alpha, [0.0, 0.3, 1.2, 1.9], true),
            (Grid::quad_in_beta, [3.0, 2.7, 1.2, 0.9], false),
        ];
        for (quad, ends, x_is_alpha) in sides {
            for end in ends {
                for ic in 0..3 {
                    let (a, b, c) = quad(&g, ic, end);
                    for k in 0..=10 {
                        let t = k as f64 / 10.0;
                        let x = ic as f64 + t;
                        let (hi, lo) = if x_is_alpha { (x, end) } else { (end, x) };
                        if hi < lo {
                            continue;
                        }
                        let want = g.g_cell(hi, lo);
                        assert!(
                            (a + b * t + c * t * t - want).abs() < 1e-12,
                            "{end} {ic} {t}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn rejects_bad_grids() {
        let ok = [1.0, 0.0, 1.0, 1.0];
        assert!(Grid::new(&ok, 2, 0.0, 1.0).is_ok());
        assert_eq!(
            Grid::new(&[1.0, 0.5, 1.0, 1.0], 2, 0.0, 1.0).unwrap_err(),
            Error::NotLowerTriangular("weights")
        );
        assert_eq!(
            Grid::new(&[1.0, 0.0, -1.0, 1.0], 2, 0.0, 1.0).unwrap_err(),
            Error::Negative("weights")
        );
        assert_eq!(
            Grid::new(&[1.0, 0.0, f64::NAN, 1.0], 2, 0.0, 1.0).unwrap_err(),
            Error::NonFinite("weights")
        );
        assert_eq!(
            Grid::new(&ok[..3], 2, 0.0, 1.0).unwrap_err(),
            Error::LengthMismatch("weights")
        );
        assert_eq!(
            Grid::new(&[], 0, 0.0, 1.0).unwrap_err(),
            Error::Empty("weights")
        );
        assert_eq!(
            Grid::new(&ok, 2, 1.0, 1.0).unwrap_err(),
            Error::Expected("u_max", "u_min < u_max")
        );
        assert_eq!(
            Grid::new(&ok, 2, f64::NAN, 1.0).unwrap_err(),
            Error::NonFinite("u_min")
        );
    }
}
