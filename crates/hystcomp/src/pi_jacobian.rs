//! The output of Shan & Leang's exponential Prandtl-Ishlinskii model and its
//! derivatives with respect to the five parameters, in one pass over the input
//! (for least-squares fitting: forward-mode differentiation through the plays).
//!
//! The model (every play starting at zero):
//!
//! ```text
//! f = g0 x + g1,   r_j = rho j,   w_j = lam exp(-delta r_j) rho,   j = 1..n,
//! p_j[k] = max(f - r_j, min(f + r_j, p_j[k-1])),
//! y = offset + k f + sum_j w_j p_j.
//! ```
//!
//! A play is piecewise either held (its derivatives carry over) or on one of
//! its two lines `f -+ r_j` (its derivatives are those of the line:
//! `dp/dg0 = x`, `dp/dg1 = 1`, `dp/drho = -+ j`), so each play's derivatives
//! are fixed by the input at its last clamp and the side it clamped on. The
//! weights' derivatives are closed-form: `dw_j/dlam = exp(-delta r_j) rho`,
//! `dw_j/ddelta = -r_j w_j`, `dw_j/drho = lam exp(-delta r_j) (1 - delta r_j)`.
//! Where a play sits exactly on a corner the model is not differentiable; the
//! one-sided derivative of the side the play's step picks is returned.
use alloc::vec::Vec;

use crate::error::{Error, Result};
pub use crate::papers::ExponentialPi;
use crate::prandtl_ishlinskii::exponential_density;

/// Number of parameters: the columns of the Jacobian, in this order.
pub const PARAMS: usize = 5;
/// The parameters, in the order of the Jacobian's columns.
pub const PARAM_NAMES: [&str; PARAMS] = ["g0", "g1", "lam", "delta", "rho"];

/// Simulate the model over `x` (every play from zero) and write, at the rows
/// `start, start + step, ...` below `x.len()`, the output (`output`, one per
/// row) and its derivatives (`jacobian`, row-major, [`PARAMS`] per row in the
/// order of [`PARAM_NAMES`]).
///
/// Errors: the density's (`rho`, `lam`, `delta`, `n`, as
/// [`exponential_density`]), `NonFinite("k"|"g0"|"g1"|"offset"|"x")`,
/// `NotPositive("step")`, `LengthMismatch("output"|"jacobian")` when they do
/// not hold one entry (row) per selected row.
pub fn exponential_pi_jacobian(
    model: &ExponentialPi,
    offset: f64,
    x: &[f64],
    start: usize,
    step: usize,
    output: &mut [f64],
    jacobian: &mut [f64],
) -> Result<()> {
    check_model(model, offset, x, step)?;
    let rows = row_count(x.len(), start, step);
    if output.len() != rows {
        return Err(Error::LengthMismatch("output"));
    }
    if jacobian.len() != rows * PARAMS {
        return Err(Error::LengthMismatch("jacobian"));
    }
    let mut row = 0;
    visit_rows(model, offset, x, start, step, |_, y, d| {
        output[row] = y;
        jacobian[row * PARAMS..(row + 1) * PARAMS].copy_from_slice(d);
        row += 1;
    })
}

/// Columns a reduced least-squares problem can take, in order: the five
/// parameters of [`PARAM_NAMES`], the output offset and a drift (the output
/// plus `drift * k * drift_scale` at sample `k`).
pub const REDUCED_COLUMNS: usize = PARAMS + 2;

/// A least-squares problem's residual `res` (rows `k`) and Jacobian `J`
/// reduced by an orthogonal `Q` (`J = Q R`, `R` upper triangular): `r` is
/// `R` (`p x p` row-major), `qtr` is `Q^T res` and `rest` the norm of the
/// part of `res` orthogonal to the columns of `J`. So
/// `|res + J d|^2 = |qtr + R d|^2 + rest^2` for every step `d`: a
/// Gauss-Newton or trust-region solver sees the same problem in `p + 1` rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// `R`, `p x p` row-major, zero below the diagonal.
    pub r: Vec<f64>,
    /// `Q^T res`.
    pub qtr: Vec<f64>,
    /// `|res - Q Q^T res|`.
    pub rest: f64,
}

/// The residual `y_k + drift * k * drift_scale - z_k` of the model over the
/// rows `start, start + step, ...` below `x.len()` and its Jacobian in the
/// `columns` (indices below [`REDUCED_COLUMNS`], in the order given), reduced
/// by Givens rotations row by row as they are computed (see [`Reduced`]).
///
/// Errors: as [`exponential_pi_jacobian`]; `LengthMismatch("z")` unless `z` is
/// as long as `x`, `NonFinite("z"|"drift"|"drift_scale")`,
/// `OutOfRange("columns")` for an index of no column.
#[allow(clippy::too_many_arguments)]
pub fn exponential_pi_reduced(
    model: &ExponentialPi,
    offset: f64,
    (drift, drift_scale): (f64, f64),
    x: &[f64],
    z: &[f64],
    start: usize,
    step: usize,
    columns: &[usize],
) -> Result<Reduced> {
    check_model(model, offset, x, step)?;
    if z.len() != x.len() {
        return Err(Error::LengthMismatch("z"));
    }
    crate::error::check_finite("z", z)?;
    crate::error::check_finite1("drift", drift)?;
    crate::error::check_finite1("drift_scale", drift_scale)?;
    if columns.iter().any(|&c| c >= REDUCED_COLUMNS) {
        return Err(Error::OutOfRange("columns"));
    }
    let p = columns.len();
    let mut out = Reduced {
        r: alloc::vec![0.0; p * p],
        qtr: alloc::vec![0.0; p],
        rest: 0.0,
    };
    // rows gather in a block (column-major, the residual last) that is folded
    // into the triangle by Householder reflections when full
    let mut rest2 = 0.0;
    let mut block = alloc::vec![0.0; (p + 1) * BLOCK];
    let mut rows = 0;
    visit_rows(model, offset, x, start, step, |k, y, d| {
        let t = k as f64 * drift_scale;
        let full = [d[0], d[1], d[2], d[3], d[4], 1.0, t];
        for (j, &c) in columns.iter().enumerate() {
            block[j * BLOCK + rows] = full[c];
        }
        block[p * BLOCK + rows] = y + drift * t - z[k];
        rows += 1;
        if rows == BLOCK {
            rest2 += fold(&mut out.r, &mut out.qtr, &mut block, rows, p);
            rows = 0;
        }
    })?;
    rest2 += fold(&mut out.r, &mut out.qtr, &mut block, rows, p);
    out.rest = libm::sqrt(rest2);
    Ok(out)
}

/// Rows folded into the triangle at once.
const BLOCK: usize = 32;

/// Fold the first `rows` rows of `block` (`p` Jacobian columns and the
/// residual, column-major with stride [`BLOCK`]) into the triangle `(r, qtr)`
/// by one Householder reflection per column, acting on row `i` of the
/// triangle and the block's rows (the triangle's rows below `i` are zero in
/// column `i`). Returns the sum of squares of what is left of the residual.
fn fold(r: &mut [f64], qtr: &mut [f64], block: &mut [f64], rows: usize, p: usize) -> f64 {
    let (cols, res) = block.split_at_mut(p * BLOCK);
    let res = &mut res[..rows];
    for i in 0..p {
        let (done, rest) = cols.split_at_mut((i + 1) * BLOCK);
        let v = &done[i * BLOCK..i * BLOCK + rows];
        let sigma = dot(v, v);
        if sigma == 0.0 {
            continue;
        }
        let alpha = r[i * p + i];
        let norm = libm::sqrt(alpha * alpha + sigma);
        let beta = if alpha > 0.0 { -norm } else { norm };
        // reflector (v0, v), v0 = alpha - beta, applied as x -= (2 v.x / v.v) v
        let v0 = alpha - beta;
        let scale = 2.0 / (v0 * v0 + sigma);
        let apply = |top: &mut f64, col: &mut [f64]| {
            let f = scale * (v0 * *top + dot(v, col));
            *top -= f * v0;
            for (c, &a) in col.iter_mut().zip(v) {
                *c -= f * a;
            }
        };
        for j in i + 1..p {
            let col = &mut rest[(j - i - 1) * BLOCK..(j - i - 1) * BLOCK + rows];
            apply(&mut r[i * p + j], col);
        }
        apply(&mut qtr[i], res);
        r[i * p + i] = beta;
    }
    dot(res, res)
}

/// `a . b` over the shorter, in four independent sums (a short dependency
/// chain).
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

fn check_model(model: &ExponentialPi, offset: f64, x: &[f64], step: usize) -> Result<()> {
    exponential_density(model.n, model.rho, model.lam, model.delta)?;
    crate::error::check_finite1("g0", model.g0)?;
    crate::error::check_finite1("g1", model.g1)?;
    crate::error::check_finite1("k", model.k)?;
    crate::error::check_finite1("offset", offset)?;
    crate::error::check_finite("x", x)?;
    if step == 0 {
        return Err(Error::NotPositive("step"));
    }
    Ok(())
}

/// Run the model over `x` and call `row(k, y_k, dy_k)` at the rows `start,
/// start + step, ...` (the derivatives in the order of [`PARAM_NAMES`]).
fn visit_rows(
    model: &ExponentialPi,
    offset: f64,
    x: &[f64],
    start: usize,
    step: usize,
    mut row: impl FnMut(usize, f64, &[f64; PARAMS]),
) -> Result<()> {
    let (r, w) = exponential_density(model.n, model.rho, model.lam, model.delta)?;
    // Plays in chunks of LANES (padded with plays of zero weight, whose terms
    // are exactly zero): fixed-size arrays the compiler keeps in vector registers.
    let chunks = model.n.div_ceil(LANES);
    let mut tables = alloc::vec![Chunk::default(); chunks];
    // per play: its threshold, its output, the input at its last clamp
    // (dp/dg0), whether it has clamped (dp/dg1) and the signed index of its
    // line (dp/drho)
    let mut plays = alloc::vec![PlayState::default(); chunks];
    for (j, (&rj, &wj)) in r.iter().zip(&w).enumerate() {
        let (c, l) = (&mut tables[j / LANES], j % LANES);
        let e = libm::exp(-model.delta * rj);
        plays[j / LANES].r[l] = rj;
        c.w[l] = wj;
        c.index[l] = (j + 1) as f64;
        c.dw_lam[l] = e * model.rho;
        c.dw_delta[l] = -rj * wj;
        c.dw_rho[l] = model.lam * e * (1.0 - model.delta * rj);
    }
    // a fixed number of chunks lives in registers across samples
    let m = (model.k, model.g0, model.g1, offset);
    match chunks {
        1 => run_fixed::<1>(&tables, &plays, m, x, start, step, &mut row),
        2 => run_fixed::<2>(&tables, &plays, m, x, start, step, &mut row),
        3 => run_fixed::<3>(&tables, &plays, m, x, start, step, &mut row),
        4 => run_fixed::<4>(&tables, &plays, m, x, start, step, &mut row),
        _ => run_chunks(&tables, &mut plays, m, x, start, step, &mut row),
    }
    Ok(())
}

/// [`run_chunks`] with `C` chunks in local arrays.
#[inline(always)]
fn run_fixed<const C: usize>(
    tables: &[Chunk],
    plays: &[PlayState],
    m: (f64, f64, f64, f64),
    x: &[f64],
    start: usize,
    step: usize,
    row: &mut impl FnMut(usize, f64, &[f64; PARAMS]),
) {
    let (Ok(t), Ok(p)) = (
        <[Chunk; C]>::try_from(tables),
        <[PlayState; C]>::try_from(plays),
    ) else {
        return;
    };
    let mut p = p;
    run_chunks(&t, &mut p, m, x, start, step, row);
}

/// The plays (in chunks) over `x`, calling `row` at the rows.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-parallel arrays, indexed alike
fn run_chunks(
    tables: &[Chunk],
    plays: &mut [PlayState],
    (k_lin, g0, g1, offset): (f64, f64, f64, f64),
    x: &[f64],
    start: usize,
    step: usize,
    row: &mut impl FnMut(usize, f64, &[f64; PARAMS]),
) {
    let mut next = start;
    for (k, &xk) in x.iter().enumerate() {
        let f = g0 * xk + g1;
        for (s, c) in plays.iter_mut().zip(tables) {
            // Branch-free: which plays clamp depends on the data, so branches
            // would be mispredicted; the selects below pick bits exactly.
            for l in 0..LANES {
                let hi = f + s.r[l];
                let lo = f - s.r[l];
                let held = s.p[l] < hi;
                let t = if held { s.p[l] } else { hi };
                let above = t > lo;
                s.p[l] = if above { t } else { lo };
                let clamped = !(held && above);
                // the line the play is on: lower (-j) when below, else upper (+j)
                let side = f64::from_bits(c.index[l].to_bits() ^ (u64::from(!above) << 63));
                s.dx[l] = select(clamped, xk, s.dx[l]);
                s.d1[l] = select(clamped, 1.0, s.d1[l]);
                s.dr[l] = select(clamped, side, s.dr[l]);
            }
        }
        if k == next {
            let mut acc = [[0.0; LANES]; PARAMS + 1];
            for (s, c) in plays.iter().zip(tables) {
                for l in 0..LANES {
                    acc[0][l] += c.w[l] * s.dx[l];
                    acc[1][l] += c.w[l] * s.d1[l];
                    acc[2][l] += c.dw_lam[l] * s.p[l];
                    acc[3][l] += c.dw_delta[l] * s.p[l];
                    acc[4][l] += c.w[l] * s.dr[l] + c.dw_rho[l] * s.p[l];
                    acc[5][l] += c.w[l] * s.p[l];
                }
            }
            let sum = |a: &[f64; LANES]| (a[0] + a[1]) + (a[2] + a[3]);
            let d = [
                k_lin * xk + sum(&acc[0]),
                k_lin + sum(&acc[1]),
                sum(&acc[2]),
                sum(&acc[3]),
                sum(&acc[4]),
            ];
            row(k, offset + k_lin * f + sum(&acc[5]), &d);
            next = next.saturating_add(step);
        }
    }
}

/// `if c { a } else { b }` by bit masks, without a branch.
#[inline(always)]
fn select(c: bool, a: f64, b: f64) -> f64 {
    let m = u64::from(c).wrapping_neg();
    f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// Plays per chunk.
const LANES: usize = 4;

/// The fixed tables of `LANES` plays.
#[derive(Clone, Copy, Default)]
struct Chunk {
    w: [f64; LANES],
    index: [f64; LANES],
    dw_lam: [f64; LANES],
    dw_delta: [f64; LANES],
    dw_rho: [f64; LANES],
}

/// The thresholds, outputs and derivatives of `LANES` plays.
#[derive(Clone, Copy, Default)]
struct PlayState {
    r: [f64; LANES],
    p: [f64; LANES],
    dx: [f64; LANES],
    d1: [f64; LANES],
    dr: [f64; LANES],
}

/// Number of rows `start, start + step, ...` below `len` (`step >= 1`).
pub fn row_count(len: usize, start: usize, step: usize) -> usize {
    if start >= len || step == 0 {
        0
    } else {
        (len - start - 1) / step + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::Operator;
    use crate::prandtl_ishlinskii::PrandtlIshlinskii;
    use std::vec;
    use std::vec::Vec;

    fn input(len: usize) -> Vec<f64> {
        (0..len)
            .map(|k| {
                let t = k as f64 / len as f64;
                (1.0 - 0.6 * t) * libm::sin(2.0 * core::f64::consts::PI * 5.0 * t)
                    + 0.05 * libm::sin(k as f64 * 1.7)
            })
            .collect()
    }

    const OFFSET: f64 = 0.2;

    fn model() -> ExponentialPi {
        ExponentialPi {
            n: 6,
            rho: 0.13,
            lam: 0.7,
            delta: -1.3,
            g0: 0.9,
            g1: 0.05,
            k: 1.1,
        }
    }

    fn run(m: &ExponentialPi, x: &[f64], start: usize, step: usize) -> (Vec<f64>, Vec<f64>) {
        let rows = row_count(x.len(), start, step);
        let (mut out, mut jac) = (vec![0.0; rows], vec![0.0; rows * PARAMS]);
        exponential_pi_jacobian(m, OFFSET, x, start, step, &mut out, &mut jac).unwrap();
        (out, jac)
    }

    #[test]
    fn output_is_the_model_output() {
        // one chunk, two (fixed-size paths) and six (the general path)
        for n in [3, 6, 21] {
            let m = ExponentialPi { n, ..model() };
            let x = input(3000);
            let h =
                PrandtlIshlinskii::exponential(m.n, m.rho, m.lam, m.delta, m.k, m.g0, m.g1, OFFSET)
                    .unwrap();
            let mut s = vec![0.0; m.n];
            let mut full = vec![0.0; x.len()];
            h.step_block(&mut s, &x, &mut full);
            let (out, _) = run(&m, &x, 7, 5);
            assert_eq!(out.len(), row_count(x.len(), 7, 5));
            for (i, &o) in out.iter().enumerate() {
                let want = full[7 + 5 * i];
                assert!((o - want).abs() <= 1e-13 * (1.0 + want.abs()), "{n} {i}");
            }
        }
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let m = model();
        let x = input(2000);
        let (_, jac) = run(&m, &x, 0, 3);
        let rows = jac.len() / PARAMS;
        for c in 0..PARAMS {
            let h = 1e-6;
            let shifted = |s: f64| {
                let mut q = m;
                match c {
                    0 => q.g0 += s,
                    1 => q.g1 += s,
                    2 => q.lam += s,
                    3 => q.delta += s,
                    _ => q.rho += s,
                }
                run(&q, &x, 0, 3).0
            };
            let (up, down) = (shifted(h), shifted(-h));
            let mut worst = 0.0f64;
            let mut scale = 0.0f64;
            for i in 0..rows {
                let fd = (up[i] - down[i]) / (2.0 * h);
                worst = worst.max((fd - jac[i * PARAMS + c]).abs());
                scale = scale.max(fd.abs());
            }
            // a corner crossed between the two shifted runs can make a few
            // samples' differences one-sided; everywhere else they agree
            assert!(
                worst <= 1e-5 * scale.max(1.0),
                "column {c}: {worst} vs {scale}"
            );
        }
    }

    #[test]
    fn reduced_problem_is_the_full_one() {
        let m = model();
        let x = input(1500);
        let z: Vec<f64> = x
            .iter()
            .map(|v| 0.8 * v + 0.1 * libm::sin(7.0 * v))
            .collect();
        let (start, step, drift, scale) = (11, 4, 0.3, 1.0 / 1500.0);
        let (out, jac) = run(&m, &x, start, step);
        let columns = [0, 2, 3, 4, 5, 6];
        let red = exponential_pi_reduced(&m, OFFSET, (drift, scale), &x, &z, start, step, &columns)
            .unwrap();
        let p = columns.len();
        // full residual and Jacobian, written out
        let rows: Vec<(f64, Vec<f64>)> = (0..out.len())
            .map(|i| {
                let k = start + step * i;
                let t = k as f64 * scale;
                let full = [
                    jac[i * PARAMS],
                    jac[i * PARAMS + 1],
                    jac[i * PARAMS + 2],
                    jac[i * PARAMS + 3],
                    jac[i * PARAMS + 4],
                    1.0,
                    t,
                ];
                (
                    out[i] + drift * t - z[k],
                    columns.iter().map(|&c| full[c]).collect(),
                )
            })
            .collect();
        // |res + J d|^2 = |qtr + R d|^2 + rest^2 for a few steps d
        for trial in 0..4 {
            let d: Vec<f64> = (0..p)
                .map(|j| 0.01 * libm::sin((trial * p + j) as f64))
                .collect();
            let full: f64 = rows
                .iter()
                .map(|(b, a)| {
                    let v = b + a.iter().zip(&d).map(|(x, y)| x * y).sum::<f64>();
                    v * v
                })
                .sum();
            let mut reduced = red.rest * red.rest;
            for i in 0..p {
                let v = red.qtr[i] + (0..p).map(|j| red.r[i * p + j] * d[j]).sum::<f64>();
                reduced += v * v;
            }
            assert!((full - reduced).abs() <= 1e-10 * full, "{full} {reduced}");
        }
        // R is upper triangular
        for i in 0..p {
            for j in 0..i {
                assert_eq!(red.r[i * p + j], 0.0);
            }
        }
        assert_eq!(
            exponential_pi_reduced(&m, OFFSET, (0.0, 1.0), &x, &z[1..], 0, 1, &[0]),
            Err(Error::LengthMismatch("z"))
        );
        assert_eq!(
            exponential_pi_reduced(&m, OFFSET, (0.0, 1.0), &x, &z, 0, 1, &[7]),
            Err(Error::OutOfRange("columns"))
        );
    }

    #[test]
    fn rows_and_errors() {
        assert_eq!(row_count(10, 0, 1), 10);
        assert_eq!(row_count(10, 9, 4), 1);
        assert_eq!(row_count(10, 10, 1), 0);
        assert_eq!(row_count(10, 3, 3), 3);
        let m = model();
        let x = input(10);
        let mut out = vec![0.0; 2];
        let mut jac = vec![0.0; 2 * PARAMS];
        assert_eq!(
            exponential_pi_jacobian(&m, OFFSET, &x, 0, 5, &mut out, &mut jac[..3]),
            Err(Error::LengthMismatch("jacobian"))
        );
        assert_eq!(
            exponential_pi_jacobian(&m, OFFSET, &x, 0, 4, &mut out, &mut jac),
            Err(Error::LengthMismatch("output"))
        );
        assert_eq!(
            exponential_pi_jacobian(&m, OFFSET, &x, 0, 0, &mut out, &mut jac),
            Err(Error::NotPositive("step"))
        );
        let bad = ExponentialPi { rho: 0.0, ..m };
        assert_eq!(
            exponential_pi_jacobian(&bad, OFFSET, &x, 0, 5, &mut out, &mut jac),
            Err(Error::NotPositive("rho"))
        );
    }
}
