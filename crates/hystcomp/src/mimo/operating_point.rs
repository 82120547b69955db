//! The operating point of a multi-input model: the input `u_0` and the
//! output `y_0` that its dynamics `F` are deviations from,
//!
//! ```text
//! y[k] = F[u - u_0][k] + y_0
//! ```
//!
//! (the params `input_offset` and `output_offset` of the state-space,
//! Hammerstein and LFR kinds; none is zeros). A model identified on
//! deviations from the mean of a recording carries the mean here, so that
//! the saved model maps recorded inputs to recorded outputs.
use alloc::boxed::Box;
use alloc::vec::Vec;

use super::linear::with_scratch;
use crate::error::{check_finite, Error, Result};

/// What `input_offset` must be, in the words of the error.
const INPUT: &str = "one finite value per input of the model (m, as many as d has columns)";
/// What `output_offset` must be, in the words of the error.
const OUTPUT: &str = "one finite value per output of the model (p, as many as d has rows)";

/// An operating point, validated: empty offsets are zeros. Boxed, so that
/// a model without one carries a null pointer, not two vectors.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OperatingPoint(Option<Box<Offsets>>);

/// The offsets of an [`OperatingPoint`] that has one (either may be empty).
#[derive(Debug, Clone, PartialEq)]
struct Offsets {
    input: Vec<f64>,
    output: Vec<f64>,
}

impl OperatingPoint {
    /// The operating point of a model of `m` inputs and `p` outputs:
    /// `input_offset` `m` finite values, `output_offset` `p` (None: zeros).
    /// Errors name the offset (`Expected("input_offset", ..)` for a wrong
    /// length, `NonFinite("output_offset")`).
    pub fn new(
        input_offset: Option<&[f64]>,
        output_offset: Option<&[f64]>,
        m: usize,
        p: usize,
    ) -> Result<OperatingPoint> {
        let input = offset("input_offset", input_offset, m, INPUT)?;
        let output = offset("output_offset", output_offset, p, OUTPUT)?;
        let given = !(input.is_empty() && output.is_empty());
        Ok(OperatingPoint(
            given.then(|| Box::new(Offsets { input, output })),
        ))
    }

    /// `u_0`, or None when it is zeros by default.
    pub fn input(&self) -> Option<&[f64]> {
        self.0
            .as_ref()
            .map(|o| &o.input[..])
            .filter(|x| !x.is_empty())
    }

    /// `y_0`, or None when it is zeros by default.
    pub fn output(&self) -> Option<&[f64]> {
        self.0
            .as_ref()
            .map(|o| &o.output[..])
            .filter(|x| !x.is_empty())
    }

    /// Whether both offsets are the default (zeros).
    pub fn is_none(&self) -> bool {
        self.0.is_none()
    }

    /// `y = f(u - u_0) + y_0`, where `f(v, y)` writes the dynamics' outputs
    /// for the deviation `v` into `y`. `u` and `y` have the model's lengths
    /// (the caller checked them).
    #[inline]
    pub(crate) fn around(&self, u: &[f64], y: &mut [f64], f: impl FnOnce(&[f64], &mut [f64])) {
        let Some(o) = &self.0 else {
            return f(u, y);
        };
        if o.input.is_empty() {
            f(u, y);
        } else {
            with_scratch(u.len(), |v| {
                for ((v, &u), &u0) in v.iter_mut().zip(u).zip(&o.input) {
                    *v = u - u0;
                }
                f(v, y);
            });
        }
        for (y, &y0) in y.iter_mut().zip(&o.output) {
            *y += y0;
        }
    }
}

/// One offset of `len` finite values, or none (empty).
fn offset(
    name: &'static str,
    x: Option<&[f64]>,
    len: usize,
    what: &'static str,
) -> Result<Vec<f64>> {
    match x {
        None => Ok(Vec::new()),
        Some(x) if x.len() != len => Err(Error::Expected(name, what)),
        Some(x) => {
            check_finite(name, x)?;
            Ok(x.to_vec())
        }
    }
}

/// `Expected("linear", ..)` unless the linear part of a Hammerstein or LFR
/// model is at the default operating point: the offsets belong to the whole
/// model (its inputs and outputs), not to the linear part inside it.
pub(crate) fn check_inner(linear: &super::StateSpace) -> Result<()> {
    if linear.operating_point().is_none() {
        Ok(())
    } else {
        Err(Error::Expected(
            "linear",
            "a linear part without input_offset and output_offset (give the operating point \
             to the whole model)",
        ))
    }
}

/// The bound a model file's offsets must keep before anything is built:
/// at most [`MAX_CHANNELS`](super::MAX_CHANNELS) values each (their exact length is checked
/// against the model's inputs and outputs when it is built).
#[cfg(feature = "serde")]
pub(crate) fn check_offsets(input: Option<&[f64]>, output: Option<&[f64]>) -> Result<()> {
    for (name, x) in [("input_offset", input), ("output_offset", output)] {
        if x.is_some_and(|x| x.len() > super::MAX_CHANNELS) {
            return Err(Error::AtMost(name, super::MAX_CHANNELS, "values"));
        }
    }
    Ok(())
}

/// The methods every multi-input kind with an operating point has, over
/// its field `point` (one definition for the state space, the Hammerstein
/// model and the LFR).
macro_rules! operating_point_methods {
    () => {
        /// This model about the operating point `input_offset` (`m` values;
        /// None: zeros), `output_offset` (`p` values; None: zeros): its step
        /// becomes `y = F(u - input_offset) + output_offset` (see
        /// [`OperatingPoint`](super::OperatingPoint)). Errors name the offset.
        pub fn with_offsets(
            mut self,
            input_offset: Option<&[f64]>,
            output_offset: Option<&[f64]>,
        ) -> crate::error::Result<Self> {
            let m = <Self as super::MimoOperator>::inputs(&self);
            let p = <Self as super::MimoOperator>::outputs(&self);
            self.point = super::OperatingPoint::new(input_offset, output_offset, m, p)?;
            Ok(self)
        }

        /// The operating point (zeros unless given).
        pub fn operating_point(&self) -> &super::OperatingPoint {
            &self.point
        }
    };
}
pub(crate) use operating_point_methods;

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;

    #[test]
    fn offsets_are_checked_by_name() {
        let ok = OperatingPoint::new(Some(&[1.0, 2.0]), None, 2, 3).unwrap();
        assert_eq!(ok.input(), Some(&[1.0, 2.0][..]));
        assert_eq!(ok.output(), None);
        assert!(OperatingPoint::new(None, None, 2, 3).unwrap().is_none());
        let e = OperatingPoint::new(Some(&[1.0]), None, 2, 3).unwrap_err();
        assert_eq!(e, Error::Expected("input_offset", INPUT));
        let e = OperatingPoint::new(None, Some(&[0.0; 2]), 2, 3).unwrap_err();
        assert_eq!(e, Error::Expected("output_offset", OUTPUT));
        let e = OperatingPoint::new(None, Some(&[0.0, f64::NAN, 0.0]), 2, 3).unwrap_err();
        assert_eq!(e, Error::NonFinite("output_offset"));
        let e = OperatingPoint::new(Some(&[f64::INFINITY, 0.0]), None, 2, 3).unwrap_err();
        assert_eq!(e, Error::NonFinite("input_offset"));
    }

    #[test]
    fn around_subtracts_the_input_and_adds_the_output() {
        let pt = OperatingPoint::new(Some(&[1.0, -2.0]), Some(&[10.0]), 2, 1).unwrap();
        let mut y = vec![0.0];
        let mut seen = vec![];
        pt.around(&[3.0, 5.0], &mut y, |v, y| {
            seen.extend_from_slice(v);
            y[0] = v[0] * v[1];
        });
        assert_eq!(seen, vec![2.0, 7.0]);
        assert_eq!(y, vec![24.0]);
    }

    /// The three kinds of 2 inputs and 3 outputs: a state space with a
    /// delay, a Hammerstein model of two plays on it, and an LFR of one play
    /// in its loop.
    fn kinds() -> Vec<crate::AnyMimo> {
        use crate::mimo::{Hammerstein, Lfr, StateSpace};
        use crate::{AnyMimo, AnyOperator, Play};
        let ss = crate::mimo::state_space::tests::example(&[1, 0]);
        let play = |r| AnyOperator::Play(Play::new(r, 0.0).unwrap());
        let h = Hammerstein::new(vec![play(0.2), play(0.05)], ss.clone()).unwrap();
        let rows = |r: &[&[f64]]| r.iter().map(|x| x.to_vec()).collect::<Vec<_>>();
        let (b_w, d_yw) = (rows(&[&[0.3], &[-0.2]]), rows(&[&[0.4], &[0.0], &[0.1]]));
        let (c_z, d_zu) = (rows(&[&[1.0, -0.5]]), rows(&[&[0.2, 0.0]]));
        let m = crate::mimo::lfr::LoopMatrices {
            b_w: &b_w,
            d_yw: &d_yw,
            c_z: &c_z,
            d_zu: &d_zu,
        };
        let lfr = Lfr::new(ss.clone(), m, vec![play(0.1)]).unwrap();
        let _: &StateSpace = &ss;
        vec![
            AnyMimo::StateSpace(ss),
            AnyMimo::Hammerstein(h),
            AnyMimo::Lfr(lfr),
        ]
    }

    /// `model` about the operating point `(u0, y0)`.
    fn offset(model: &crate::AnyMimo, u0: &[f64], y0: &[f64]) -> crate::AnyMimo {
        use crate::AnyMimo;
        let (u0, y0) = (Some(u0), Some(y0));
        match model.clone() {
            AnyMimo::StateSpace(m) => AnyMimo::StateSpace(m.with_offsets(u0, y0).unwrap()),
            AnyMimo::Hammerstein(m) => AnyMimo::Hammerstein(m.with_offsets(u0, y0).unwrap()),
            AnyMimo::Lfr(m) => AnyMimo::Lfr(m.with_offsets(u0, y0).unwrap()),
        }
    }

    #[test]
    fn every_kind_steps_the_deviation_and_adds_the_output() {
        use crate::mimo::operator::run_steps;
        use crate::mimo::MimoOperator;
        let (u0, y0) = ([0.7, -1.3], [5.0, -2.0, 0.25]);
        let u: Vec<f64> = (0..90)
            .flat_map(|k| {
                [
                    0.7 + (k as f64 * 0.3).sin(),
                    -1.3 + 0.6 * (k as f64 * 0.11).cos(),
                ]
            })
            .collect();
        let dev: Vec<f64> = u.iter().enumerate().map(|(i, x)| x - u0[i % 2]).collect();
        for model in kinds() {
            let want: Vec<f64> = run_steps(&model, &dev)
                .iter()
                .enumerate()
                .map(|(i, y)| y + y0[i % 3])
                .collect();
            let moved = offset(&model, &u0, &y0);
            let got = run_steps(&moved, &u);
            assert!(got
                .iter()
                .zip(&want)
                .all(|(a, b)| (a - b).abs() <= 1e-12 * b.abs().max(1.0)));
            // the dynamics themselves are not zero on these inputs
            assert!(want
                .iter()
                .enumerate()
                .any(|(i, y)| (y - y0[i % 3]).abs() > 0.1));
            // the block form gives the same, bit for bit
            let mut s = vec![0.0; moved.state_len()];
            moved.init_state(&mut s);
            let mut block: Vec<f64> = vec![0.0; got.len()];
            moved.step_block_vec(&mut s, &u, &mut block);
            assert!(block
                .iter()
                .zip(&got)
                .all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn kinds_name_a_bad_offset_and_refuse_one_inside() {
        let ss = crate::mimo::state_space::tests::example(&[]);
        let e = ss.clone().with_offsets(Some(&[0.0; 3]), None).unwrap_err();
        assert_eq!(e, Error::Expected("input_offset", INPUT));
        let e = ss
            .clone()
            .with_offsets(None, Some(&[0.0, f64::NAN, 0.0]))
            .unwrap_err();
        assert_eq!(e, Error::NonFinite("output_offset"));
        // a linear part about its own operating point inside a model
        let inner = ss.with_offsets(Some(&[1.0, 2.0]), None).unwrap();
        let play = crate::AnyOperator::Play(crate::Play::new(0.1, 0.0).unwrap());
        let e = crate::mimo::Hammerstein::new(vec![play.clone(), play], inner).unwrap_err();
        assert_eq!(e.parameter(), "linear");
    }
}

#[cfg(all(test, feature = "serde"))]
mod file_tests {
    use crate::mimo::MimoOperator;
    use crate::model_file::{load, read, FileErrorCode, Model, StateSpaceParams};
    use std::format;
    use std::string::String;

    const LINEAR: &str = r#"{"schema": 1, "kind": "StateSpace", "params": {
        "a": [[0.5]], "b": [[1.0, 0.5]], "c": [[1.0], [0.2]], "d": [[0.0, 0.1], [0.0, 0.0]],
        "dt": 0.001"#;
    const PLAY: &str = r#"{"schema": 1, "kind": "Play", "params": {"r": 0.1}}"#;

    fn state_space(offsets: &str) -> String {
        format!("{LINEAR}{offsets}}}}}")
    }

    fn hammerstein(offsets: &str, inner: &str) -> String {
        let linear = state_space(inner);
        format!(
            r#"{{"schema": 1, "kind": "Hammerstein", "params": {{"actuators": [{PLAY}, {PLAY}],
            "linear": {linear}{offsets}}}}}"#
        )
    }

    fn lfr(offsets: &str) -> String {
        let linear = state_space("");
        format!(
            r#"{{"schema": 1, "kind": "LFR", "params": {{"linear": {linear},
            "b_w": [[0.3]], "d_yw": [[0.4], [0.0]], "c_z": [[1.0]], "d_zu": [[0.2, 0.0]],
            "nonlinearities": [{PLAY}]{offsets}}}}}"#
        )
    }

    const OFFSETS: &str = r#", "input_offset": [1.5, -2.0], "output_offset": [3.0, 4.0]"#;

    /// The first outputs of a model file for a constant input `u`.
    fn outputs(text: &str, u: [f64; 2]) -> std::vec::Vec<f64> {
        let m = load(text.as_bytes()).unwrap().into_mimo().unwrap();
        let mut s = std::vec![0.0; m.state_len()];
        m.init_state(&mut s);
        let mut y = std::vec![0.0; 20];
        let input: std::vec::Vec<f64> = u.iter().copied().cycle().take(20).collect();
        m.step_block_vec(&mut s, &input, &mut y);
        y
    }

    #[test]
    fn files_with_offsets_run_about_them_and_files_without_read_as_before() {
        let files: [fn(&str) -> String; 3] = [state_space, |o| hammerstein(o, ""), lfr];
        for file in files {
            // at the operating point's input the output is the offset's (the
            // dynamics see zero); elsewhere it is the deviation's, moved
            let moved = outputs(&file(OFFSETS), [1.5, -2.0]);
            assert!(moved.chunks(2).all(|y| y == [3.0, 4.0]));
            let plain = outputs(&file(""), [0.5, 1.0]);
            let moved = outputs(&file(OFFSETS), [2.0, -1.0]);
            for (k, (a, b)) in moved.iter().zip(&plain).enumerate() {
                let y0 = [3.0, 4.0][k % 2];
                assert!((a - (b + y0)).abs() < 1e-12, "{a} vs {b} + {y0}");
            }
            assert!(plain.iter().any(|y| y.abs() > 0.1));
            // the fields a binding receives carry them, as arrays
            let mut fields = std::vec::Vec::new();
            read(file(OFFSETS).as_bytes())
                .unwrap()
                .params
                .unwrap()
                .fields(&mut |name, f| fields.push(format!("{name}={f:?}")));
            assert!(fields.contains(&String::from("input_offset=Array([1.5, -2.0])")));
            assert!(fields.contains(&String::from("output_offset=Array([3.0, 4.0])")));
            // refused by name: a wrong length, too many values, a non-number
            let bad = |o: &str| load(file(o).as_bytes()).unwrap_err();
            let e = bad(r#", "input_offset": [1.0]"#);
            assert_eq!(
                (e.code, e.parameter),
                (FileErrorCode::Invalid, "input_offset")
            );
            let e = bad(r#", "output_offset": [1.0, 2.0, 3.0]"#);
            assert_eq!(
                (e.code, e.parameter),
                (FileErrorCode::Invalid, "output_offset")
            );
            let many = std::vec!["0.0"; crate::mimo::MAX_CHANNELS + 1].join(", ");
            let e = bad(&format!(r#", "output_offset": [{many}]"#));
            assert_eq!(
                (e.code, e.parameter),
                (FileErrorCode::TooLarge, "output_offset")
            );
            assert_eq!(
                bad(r#", "input_offset": [1.0, "x"]"#).code,
                FileErrorCode::Parse
            );
            assert_eq!(
                bad(r#", "input_offset": [1.0, 1e999]"#).code,
                FileErrorCode::Parse
            );
        }
        // the state space's params write the offsets back
        let Model::StateSpace(ss) = load(state_space(OFFSETS).as_bytes()).unwrap() else {
            panic!()
        };
        let p = StateSpaceParams::of(&ss);
        assert_eq!(p.input_offset.as_deref(), Some(&[1.5, -2.0][..]));
        assert_eq!(p.output_offset.as_deref(), Some(&[3.0, 4.0][..]));
        // a nested linear part with its own offsets is refused by name
        let e = load(hammerstein("", OFFSETS).as_bytes()).unwrap_err();
        assert_eq!((e.code, e.parameter), (FileErrorCode::Invalid, "linear"));
    }
}
