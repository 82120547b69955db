//! What the linear parts of the multi-input models are made of: dense
//! matrices (validated once, multiplied without allocating) and the delay
//! lines of the inputs, with the limits that bound a model's size.
use alloc::vec::Vec;

use crate::error::{Error, Result};

/// Most inputs, outputs or nonlinearities a model may have.
pub const MAX_CHANNELS: usize = 64;

/// Most states a linear part may have (the step keeps its next state on the
/// stack, so that it never allocates).
pub const MAX_STATES: usize = 256;

/// Longest delay of one input, in samples.
pub const MAX_INPUT_DELAY: usize = 4096;

/// The longest scratch a step takes: the next state and the outputs, or
/// the state and the delayed inputs, side by side.
const SCRATCH: usize = MAX_STATES + MAX_CHANNELS;

/// Run `f` on a zeroed scratch slice of `len` values (at most `SCRATCH`)
/// on the stack, so that a step never allocates: from the smallest of three
/// sizes that holds it, since zeroing the largest for a few states would
/// cost more than the step's arithmetic.
#[inline(always)]
pub(crate) fn with_scratch<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    if len <= 8 {
        f(&mut [0.0; 8][..len])
    } else if len <= 32 {
        f(&mut [0.0; 32][..len])
    } else {
        f(&mut [0.0; SCRATCH][..len.min(SCRATCH)])
    }
}

/// A dense `rows x cols` matrix of finite numbers, stored column by column
/// (so that a product is a sum of scaled columns, which vectorises).
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl Matrix {
    /// The matrix named `name` of `rows` rows of `cols` numbers each, given
    /// row by row: `Expected(name, what)` when the shape differs (`what`
    /// says the shape expected), `NonFinite(name)`.
    pub fn from_rows(
        name: &'static str,
        rows: &[Vec<f64>],
        shape: (usize, usize),
        what: &'static str,
    ) -> Result<Matrix> {
        let (r, c) = shape;
        if rows.len() != r || rows.iter().any(|row| row.len() != c) {
            return Err(Error::Expected(name, what));
        }
        let mut data = alloc::vec![0.0; r * c];
        for (i, row) in rows.iter().enumerate() {
            crate::error::check_finite(name, row)?;
            for (j, &v) in row.iter().enumerate() {
                data[j * r + i] = v;
            }
        }
        Ok(Matrix {
            rows: r,
            cols: c,
            data,
        })
    }

    /// The `rows x cols` matrix of entries `f(i, j)` (the blocks of a
    /// partitioned matrix, put together once so that a step is one product).
    pub(crate) fn from_fn(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f64) -> Matrix {
        let mut data = alloc::vec![0.0; rows * cols];
        for j in 0..cols {
            for i in 0..rows {
                data[j * rows + i] = f(i, j);
            }
        }
        Matrix { rows, cols, data }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The entry of row `i` and column `j` (0 outside the matrix).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i < self.rows && j < self.cols {
            self.data[j * self.rows + i]
        } else {
            0.0
        }
    }

    /// The matrix row by row (what a model file holds).
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        (0..self.rows)
            .map(|i| (0..self.cols).map(|j| self.get(i, j)).collect())
            .collect()
    }

    /// `out += M x` (`x` of `cols`, `out` of `rows` values; extra elements
    /// are left alone).
    #[inline]
    pub fn mul_add(&self, x: &[f64], out: &mut [f64]) {
        if self.rows == 0 {
            return;
        }
        for (col, &xj) in self.data.chunks_exact(self.rows).zip(x) {
            for (o, a) in out.iter_mut().zip(col) {
                *o += a * xj;
            }
        }
    }
}

/// `Expected(name, ..)` unless every row of `rows` is as long as the first:
/// what a model file's matrix must be before a binding converts it.
#[cfg(feature = "serde")]
pub(crate) fn rectangular(name: &'static str, rows: &[Vec<f64>]) -> Result<()> {
    let cols = rows.first().map_or(0, Vec::len);
    if rows.iter().any(|r| r.len() != cols) {
        return Err(Error::Expected(
            name,
            "a matrix: a list of rows of one length",
        ));
    }
    Ok(())
}

/// The delay lines of a model's inputs: input `i` reaches the model
/// `delays[i]` samples late (from rest, the line holds zeros). The state of
/// line `i` is its last `delays[i]` inputs, oldest first.
#[derive(Debug, Clone, PartialEq)]
pub struct Delays {
    lens: Vec<usize>,
    total: usize,
}

impl Delays {
    /// Delay lines of `delays` samples for `inputs` inputs (no delays when
    /// `delays` is empty): `Expected("delays", ..)` for a list of another
    /// length, `AtMost("delays", MAX_INPUT_DELAY, "samples")`.
    pub fn new(delays: &[usize], inputs: usize) -> Result<Delays> {
        if delays.is_empty() {
            return Ok(Delays {
                lens: alloc::vec![0; inputs],
                total: 0,
            });
        }
        if delays.len() != inputs {
            return Err(Error::Expected(
                "delays",
                "one delay (in samples) per input",
            ));
        }
        if delays.iter().any(|&d| d > MAX_INPUT_DELAY) {
            return Err(Error::AtMost("delays", MAX_INPUT_DELAY, "samples"));
        }
        Ok(Delays {
            lens: delays.to_vec(),
            total: delays.iter().sum(),
        })
    }

    /// The delay of each input, in samples.
    pub fn lens(&self) -> &[usize] {
        &self.lens
    }

    /// The number of state values the lines take (the sum of the delays).
    pub fn state_len(&self) -> usize {
        self.total
    }

    /// Whether every delay is zero.
    pub fn is_none(&self) -> bool {
        self.total == 0
    }

    /// Push `u` into the lines (`state`, [`Delays::state_len`] values) and
    /// write what leaves them, the delayed inputs, to `out`.
    #[inline]
    pub fn apply(&self, state: &mut [f64], u: &[f64], out: &mut [f64]) {
        let mut rest = state;
        for ((&d, &x), o) in self.lens.iter().zip(u).zip(out.iter_mut()) {
            if d == 0 {
                *o = x;
                continue;
            }
            let take = d.min(rest.len());
            let (line, tail) = core::mem::take(&mut rest).split_at_mut(take);
            rest = tail;
            if line.len() < d {
                *o = f64::NAN;
                continue;
            }
            *o = line[0];
            line.copy_within(1.., 0);
            line[d - 1] = x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;

    #[test]
    fn a_product_is_the_sum_over_columns() {
        let m = Matrix::from_rows("m", &[vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]], (2, 3), "")
            .unwrap();
        let mut out = [1.0, -1.0];
        m.mul_add(&[1.0, 0.5, -2.0], &mut out);
        assert_eq!(out, [1.0 + 1.0 + 1.0 - 6.0, -1.0 + 4.0 + 2.5 - 12.0]);
        assert_eq!(m.to_rows(), vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
        let e = Matrix::from_rows("b", &[vec![1.0], vec![1.0, 2.0]], (2, 1), "two rows of one");
        assert_eq!(e, Err(Error::Expected("b", "two rows of one")));
        let e = Matrix::from_rows("b", &[vec![f64::NAN]], (1, 1), "");
        assert_eq!(e, Err(Error::NonFinite("b")));
    }

    #[test]
    fn each_line_delays_its_input_by_its_own_count() {
        let d = Delays::new(&[0, 2, 1], 3).unwrap();
        let mut s = vec![0.0; d.state_len()];
        let mut out = [0.0; 3];
        let mut seen = vec![];
        for k in 1..=4 {
            let x = k as f64;
            d.apply(&mut s, &[x, 10.0 * x, 100.0 * x], &mut out);
            seen.push(out);
        }
        assert_eq!(
            seen,
            vec![
                [1.0, 0.0, 0.0],
                [2.0, 0.0, 100.0],
                [3.0, 10.0, 200.0],
                [4.0, 20.0, 300.0]
            ]
        );
        assert_eq!(
            Delays::new(&[1], 2),
            Err(Error::Expected(
                "delays",
                "one delay (in samples) per input"
            ))
        );
        assert_eq!(
            Delays::new(&[MAX_INPUT_DELAY + 1], 1),
            Err(Error::AtMost("delays", MAX_INPUT_DELAY, "samples"))
        );
    }
}
