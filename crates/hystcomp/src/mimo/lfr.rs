//! A linear fractional representation: a multi-input state space with
//! nonlinear SISO blocks inside its loop,
//!
//! ```text
//! x[k+1] = A x + B_u u_d + B_w w,    y = C_y x + D_yu u_d + D_yw w,
//! z = C_z x + D_zu u_d,              w_j = N_j[z_j]
//! ```
//!
//! where `(A, B_u, C_y, D_yu)` and the input delays (`u_d`) are a
//! [`StateSpace`] (the linear part) and each `N_j` any operator kind of the
//! registry (static or hysteretic: the actuators' hysteresis, an
//! amplitude-dependent stiffness). `z` does not depend on `w` (`D_zw = 0`),
//! so there is no algebraic loop: each sample computes `z`, then `w`, then
//! `y` and the next state. A [`Hammerstein`](super::Hammerstein) model is
//! the special case `C_z = 0`, `D_zu = I`, `D_yu = 0`, `B_u = 0`.
//!
//! The state vector is the linear part's (`x`, then the delay lines), then
//! each nonlinearity's state in turn. About an operating point
//! ([`OperatingPoint`](super::OperatingPoint)), `u` above is the deviation
//! `u - input_offset` and `y + output_offset` the output; the linear part
//! itself has none.
use alloc::vec::Vec;

use super::hammerstein::{check_each, init_each, same_sample_time, step_each};
use super::linear::{with_scratch, Matrix, MAX_CHANNELS};
use super::operator::{lengths_fit, MimoOperator};
use super::state_space::StateSpace;
use crate::error::check_count as count;
use crate::error::{Error, Result};
use crate::{AnyOperator, Operator};

const B_W: &str = "an n x q matrix: one row per state of the linear part, one entry per \
     nonlinearity";
const D_YW: &str = "a p x q matrix: one row per output of the linear part, one entry per \
     nonlinearity";
const C_Z: &str =
    "a q x n matrix: one row per nonlinearity, one entry per state of the linear part";
const D_ZU: &str =
    "a q x m matrix: one row per nonlinearity, one entry per input of the linear part";
const SAME_DT: &str = "the linear part's sample time dt in every timed nonlinearity";

/// An LFR model, validated; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Lfr {
    linear: StateSpace,
    b_w: Matrix,
    d_yw: Matrix,
    c_z: Matrix,
    d_zu: Matrix,
    /// `[C_z D_zu]`: `z = [C_z D_zu] [x; u_d]`.
    loop_in: Matrix,
    /// `[B_w; D_yw]`: what `w` adds to `[x_next; y]`.
    loop_out: Matrix,
    nonlinearities: Vec<AnyOperator>,
    nonlinear_len: usize,
    point: super::OperatingPoint,
}

/// The loop matrices of an [`Lfr`], row by row.
#[derive(Debug, Clone, Copy)]
pub struct LoopMatrices<'a> {
    /// `B_w` (`n x q`).
    pub b_w: &'a [Vec<f64>],
    /// `D_yw` (`p x q`).
    pub d_yw: &'a [Vec<f64>],
    /// `C_z` (`q x n`).
    pub c_z: &'a [Vec<f64>],
    /// `D_zu` (`q x m`).
    pub d_zu: &'a [Vec<f64>],
}

impl Lfr {
    /// The LFR of `linear`, the loop matrices and the `q` nonlinearities
    /// (at least one, at most [`MAX_CHANNELS`]); errors name the matrix
    /// whose shape is wrong (`Expected("c_z", ..)`), `nonlinearities`, or
    /// `linear` when it has an operating point (the model's own is
    /// [`Lfr::with_offsets`]).
    pub fn new(
        linear: StateSpace,
        m: LoopMatrices<'_>,
        nonlinearities: Vec<AnyOperator>,
    ) -> Result<Lfr> {
        let q = nonlinearities.len();
        count("nonlinearities", q, MAX_CHANNELS, "nonlinearities")?;
        super::operating_point::check_inner(&linear)?;
        let (n, p, inputs) = (linear.order(), linear.outputs(), linear.inputs());
        let b_w = Matrix::from_rows("b_w", m.b_w, (n, q), B_W)?;
        let d_yw = Matrix::from_rows("d_yw", m.d_yw, (p, q), D_YW)?;
        let c_z = Matrix::from_rows("c_z", m.c_z, (q, n), C_Z)?;
        let d_zu = Matrix::from_rows("d_zu", m.d_zu, (q, inputs), D_ZU)?;
        same_sample_time(
            &nonlinearities,
            linear.sample_time(),
            "nonlinearities",
            SAME_DT,
        )?;
        let nonlinear_len = nonlinearities.iter().map(|o| o.state_len()).sum();
        let loop_in = Matrix::from_fn(q, n + inputs, |i, j| {
            if j < n {
                c_z.get(i, j)
            } else {
                d_zu.get(i, j - n)
            }
        });
        let loop_out = Matrix::from_fn(n + p, q, |i, j| {
            if i < n {
                b_w.get(i, j)
            } else {
                d_yw.get(i - n, j)
            }
        });
        Ok(Lfr {
            linear,
            b_w,
            d_yw,
            c_z,
            d_zu,
            loop_in,
            loop_out,
            nonlinearities,
            nonlinear_len,
            point: super::OperatingPoint::default(),
        })
    }

    super::operating_point::operating_point_methods!();

    /// The linear part `(A, B_u, C_y, D_yu)` with the input delays.
    pub fn linear(&self) -> &StateSpace {
        &self.linear
    }

    /// `B_w`.
    pub fn b_w(&self) -> &Matrix {
        &self.b_w
    }

    /// `D_yw`.
    pub fn d_yw(&self) -> &Matrix {
        &self.d_yw
    }

    /// `C_z`.
    pub fn c_z(&self) -> &Matrix {
        &self.c_z
    }

    /// `D_zu`.
    pub fn d_zu(&self) -> &Matrix {
        &self.d_zu
    }

    /// The nonlinearities `N_j`.
    pub fn nonlinearities(&self) -> &[AnyOperator] {
        &self.nonlinearities
    }
}

impl MimoOperator for Lfr {
    fn inputs(&self) -> usize {
        self.linear.inputs()
    }

    fn outputs(&self) -> usize {
        self.linear.outputs()
    }

    fn state_len(&self) -> usize {
        self.linear.state_len() + self.nonlinear_len
    }

    fn sample_time(&self) -> f64 {
        self.linear.sample_time()
    }

    fn init_state(&self, state: &mut [f64]) {
        let n = self.linear.state_len().min(state.len());
        let (lin, nl) = state.split_at_mut(n);
        self.linear.init_state(lin);
        init_each(&self.nonlinearities, nl);
    }

    #[inline]
    fn step_vec(&self, state: &mut [f64], u: &[f64], y: &mut [f64]) {
        if !lengths_fit(self, state, u, y) {
            return;
        }
        let q = self.nonlinearities.len();
        self.point.around(u, y, |u, y| {
            self.linear.step_with(state, u, y, |xu, out, nl| {
                with_scratch(2 * q, |zw| {
                    let (z, w) = zw.split_at_mut(q);
                    self.loop_in.mul_add(xu, z);
                    step_each(&self.nonlinearities, nl, z, w);
                    self.loop_out.mul_add(w, out);
                })
            })
        });
    }

    /// The linear part's `D_yu`, or a path `u -> z -> w -> y` in the same
    /// sample: an undelayed input with a non-zero `D_zu` entry into a
    /// nonlinearity whose column of `D_yw` is non-zero.
    fn feeds_through(&self) -> bool {
        let (p, q, m) = (self.outputs(), self.nonlinearities.len(), self.inputs());
        self.linear.feeds_through()
            || (0..q).any(|i| {
                (0..p).any(|o| self.d_yw.get(o, i) != 0.0)
                    && (0..m).any(|j| self.linear.undelayed(j) && self.d_zu.get(i, j) != 0.0)
            })
    }

    /// The length, the linear part's check, then each nonlinearity's own
    /// check of its part.
    fn check_state(&self, state: &[f64]) -> Result<()> {
        if state.len() != self.state_len() {
            return Err(Error::BadState("state"));
        }
        let (lin, nl) = state.split_at(self.linear.state_len());
        self.linear.check_state(lin)?;
        check_each(&self.nonlinearities, nl)
    }
}

// The LFR's params: its linear part (a nested StateSpace), the loop
// matrices row by row and the nonlinearities (nested models).
model_file_params! {
    use super::{LoopMatrices, Lfr};
    params LfrParams;

    /// `"LFR"`: `{"linear": model, "b_w": [[number]] (n x q), "d_yw": (p x q),
    /// "c_z": (q x n), "d_zu": (q x m), "nonlinearities": [model, ...]}`: the
    /// linear part a whole `"StateSpace"` model file (`A`, `B_u`, `C_y`,
    /// `D_yu`, `dt`, the input delays; no offsets), each nonlinearity a whole
    /// model file of an operator kind; optional `"input_offset": [number]`
    /// (m) and `"output_offset": [number]` (p), the operating point (default
    /// zeros).
    #[derive(Debug, Clone, PartialEq)]
    pub struct LfrParams {
        /// The linear part's params (a `"StateSpace"`).
        pub linear: Box<Params>,
        /// The linear part's `meta` block.
        pub linear_meta: Option<Meta>,
        /// `B_w`, row by row.
        pub b_w: Vec<Vec<f64>>,
        /// `D_yw`, row by row.
        pub d_yw: Vec<Vec<f64>>,
        /// `C_z`, row by row.
        pub c_z: Vec<Vec<f64>>,
        /// `D_zu`, row by row.
        pub d_zu: Vec<Vec<f64>>,
        /// The nonlinearities' params.
        pub nonlinearities: Vec<Params>,
        /// The nonlinearities' `meta` blocks, one per nonlinearity.
        pub metas: Vec<Option<Meta>>,
        /// The operating point's input, one value per input (default: zeros).
        pub input_offset: Option<Vec<f64>>,
        /// The operating point's output, one value per output (default: zeros).
        pub output_offset: Option<Vec<f64>>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct LfrRaw<'a> {
        #[serde(borrow)]
        linear: &'a RawValue,
        b_w: Vec<Vec<f64>>,
        d_yw: Vec<Vec<f64>>,
        c_z: Vec<Vec<f64>>,
        d_zu: Vec<Vec<f64>>,
        #[serde(borrow)]
        nonlinearities: Vec<&'a RawValue>,
        #[serde(default)]
        input_offset: Option<Vec<f64>>,
        #[serde(default)]
        output_offset: Option<Vec<f64>>,
    }

    impl KindParams for LfrParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            use crate::mimo::hammerstein::{nested_linear, nested_list};
            let r: LfrRaw<'_> = typed(kind, raw)?;
            for (name, m) in [("b_w", &r.b_w), ("d_yw", &r.d_yw), ("c_z", &r.c_z), ("d_zu", &r.d_zu)] {
                crate::mimo::linear::rectangular(name, m).map_err(core(kind))?;
            }
            let (u0, y0) = (r.input_offset.as_deref(), r.output_offset.as_deref());
            crate::mimo::operating_point::check_offsets(u0, y0).map_err(core(kind))?;
            let (linear, linear_meta) = nested_linear(kind, r.linear)?;
            let (nonlinearities, metas) = nested_list(kind, "nonlinearities", &r.nonlinearities)?;
            Ok(LfrParams {
                linear,
                linear_meta,
                b_w: r.b_w,
                d_yw: r.d_yw,
                c_z: r.c_z,
                d_zu: r.d_zu,
                nonlinearities,
                metas,
                input_offset: r.input_offset,
                output_offset: r.output_offset,
            })
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            let meta = self.linear_meta.as_ref();
            f("linear", Field::Model(Kind::StateSpace, &self.linear, meta));
            f("b_w", Field::Grid(&self.b_w));
            f("d_yw", Field::Grid(&self.d_yw));
            f("c_z", Field::Grid(&self.c_z));
            f("d_zu", Field::Grid(&self.d_zu));
            f("nonlinearities", Field::Models(&self.nonlinearities, &self.metas));
            crate::mimo::hammerstein::offset_fields(&self.input_offset, &self.output_offset, f);
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            use crate::mimo::hammerstein::{build_linear, build_operators};
            let linear = build_linear(kind, &self.linear)?;
            let nl = build_operators(kind, "nonlinearities", &self.nonlinearities)?;
            let m = LoopMatrices {
                b_w: &self.b_w,
                d_yw: &self.d_yw,
                c_z: &self.c_z,
                d_zu: &self.d_zu,
            };
            let (u0, y0) = (self.input_offset.as_deref(), self.output_offset.as_deref());
            let model = Lfr::new(linear, m, nl)
                .and_then(|l| l.with_offsets(u0, y0))
                .map_err(core(kind))?;
            Ok(Model::Lfr(model))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mimo::operator::run_steps;
    use crate::{Affine, Play};
    use std::vec;

    fn linear() -> StateSpace {
        StateSpace::new(
            &[vec![0.6, 0.2], vec![-0.1, 0.7]],
            &[vec![1.0, 0.0], vec![0.0, 1.0]],
            &[vec![1.0, 0.5]],
            &[vec![0.0, 0.05]],
            &[0, 2],
            1e-3,
        )
        .unwrap()
    }

    /// The tests' loop of one nonlinearity around [`linear`]: `z = x_0 - 0.5
    /// x_1 + 0.2 u_0`, its output `w` entering the state by `(0.3, -0.2)` and
    /// the output by 0.4.
    struct OneLoop {
        b_w: Vec<Vec<f64>>,
        d_yw: Vec<Vec<f64>>,
        c_z: Vec<Vec<f64>>,
        d_zu: Vec<Vec<f64>>,
    }

    impl OneLoop {
        fn new() -> Self {
            OneLoop {
                b_w: vec![vec![0.3], vec![-0.2]],
                d_yw: vec![vec![0.4]],
                c_z: vec![vec![1.0, -0.5]],
                d_zu: vec![vec![0.2, 0.0]],
            }
        }

        fn matrices(&self) -> LoopMatrices<'_> {
            LoopMatrices {
                b_w: &self.b_w,
                d_yw: &self.d_yw,
                c_z: &self.c_z,
                d_zu: &self.d_zu,
            }
        }
    }

    #[test]
    fn follows_the_equations_sample_by_sample() {
        // one play inside the loop, fed by the first state and the first input
        let one = OneLoop::new();
        let m = one.matrices();
        let play = Play::new(0.1, 0.0).unwrap();
        let lfr = Lfr::new(linear(), m, vec![AnyOperator::Play(play)]).unwrap();
        let u: Vec<[f64; 2]> = (0..80)
            .map(|k| [(k as f64 * 0.2).sin(), 0.5 * (k as f64 * 0.05).cos()])
            .collect();
        let flat: Vec<f64> = u.iter().flatten().copied().collect();
        let got = run_steps(&lfr, &flat);
        // the equations written out, the play as max(z - r, min(z + r, w))
        let (a, bu, cy, dyu) = (
            [[0.6, 0.2], [-0.1, 0.7]],
            [[1.0, 0.0], [0.0, 1.0]],
            [1.0, 0.5],
            [0.0, 0.05],
        );
        let mut x = [0.0f64; 2];
        let mut wp = 0.0f64;
        for k in 0..u.len() {
            let ud = [u[k][0], if k >= 2 { u[k - 2][1] } else { 0.0 }];
            let z = x[0] - 0.5 * x[1] + 0.2 * ud[0];
            wp = (z - 0.1).max((z + 0.1).min(wp));
            let y = cy[0] * x[0] + cy[1] * x[1] + dyu[0] * ud[0] + dyu[1] * ud[1] + 0.4 * wp;
            assert!((got[k] - y).abs() < 1e-12, "{k}: {} vs {y}", got[k]);
            let bw = [0.3, -0.2];
            x = core::array::from_fn(|i| {
                a[i][0] * x[0] + a[i][1] * x[1] + bu[i][0] * ud[0] + bu[i][1] * ud[1] + bw[i] * wp
            });
        }
    }

    #[test]
    fn a_hammerstein_is_the_special_case() {
        // B_u = 0, D_yu = 0, C_z = 0, D_zu = I: the nonlinearities act on the
        // inputs and feed the linear part through B_w and D_yw
        let b = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let d = vec![vec![0.0, 0.05]];
        let zero_b = vec![vec![0.0, 0.0], vec![0.0, 0.0]];
        let lin0 = StateSpace::new(
            &[vec![0.6, 0.2], vec![-0.1, 0.7]],
            &zero_b,
            &[vec![1.0, 0.5]],
            &[vec![0.0, 0.0]],
            &[],
            1e-3,
        )
        .unwrap();
        let eye = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let zc = vec![vec![0.0, 0.0], vec![0.0, 0.0]];
        let nl = vec![
            AnyOperator::Play(Play::new(0.2, 0.0).unwrap()),
            AnyOperator::Affine(Affine::new(2.0, 0.1).unwrap()),
        ];
        let m = LoopMatrices {
            b_w: &b,
            d_yw: &d,
            c_z: &zc,
            d_zu: &eye,
        };
        let lfr = Lfr::new(lin0, m, nl.clone()).unwrap();
        let lin = StateSpace::new(
            &[vec![0.6, 0.2], vec![-0.1, 0.7]],
            &b,
            &[vec![1.0, 0.5]],
            &d,
            &[],
            1e-3,
        )
        .unwrap();
        let h = crate::mimo::Hammerstein::new(nl, lin).unwrap();
        let u: Vec<f64> = (0..100).map(|k| (k as f64 * 0.13).sin()).collect();
        let (a, b) = (run_steps(&lfr, &u), run_steps(&h, &u));
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12));
    }

    proptest::proptest! {
        #[test]
        fn block_equals_steps_bit_for_bit(u in proptest::collection::vec(-2.0f64..2.0, 2..200)) {
            let one = OneLoop::new();
            let m = one.matrices();
            let pi = crate::PrandtlIshlinskii::new(vec![0.0, 0.3], vec![0.6, 0.4], 1.0, 1.0, 0.0, 0.0)
                .unwrap();
            let lfr = Lfr::new(linear(), m, vec![AnyOperator::PrandtlIshlinskii(pi)]).unwrap();
            let u = &u[..u.len() / 2 * 2];
            let steps = run_steps(&lfr, u);
            let mut s = vec![0.0; lfr.state_len()];
            lfr.init_state(&mut s);
            let mut block = vec![0.0; steps.len()];
            lfr.step_block_vec(&mut s, u, &mut block);
            proptest::prop_assert!(steps.iter().zip(&block).all(|(a, b)| a.to_bits() == b.to_bits()));
            proptest::prop_assert!(lfr.check_state(&s).is_ok());
        }
    }

    /// Whether the output of one step from a stepped state changes with the
    /// input of that step (by behaviour, not by structure).
    fn depends_on_this_input(m: &Lfr) -> bool {
        let mut s = vec![0.0; m.state_len()];
        m.init_state(&mut s);
        let mut y = [0.0];
        for k in 0..5 {
            m.step_vec(&mut s, &[0.1 * k as f64, -0.2], &mut y);
        }
        let (mut a, mut b) = (s.clone(), s);
        let (mut ya, mut yb) = ([0.0], [0.0]);
        m.step_vec(&mut a, &[0.0, 0.0], &mut ya);
        m.step_vec(&mut b, &[0.7, -0.9], &mut yb);
        ya != yb
    }

    #[test]
    fn feedthrough_is_a_path_from_an_undelayed_input_to_an_output() {
        let nl = || vec![AnyOperator::Play(Play::new(0.01, 0.0).unwrap())];
        // D_yu reaches the output only from the delayed input: no path there;
        // z takes input 0 (undelayed) and w reaches y through D_yw: a path.
        let mut lp = OneLoop::new();
        let cases = [
            (vec![vec![0.2, 0.0]], vec![vec![0.4]], true),
            (vec![vec![0.2, 0.0]], vec![vec![0.0]], false),
            (vec![vec![0.0, 0.2]], vec![vec![0.4]], false),
        ];
        for (d_zu, d_yw, want) in cases {
            lp.d_zu = d_zu;
            lp.d_yw = d_yw;
            let m = Lfr::new(linear(), lp.matrices(), nl()).unwrap();
            assert_eq!(m.feeds_through(), want, "{:?} {:?}", lp.d_zu, lp.d_yw);
            assert_eq!(depends_on_this_input(&m), want);
        }
    }

    #[test]
    fn shapes_are_checked_by_name() {
        let one = OneLoop::new();
        let nl = || vec![AnyOperator::Play(Play::new(0.1, 0.0).unwrap())];
        let bad = vec![vec![1.0]];
        let good = one.matrices();
        for (name, m) in [
            ("b_w", LoopMatrices { b_w: &bad, ..good }),
            (
                "d_yw",
                LoopMatrices {
                    d_yw: &one.b_w,
                    ..good
                },
            ),
            ("c_z", LoopMatrices { c_z: &bad, ..good }),
            ("d_zu", LoopMatrices { d_zu: &bad, ..good }),
        ] {
            assert_eq!(Lfr::new(linear(), m, nl()).unwrap_err().parameter(), name);
        }
        assert_eq!(
            Lfr::new(linear(), good, vec![]).unwrap_err(),
            Error::Empty("nonlinearities")
        );
    }
}

#[cfg(all(test, feature = "serde"))]
mod file_tests {
    use crate::model_file::{load, FileErrorCode, Model};
    use std::format;

    #[test]
    fn an_lfr_file_builds_the_model_of_its_parts() {
        let linear = r#"{"schema": 1, "kind": "StateSpace", "params": {"a": [[0.6, 0.2], [-0.1, 0.7]],
            "b": [[1.0, 0.0], [0.0, 1.0]], "c": [[1.0, 0.5]], "d": [[0.0, 0.05]], "dt": 0.001,
            "delays": [0, 2]}}"#;
        let play = r#"{"schema": 1, "kind": "Play", "params": {"r": 0.1}}"#;
        let text = format!(
            r#"{{"schema": 1, "kind": "LFR", "params": {{"linear": {linear},
            "b_w": [[0.3], [-0.2]], "d_yw": [[0.4]], "c_z": [[1.0, -0.5]], "d_zu": [[0.2, 0.0]],
            "nonlinearities": [{play}]}}}}"#
        );
        let Model::Lfr(lfr) = load(text.as_bytes()).unwrap() else {
            panic!()
        };
        assert_eq!(lfr.c_z().to_rows(), std::vec![std::vec![1.0, -0.5]]);
        assert_eq!(lfr.linear().delays().lens(), &[0, 2]);
        assert_eq!(lfr.nonlinearities()[0].kind_name(), "Play");
        let e = load(text.replace("[[0.4]]", "[[0.4, 1.0]]").as_bytes()).unwrap_err();
        assert_eq!((e.code, e.parameter), (FileErrorCode::Invalid, "d_yw"));
        // a ragged matrix is refused as the file is read, before a binding sees it
        let e = crate::model_file::read(
            text.replace("[[1.0, -0.5]]", "[[1.0, -0.5], [1.0]]")
                .as_bytes(),
        )
        .unwrap_err();
        assert_eq!((e.code, e.parameter), (FileErrorCode::Invalid, "c_z"));
        let e = load(text.replace(&format!("[{play}]"), "[]").as_bytes()).unwrap_err();
        assert_eq!(e.parameter, "nonlinearities");
    }
}
