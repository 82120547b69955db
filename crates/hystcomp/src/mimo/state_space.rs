//! A discrete multi-input multi-output state space with per-input delays:
//!
//! ```text
//! x[k+1] = A x[k] + B u_d[k],   y[k] = C x[k] + D u_d[k],
//! u_d,i[k] = u_i[k - delays[i]]
//! ```
//!
//! `A` is `n x n`, `B` `n x m`, `C` `p x n`, `D` `p x m` (`p` outputs by `m`
//! inputs, `n` states, possibly none), at sample time `dt`. From rest the
//! state and the delay lines are zero. The state vector is `x` then each
//! input's delay line (its last `delays[i]` inputs, oldest first). About an
//! operating point ([`OperatingPoint`](super::OperatingPoint)), `u` above is
//! the deviation `u - input_offset` and `y + output_offset` the output.
use alloc::vec::Vec;

use super::linear::{with_scratch, Delays, Matrix, MAX_CHANNELS, MAX_STATES};
use super::operator::{lengths_fit, MimoOperator};
use crate::error::check_count as count;
use crate::error::{Error, Result};

/// The shapes the matrices must have, in the words of the errors.
const A_SHAPE: &str = "a square n x n matrix (n states, one row per state)";
const B_SHAPE: &str = "an n x m matrix: one row per state (as many as a has), one entry per input";
const C_SHAPE: &str = "a p x n matrix: one row per output (as many as d has), one entry per state";
const D_SHAPE: &str = "a p x m matrix: one row per output, one entry per input, every row as long";

/// A discrete state space and its input delays, validated; see the module
/// documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    a: Matrix,
    b: Matrix,
    c: Matrix,
    d: Matrix,
    /// `[A B; C D]`: a step is `[x_next; y] = [A B; C D] [x; u_d]`.
    abcd: Matrix,
    delays: Delays,
    dt: f64,
    point: super::OperatingPoint,
}

impl StateSpace {
    /// The state space of the matrices given row by row. The shape comes
    /// from `d` (`p` rows of `m`; at least one of each, at most
    /// [`MAX_CHANNELS`]) and `a` (`n` rows, at most [`MAX_STATES`]; none for
    /// a static gain); `delays` is empty (none) or one count per input, at
    /// most [`MAX_INPUT_DELAY`](super::MAX_INPUT_DELAY) each; `dt` a sample
    /// time. Errors name the matrix at fault (`Expected("b", ..)` for a
    /// wrong shape, `NonFinite("c")`, ...).
    pub fn new(
        a: &[Vec<f64>],
        b: &[Vec<f64>],
        c: &[Vec<f64>],
        d: &[Vec<f64>],
        delays: &[usize],
        dt: f64,
    ) -> Result<StateSpace> {
        let (p, m, n) = shape(a, d)?;
        let a = Matrix::from_rows("a", a, (n, n), A_SHAPE)?;
        let b = Matrix::from_rows("b", b, (n, m), B_SHAPE)?;
        let c = Matrix::from_rows("c", c, (p, n), C_SHAPE)?;
        let d = Matrix::from_rows("d", d, (p, m), D_SHAPE)?;
        let delays = Delays::new(delays, m)?;
        let dt = crate::error::SampleTime::check("dt", dt)?;
        let abcd = Matrix::from_fn(n + p, n + m, |i, j| match (i < n, j < n) {
            (true, true) => a.get(i, j),
            (true, false) => b.get(i, j - n),
            (false, true) => c.get(i - n, j),
            (false, false) => d.get(i - n, j - n),
        });
        Ok(StateSpace {
            a,
            b,
            c,
            d,
            abcd,
            delays,
            dt,
            point: super::OperatingPoint::default(),
        })
    }

    super::operating_point::operating_point_methods!();

    /// Number of states `n`.
    pub fn order(&self) -> usize {
        self.a.rows()
    }

    /// `A`.
    pub fn a(&self) -> &Matrix {
        &self.a
    }

    /// `B`.
    pub fn b(&self) -> &Matrix {
        &self.b
    }

    /// `C`.
    pub fn c(&self) -> &Matrix {
        &self.c
    }

    /// `D`.
    pub fn d(&self) -> &Matrix {
        &self.d
    }

    /// The input delays, in samples.
    pub fn delays(&self) -> &Delays {
        &self.delays
    }

    /// Whether input `j` reaches the outputs in the sample it is applied:
    /// no delay and a non-zero column of `D`.
    pub(crate) fn input_feeds_through(&self, j: usize) -> bool {
        self.delays.lens().get(j) == Some(&0)
            && (0..self.outputs()).any(|i| self.d.get(i, j) != 0.0)
    }

    /// Whether input `j` enters without delay (its delay is 0).
    pub(crate) fn undelayed(&self, j: usize) -> bool {
        self.delays.lens().get(j) == Some(&0)
    }

    /// One step of the dynamics (the operating point left to the caller)
    /// with `extra(xu, out, rest)` adding to `out = [x_next; y] = [A B; C D]
    /// xu` what a model adds to the linear part (the LFR's `B_w w` and `D_yw
    /// w`), where `xu = [x; u_d]` and `rest` is the state after the delay
    /// lines (the LFR's nonlinearities'). The state is `x`, the delay lines,
    /// then `rest`.
    #[inline]
    pub(crate) fn step_with(
        &self,
        state: &mut [f64],
        u: &[f64],
        y: &mut [f64],
        extra: impl FnOnce(&[f64], &mut [f64], &mut [f64]),
    ) {
        let (n, m, p) = (self.order(), self.d.cols(), self.d.rows());
        let (x, rest) = state.split_at_mut(n);
        let (lines, tail) = rest.split_at_mut(self.delays.state_len());
        with_scratch(n + m, |xu| {
            let (xs, ud) = xu.split_at_mut(n);
            xs.copy_from_slice(x);
            if self.delays.is_none() {
                ud.copy_from_slice(u);
            } else {
                self.delays.apply(lines, u, ud);
            }
            with_scratch(n + p, |out| {
                self.abcd.mul_add(xu, out);
                extra(xu, out, tail);
                x.copy_from_slice(&out[..n]);
                y.copy_from_slice(&out[n..]);
            })
        })
    }
}

/// `(p, m, n)` of matrices `a` and `d`, bounded.
fn shape(a: &[Vec<f64>], d: &[Vec<f64>]) -> Result<(usize, usize, usize)> {
    count("d", d.len(), MAX_CHANNELS, "outputs (rows)")?;
    let m = d[0].len();
    count("d", m, MAX_CHANNELS, "inputs (columns)")?;
    if a.len() > MAX_STATES {
        return Err(Error::AtMost("a", MAX_STATES, "states"));
    }
    Ok((d.len(), m, a.len()))
}

impl MimoOperator for StateSpace {
    fn inputs(&self) -> usize {
        self.d.cols()
    }

    fn outputs(&self) -> usize {
        self.d.rows()
    }

    fn state_len(&self) -> usize {
        self.order() + self.delays.state_len()
    }

    fn sample_time(&self) -> f64 {
        self.dt
    }

    fn init_state(&self, state: &mut [f64]) {
        state.fill(0.0);
    }

    #[inline]
    fn step_vec(&self, state: &mut [f64], u: &[f64], y: &mut [f64]) {
        if !lengths_fit(self, state, u, y) {
            return;
        }
        self.point
            .around(u, y, |v, y| self.step_with(state, v, y, |_, _, _| {}));
    }

    /// `D`'s entries on the inputs without delay (a delayed input reaches
    /// the output samples later).
    fn feeds_through(&self) -> bool {
        (0..self.inputs()).any(|j| self.input_feeds_through(j))
    }
}

// The state space's model-file params: its matrices row by row, its sample
// time and its input delays.
model_file_params! {
    use super::StateSpace;

    /// `"StateSpace"`: `{"a": [[number]] (n x n), "b": (n x m), "c": (p x n),
    /// "d": (p x m), "dt": number, "delays": [count] (one per input; default
    /// none), "input_offset": [number] (m), "output_offset": [number] (p)
    /// (the operating point; default zeros)}`, each matrix a list of rows.
    pub struct StateSpaceParams {
        /// `A`, row by row (`[]` for no state).
        pub a: Vec<Vec<f64>>,
        /// `B`, row by row.
        pub b: Vec<Vec<f64>>,
        /// `C`, row by row.
        pub c: Vec<Vec<f64>>,
        /// `D`, row by row: its shape gives the outputs and the inputs.
        pub d: Vec<Vec<f64>>,
        /// Sample time in seconds.
        pub dt: f64,
        /// Each input's delay in samples (default: none).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub delays: Option<Vec<u64>>,
        /// The operating point's input, one value per input (default: zeros).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub input_offset: Option<Vec<f64>>,
        /// The operating point's output, one value per output (default: zeros).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub output_offset: Option<Vec<f64>>,
    }

    impl PlainParams for StateSpaceParams {
        /// The counts that bound the work of building: the outputs, inputs,
        /// states, delays.
        fn check(&self, kind: &str) -> Result<(), FileError> {
            super::shape(&self.a, &self.d).map_err(core(kind))?;
            for (name, m) in [("a", &self.a), ("b", &self.b), ("c", &self.c), ("d", &self.d)] {
                crate::mimo::linear::rectangular(name, m).map_err(core(kind))?;
            }
            if let Some(d) = &self.delays {
                let long = d.iter().any(|&x| x > crate::mimo::MAX_INPUT_DELAY as u64);
                if d.len() > crate::mimo::MAX_CHANNELS || long {
                    let e = Error::AtMost("delays", crate::mimo::MAX_INPUT_DELAY, "samples");
                    return Err(FileError::from_core(kind, e));
                }
            }
            let (u0, y0) = (self.input_offset.as_deref(), self.output_offset.as_deref());
            crate::mimo::operating_point::check_offsets(u0, y0).map_err(core(kind))
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            Ok(Model::StateSpace(self.linear().map_err(core(kind))?))
        }
    }

    impl StateSpaceParams {
        /// The state space of these params.
        pub fn linear(&self) -> crate::error::Result<StateSpace> {
            let delays: Vec<usize> = self
                .delays
                .iter()
                .flatten()
                .map(|&d| usize::try_from(d).unwrap_or(usize::MAX))
                .collect();
            StateSpace::new(&self.a, &self.b, &self.c, &self.d, &delays, self.dt)?
                .with_offsets(self.input_offset.as_deref(), self.output_offset.as_deref())
        }

        /// The params of a state space (what a file of it holds).
        pub fn of(ss: &StateSpace) -> StateSpaceParams {
            let lens = ss.delays().lens();
            StateSpaceParams {
                a: ss.a().to_rows(),
                b: ss.b().to_rows(),
                c: ss.c().to_rows(),
                d: ss.d().to_rows(),
                dt: ss.dt,
                delays: (!ss.delays().is_none()).then(|| lens.iter().map(|&d| d as u64).collect()),
                input_offset: ss.point.input().map(<[f64]>::to_vec),
                output_offset: ss.point.output().map(<[f64]>::to_vec),
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mimo::operator::run_steps;
    use std::vec;

    /// A 2-state, 2-input, 3-output system.
    pub(crate) fn example(delays: &[usize]) -> StateSpace {
        StateSpace::new(
            &[vec![0.9, 0.1], vec![-0.2, 0.7]],
            &[vec![1.0, 0.0], vec![0.5, -1.0]],
            &[vec![1.0, 0.0], vec![0.0, 1.0], vec![0.3, 0.3]],
            &[vec![0.0, 0.1], vec![0.2, 0.0], vec![0.0, 0.0]],
            delays,
            1e-3,
        )
        .unwrap()
    }

    /// The equations of the module documentation, written out with indices.
    fn reference(u: &[[f64; 2]], delays: [usize; 2]) -> Vec<[f64; 3]> {
        let a = [[0.9, 0.1], [-0.2, 0.7]];
        let b = [[1.0, 0.0], [0.5, -1.0]];
        let c = [[1.0, 0.0], [0.0, 1.0], [0.3, 0.3]];
        let d = [[0.0, 0.1], [0.2, 0.0], [0.0, 0.0]];
        let mut x = [0.0; 2];
        let mut out = vec![];
        for k in 0..u.len() {
            let ud: [f64; 2] = core::array::from_fn(|i| {
                if k >= delays[i] {
                    u[k - delays[i]][i]
                } else {
                    0.0
                }
            });
            let y =
                core::array::from_fn(|i| (0..2).map(|j| c[i][j] * x[j] + d[i][j] * ud[j]).sum());
            x = core::array::from_fn(|i| (0..2).map(|j| a[i][j] * x[j] + b[i][j] * ud[j]).sum());
            out.push(y);
        }
        out
    }

    #[test]
    fn steps_follow_the_equations_with_delays() {
        let u: Vec<[f64; 2]> = (0..50)
            .map(|k| [(k as f64 * 0.3).sin(), (k as f64 * 0.11).cos()])
            .collect();
        let flat: Vec<f64> = u.iter().flatten().copied().collect();
        for delays in [[0, 0], [3, 1]] {
            let ss = example(&delays);
            let y = run_steps(&ss, &flat);
            let want: Vec<f64> = reference(&u, delays).into_iter().flatten().collect();
            for (a, b) in y.iter().zip(&want) {
                assert!((a - b).abs() < 1e-12, "{a} vs {b}");
            }
            // the block form gives the same, bit for bit
            let mut s = vec![0.0; ss.state_len()];
            let mut block = vec![0.0; y.len()];
            ss.step_block_vec(&mut s, &flat, &mut block);
            assert!(block
                .iter()
                .zip(&y)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn bad_shapes_name_the_matrix() {
        let ok = || example(&[]);
        let _ = ok();
        let a = vec![vec![0.5, 0.0], vec![0.0, 0.5]];
        let b = vec![vec![1.0], vec![1.0]];
        let c = vec![vec![1.0, 1.0]];
        let d = vec![vec![0.0]];
        let new = |a: &[Vec<f64>], b: &[Vec<f64>], c: &[Vec<f64>], d: &[Vec<f64>]| {
            StateSpace::new(a, b, c, d, &[], 1e-3)
                .map(|_| ())
                .map_err(|e| e.parameter())
        };
        assert_eq!(new(&a, &b, &c, &d), Ok(()));
        assert_eq!(new(&a[..1], &b, &c, &d), Err("a"));
        assert_eq!(new(&a, &b[..1], &c, &d), Err("b"));
        assert_eq!(new(&a, &b, &[vec![1.0]], &d), Err("c"));
        assert_eq!(new(&a, &b, &c, &[]), Err("d"));
        assert_eq!(new(&a, &b, &c, &[vec![]]), Err("d"));
        assert_eq!(new(&a, &b, &c, &[vec![f64::NAN]]), Err("d"));
        let e = StateSpace::new(&a, &b, &c, &d, &[1, 2], 1e-3).unwrap_err();
        assert_eq!(e.parameter(), "delays");
        let e = StateSpace::new(&a, &b, &c, &d, &[], 0.0).unwrap_err();
        assert_eq!(e, Error::NotPositive("dt"));
        // a static gain has no state
        let g = StateSpace::new(&[], &[], &[vec![]], &[vec![2.0]], &[1], 1e-3).unwrap();
        assert_eq!(run_steps(&g, &[1.0, 2.0, 3.0]), vec![0.0, 2.0, 4.0]);
    }

    #[test]
    fn wrong_lengths_give_nan_and_leave_the_state() {
        let ss = example(&[]);
        let mut s = vec![1.0; ss.state_len()];
        let mut y = [0.0; 3];
        ss.step_vec(&mut s, &[1.0], &mut y);
        assert!(y.iter().all(|v| v.is_nan()));
        assert_eq!(s, vec![1.0; 2]);
        let mut spare = vec![0.0; 2];
        assert!(!ss.step_vec_finite(&mut s, &mut spare, &[f64::NAN, 0.0], &mut y));
        assert_eq!(s, vec![1.0; 2]);
        assert!(ss.step_vec_finite(&mut s, &mut spare, &[1.0, 0.0], &mut y));
        // an input that overflows the state, while this sample's output (from
        // the old state and D) is still finite: refused
        let before = s.clone();
        let mut plain = s.clone();
        ss.step_vec(&mut plain, &[1.7e308, -1.7e308], &mut y);
        assert!(y.iter().all(|v| v.is_finite()) && plain.iter().any(|v| !v.is_finite()));
        assert!(!ss.step_vec_finite(&mut s, &mut spare, &[1.7e308, -1.7e308], &mut y));
        assert_eq!(s, before);
    }
}
