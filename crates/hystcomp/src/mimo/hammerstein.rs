//! A Hammerstein model: one SISO operator per input (any operator kind of
//! the registry, possibly different kinds: the actuators' hysteresis) then a
//! multi-input state space (the coupled dynamics of the stage):
//!
//! ```text
//! v_i[k] = N_i[u_i][k],   y = G[v]   (G a StateSpace, delays included)
//! ```
//!
//! The state vector is each actuator's state in turn, then the linear
//! part's. About an operating point
//! ([`OperatingPoint`](super::OperatingPoint)), `u` above is the deviation
//! `u - input_offset` (before the actuators) and `y + output_offset` the
//! output; the linear part itself has none.
use alloc::vec::Vec;

use super::linear::{with_scratch, MAX_CHANNELS};
use super::operator::{lengths_fit, MimoOperator};
use super::state_space::StateSpace;
use crate::error::check_count as count;
use crate::error::{Error, Result};
use crate::{AnyOperator, Operator};

/// The condition on the actuators' sample times (the name the error carries).
const SAME_DT: &str = "the linear part's sample time dt in every timed actuator (creep, \
     biquad, rate-dependent P-I)";

/// A Hammerstein model, validated; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Hammerstein {
    actuators: Vec<AnyOperator>,
    linear: StateSpace,
    actuators_len: usize,
    point: super::OperatingPoint,
}

impl Hammerstein {
    /// The model of `actuators` (one per input of `linear`) then `linear`:
    /// `Expected("actuators", ..)` when their count is not the linear part's
    /// inputs or a timed actuator runs at another sample time,
    /// `Expected("linear", ..)` when the linear part has an operating point
    /// (the model's own is [`Hammerstein::with_offsets`]).
    pub fn new(actuators: Vec<AnyOperator>, linear: StateSpace) -> Result<Hammerstein> {
        count("actuators", actuators.len(), MAX_CHANNELS, "actuators")?;
        super::operating_point::check_inner(&linear)?;
        if actuators.len() != linear.inputs() {
            return Err(Error::Expected(
                "actuators",
                "one actuator per input of the linear part (as many as d has columns)",
            ));
        }
        same_sample_time(&actuators, linear.sample_time(), "actuators", SAME_DT)?;
        let actuators_len = actuators.iter().map(|a| a.state_len()).sum();
        Ok(Hammerstein {
            actuators,
            linear,
            actuators_len,
            point: super::OperatingPoint::default(),
        })
    }

    super::operating_point::operating_point_methods!();

    /// The actuators, one per input.
    pub fn actuators(&self) -> &[AnyOperator] {
        &self.actuators
    }

    /// The linear part.
    pub fn linear(&self) -> &StateSpace {
        &self.linear
    }
}

/// `Expected(name, what)` unless every operator with a sample time runs at `dt`
/// (relative 1e-9, as the series compares them).
pub(crate) fn same_sample_time(
    ops: &[AnyOperator],
    dt: f64,
    name: &'static str,
    what: &'static str,
) -> Result<()> {
    for op in ops {
        if let Some(d) = op.sample_time() {
            if (d - dt).abs() > 1e-9 * dt {
                return Err(Error::Expected(name, what));
            }
        }
    }
    Ok(())
}

/// Step each operator of `ops` on its part of `state` (laid out one after
/// another) with its input `x[i]`, writing `out[i]`.
#[inline]
pub(crate) fn step_each(ops: &[AnyOperator], state: &mut [f64], x: &[f64], out: &mut [f64]) {
    let mut rest = state;
    for ((op, &xi), o) in ops.iter().zip(x).zip(out.iter_mut()) {
        let n = op.state_len().min(rest.len());
        let (mine, tail) = core::mem::take(&mut rest).split_at_mut(n);
        *o = op.step(mine, xi);
        rest = tail;
    }
}

/// Each operator's initial state, laid out one after another.
pub(crate) fn init_each(ops: &[AnyOperator], state: &mut [f64]) {
    let mut rest = state;
    for op in ops {
        let n = op.state_len().min(rest.len());
        let (mine, tail) = core::mem::take(&mut rest).split_at_mut(n);
        op.init_state(mine);
        rest = tail;
    }
}

/// Each operator's check of its part of `state`.
pub(crate) fn check_each(ops: &[AnyOperator], state: &[f64]) -> Result<()> {
    let mut rest = state;
    for op in ops {
        let n = op.state_len();
        if rest.len() < n {
            return Err(Error::BadState("state"));
        }
        let (mine, tail) = rest.split_at(n);
        op.check_state(mine)?;
        rest = tail;
    }
    Ok(())
}

impl MimoOperator for Hammerstein {
    fn inputs(&self) -> usize {
        self.linear.inputs()
    }

    fn outputs(&self) -> usize {
        self.linear.outputs()
    }

    fn state_len(&self) -> usize {
        self.actuators_len + self.linear.state_len()
    }

    fn sample_time(&self) -> f64 {
        self.linear.sample_time()
    }

    fn init_state(&self, state: &mut [f64]) {
        let n = self.actuators_len.min(state.len());
        let (act, lin) = state.split_at_mut(n);
        init_each(&self.actuators, act);
        self.linear.init_state(lin);
    }

    #[inline]
    fn step_vec(&self, state: &mut [f64], u: &[f64], y: &mut [f64]) {
        if !lengths_fit(self, state, u, y) {
            return;
        }
        let (act, lin) = state.split_at_mut(self.actuators_len);
        self.point.around(u, y, |u, y| {
            with_scratch(u.len(), |v| {
                step_each(&self.actuators, act, u, v);
                self.linear.step_vec(lin, v, y);
            })
        })
    }

    /// The length, each actuator's own check of its part, then the linear
    /// part's.
    /// The linear part's feedthrough (each actuator passes its input on in
    /// the same sample).
    fn feeds_through(&self) -> bool {
        self.linear.feeds_through()
    }

    fn check_state(&self, state: &[f64]) -> Result<()> {
        if state.len() != self.state_len() {
            return Err(Error::BadState("state"));
        }
        let (act, lin) = state.split_at(self.actuators_len);
        check_each(&self.actuators, act)?;
        self.linear.check_state(lin)
    }
}

// The nested models' readers and builders, which the LFR's params share.
#[cfg(feature = "serde")]
pub(crate) use self::file::{
    build_linear, build_operators, nested_linear, nested_list, offset_fields,
};

// The Hammerstein model's params: its actuators and its linear part, each a
// nested model.
model_file_params! {
    use super::Hammerstein;
    params HammersteinParams;

    use crate::mimo::operating_point::check_offsets;

    /// `"Hammerstein"`: `{"actuators": [model, ...], "linear": model,
    /// "input_offset": [number] (m), "output_offset": [number] (p)}`, one
    /// actuator per input (each a whole model file of an operator kind), the
    /// linear part a whole `"StateSpace"` model file (without offsets), the
    /// operating point optional (default zeros).
    #[derive(Debug, Clone, PartialEq)]
    pub struct HammersteinParams {
        /// The actuators' params, one per input.
        pub actuators: Vec<Params>,
        /// The actuators' `meta` blocks, one per actuator.
        pub metas: Vec<Option<Meta>>,
        /// The linear part's params (a `"StateSpace"`).
        pub linear: Box<Params>,
        /// The linear part's `meta` block.
        pub linear_meta: Option<Meta>,
        /// The operating point's input, one value per input (default: zeros).
        pub input_offset: Option<Vec<f64>>,
        /// The operating point's output, one value per output (default: zeros).
        pub output_offset: Option<Vec<f64>>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct HammersteinRaw<'a> {
        #[serde(borrow)]
        actuators: Vec<&'a RawValue>,
        #[serde(borrow)]
        linear: &'a RawValue,
        #[serde(default)]
        input_offset: Option<Vec<f64>>,
        #[serde(default)]
        output_offset: Option<Vec<f64>>,
    }

    impl KindParams for HammersteinParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let r: HammersteinRaw<'_> = typed(kind, raw)?;
            let (u0, y0) = (r.input_offset, r.output_offset);
            check_offsets(u0.as_deref(), y0.as_deref()).map_err(core(kind))?;
            let (actuators, metas) = nested_list(kind, "actuators", &r.actuators)?;
            let (linear, linear_meta) = nested_linear(kind, r.linear)?;
            Ok(HammersteinParams {
                actuators,
                metas,
                linear,
                linear_meta,
                input_offset: u0,
                output_offset: y0,
            })
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("actuators", Field::Models(&self.actuators, &self.metas));
            let meta = self.linear_meta.as_ref();
            f("linear", Field::Model(Kind::StateSpace, &self.linear, meta));
            offset_fields(&self.input_offset, &self.output_offset, f);
        }

        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let actuators = build_operators(kind, "actuators", &self.actuators)?;
            let linear = build_linear(kind, &self.linear)?;
            let model = Hammerstein::new(actuators, linear)
                .and_then(|h| h.with_offsets(self.input_offset.as_deref(), self.output_offset.as_deref()))
                .map_err(core(kind))?;
            Ok(Model::Hammerstein(model))
        }
    }

    /// The offsets' fields, those present (a Hammerstein or LFR model's).
    pub(crate) fn offset_fields(
        input: &Option<Vec<f64>>,
        output: &Option<Vec<f64>>,
        f: &mut dyn FnMut(&'static str, Field<'_>),
    ) {
        for (name, x) in [("input_offset", input), ("output_offset", output)] {
            if let Some(x) = x {
                f(name, Field::Array(x));
            }
        }
    }

    /// A list of nested models under `field` (at least one, at most
    /// `MAX_CHANNELS`), read, with their `meta` blocks.
    pub(crate) fn nested_list(
        kind: &str,
        field: &'static str,
        raws: &[&RawValue],
    ) -> Result<(Vec<Params>, Vec<Option<Meta>>), FileError> {
        nested_models(kind, field, raws, crate::mimo::MAX_CHANNELS, "models")
    }

    /// The nested `"StateSpace"` model under `"linear"`, read.
    pub(crate) fn nested_linear(
        kind: &str,
        raw: &RawValue,
    ) -> Result<(Box<Params>, Option<Meta>), FileError> {
        let inner = envelope(raw.get(), "linear").map_err(|e| e.context(kind))?;
        if Kind::from_name(&inner.kind) != Kind::StateSpace {
            return Err(FileError::new(
                FileErrorCode::WrongKind,
                "linear",
                format!("{kind}: linear: expected a \"StateSpace\" model, got kind {:?}", inner.kind),
            ));
        }
        let p = Params::decode(&inner).map_err(|e| e.context(&format!("{kind}: linear")))?;
        match p {
            Some(p) => Ok((Box::new(p), inner.meta)),
            None => Err(FileError::parse("linear", format!("{kind}: linear: not a core kind"))),
        }
    }

    /// The operators of nested params under `field` (each must be one).
    pub(crate) fn build_operators(
        kind: &str,
        field: &'static str,
        list: &[Params],
    ) -> Result<Vec<crate::AnyOperator>, FileError> {
        list.iter()
            .map(|p| {
                let model = p.build().map_err(|e| e.context(&format!("{kind}: {field}")))?;
                let found = model.kind();
                model.into_operator().ok_or_else(|| {
                    FileError::new(
                        FileErrorCode::WrongKind,
                        field,
                        format!("{kind}: {field}: expected operators (SISO kinds), got kind {:?}", found.name()),
                    )
                })
            })
            .collect()
    }

    /// The state space of the nested `"linear"` params.
    pub(crate) fn build_linear(kind: &str, p: &Params) -> Result<crate::mimo::StateSpace, FileError> {
        match p.build().map_err(|e| e.context(&format!("{kind}: linear")))? {
            Model::StateSpace(ss) => Ok(ss),
            _ => Err(FileError::from_core(kind, Error::Invalid("linear"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mimo::operator::run_steps;
    use crate::{Play, PrandtlIshlinskii};
    use std::vec;

    fn example() -> Hammerstein {
        let pi =
            PrandtlIshlinskii::new(vec![0.0, 0.2, 0.4], vec![0.5, 0.3, 0.2], 1.0, 1.0, 0.0, 0.0)
                .unwrap();
        let play = Play::new(0.3, 0.0).unwrap();
        let linear = StateSpace::new(
            &[vec![0.5, 0.2], vec![0.0, 0.8]],
            &[vec![1.0, 0.3], vec![0.1, 1.0]],
            &[vec![1.0, 0.0], vec![0.2, 1.0]],
            &[vec![0.0, 0.0], vec![0.0, 0.1]],
            &[1, 0],
            1e-3,
        )
        .unwrap();
        Hammerstein::new(
            vec![AnyOperator::PrandtlIshlinskii(pi), AnyOperator::Play(play)],
            linear,
        )
        .unwrap()
    }

    #[test]
    fn equals_each_actuator_then_the_linear_part() {
        let h = example();
        let u: Vec<f64> = (0..120)
            .flat_map(|k| [(k as f64 * 0.1).sin() * 1.5, (k as f64 * 0.07).cos()])
            .collect();
        // each actuator on its own column, then the linear part on the result
        let mut v = u.clone();
        for (i, op) in h.actuators().iter().enumerate() {
            let col: Vec<f64> = u.iter().skip(i).step_by(2).copied().collect();
            let out = crate::operator::run_steps(op, &col);
            for (k, o) in out.into_iter().enumerate() {
                v[2 * k + i] = o;
            }
        }
        let want = run_steps(h.linear(), &v);
        let got = run_steps(&h, &u);
        assert!(got
            .iter()
            .zip(&want)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(got.iter().any(|y| y.abs() > 0.1));
    }

    #[test]
    fn actuators_must_match_the_inputs() {
        let h = example();
        let e = Hammerstein::new(h.actuators()[..1].to_vec(), h.linear().clone()).unwrap_err();
        assert_eq!(e.parameter(), "actuators");
        // a timed actuator runs at the linear part's sample time (1e-3 s)
        let creep =
            |dt| AnyOperator::Creep(crate::Creep::new(vec![0.1], vec![0.2], 1.0, dt).unwrap());
        let play = h.actuators()[1].clone();
        let e = Hammerstein::new(vec![creep(1e-4), play.clone()], h.linear().clone()).unwrap_err();
        assert_eq!(e, Error::Expected("actuators", SAME_DT));
        assert!(Hammerstein::new(vec![creep(1e-3), play], h.linear().clone()).is_ok());
        let mut s = vec![0.0; h.state_len()];
        h.init_state(&mut s);
        assert!(h.check_state(&s).is_ok());
        assert!(h.check_state(&s[1..]).is_err());
    }
}

#[cfg(all(test, feature = "serde"))]
mod file_tests {
    use crate::mimo::MimoOperator;
    use crate::model_file::{load, read, FileErrorCode, Model, StateSpaceParams};
    use std::format;
    use std::string::String;

    const LINEAR: &str = r#"{"schema": 1, "kind": "StateSpace", "params": {
        "a": [[0.5, 0.2], [0.0, 0.8]], "b": [[1.0, 0.3], [0.1, 1.0]],
        "c": [[1.0, 0.0], [0.2, 1.0]], "d": [[0.0, 0.0], [0.0, 0.1]],
        "dt": 0.001, "delays": [1, 0]}}"#;

    fn hammerstein(actuators: &str, linear: &str) -> String {
        format!(
            r#"{{"schema": 1, "kind": "Hammerstein", "params": {{"actuators": [{actuators}],
            "linear": {linear}}}}}"#
        )
    }

    const PI: &str = r#"{"schema": 1, "kind": "PrandtlIshlinskii", "params":
        {"thresholds": [0.0, 0.2, 0.4], "weights": [0.5, 0.3, 0.2]}}"#;
    const PLAY: &str = r#"{"schema": 1, "kind": "Play", "params": {"r": 0.3}}"#;

    #[test]
    fn a_state_space_file_round_trips_through_its_params() {
        let Model::StateSpace(ss) = load(LINEAR.as_bytes()).unwrap() else {
            panic!()
        };
        assert_eq!((ss.inputs(), ss.outputs(), ss.order()), (2, 2, 2));
        assert_eq!(ss.delays().lens(), &[1, 0]);
        let params = serde_json::to_string(&StateSpaceParams::of(&ss)).unwrap();
        let again = format!(r#"{{"schema": 1, "kind": "StateSpace", "params": {params}}}"#);
        let Model::StateSpace(back) = load(again.as_bytes()).unwrap() else {
            panic!()
        };
        assert_eq!(back, ss);
        // the fields a binding receives: the matrices as grids, delays as numbers
        let mut fields = std::vec::Vec::new();
        read(LINEAR.as_bytes())
            .unwrap()
            .params
            .unwrap()
            .fields(&mut |name, f| fields.push(format!("{name}={f:?}")));
        assert_eq!(fields[0], "a=Grid([[0.5, 0.2], [0.0, 0.8]])");
        assert_eq!(fields[5], "delays=Array([1.0, 0.0])");
    }

    #[test]
    fn a_hammerstein_file_loads_as_a_mimo_model_not_an_operator() {
        let text = hammerstein(&format!("{PI}, {PLAY}"), LINEAR);
        let model = load(text.as_bytes()).unwrap();
        assert!(model.clone().into_operator().is_none());
        let m = model.into_mimo().unwrap();
        assert_eq!(m.kind_name(), "Hammerstein");
        assert_eq!((m.inputs(), m.outputs()), (2, 2));
        assert_eq!(m.state_len(), 3 + 1 + 2 + 1);
    }

    #[test]
    fn hostile_and_wrong_files_are_refused_by_name() {
        let bad = |text: &str| load(text.as_bytes()).unwrap_err();
        // one actuator for two inputs
        let e = bad(&hammerstein(PI, LINEAR));
        assert_eq!((e.code, e.parameter), (FileErrorCode::Invalid, "actuators"));
        // a linear part of another kind
        let e = bad(&hammerstein(&format!("{PI}, {PLAY}"), PLAY));
        assert_eq!((e.code, e.parameter), (FileErrorCode::WrongKind, "linear"));
        // an actuator that is not an operator
        let pid =
            r#"{"schema": 1, "kind": "PID", "params": {"kp": 1, "ki": 0, "kd": 0, "dt": 0.001}}"#;
        let e = bad(&hammerstein(&format!("{PI}, {pid}"), LINEAR));
        assert_eq!(
            (e.code, e.parameter),
            (FileErrorCode::WrongKind, "actuators")
        );
        // too many actuators, refused before any is built
        let many = std::vec![PLAY; crate::mimo::MAX_CHANNELS + 1].join(", ");
        let e = bad(&hammerstein(&many, LINEAR));
        assert_eq!(
            (e.code, e.parameter),
            (FileErrorCode::TooLarge, "actuators")
        );
        // a delay longer than the limit, refused before a line is allocated
        let long = LINEAR.replace("[1, 0]", "[1, 100000000000]");
        let e = bad(&long);
        assert_eq!((e.code, e.parameter), (FileErrorCode::TooLarge, "delays"));
        let fraction = LINEAR.replace("[1, 0]", "[1.5, 0]");
        assert_eq!(bad(&fraction).parameter, "delays");
        // a matrix of the wrong shape
        let e = bad(&LINEAR.replace("[[1.0, 0.0], [0.2, 1.0]]", "[[1.0, 0.0, 1.0], [0.2, 1.0]]"));
        assert_eq!((e.code, e.parameter), (FileErrorCode::Invalid, "c"));
        // more states than allowed
        let rows = std::vec!["[]"; crate::mimo::MAX_STATES + 1].join(", ");
        let e = bad(&LINEAR.replace("[[0.5, 0.2], [0.0, 0.8]]", &format!("[{rows}]")));
        assert_eq!((e.code, e.parameter), (FileErrorCode::TooLarge, "a"));
        let e = bad(&LINEAR.replace("\"dt\": 0.001", "\"dt\": 0.001, \"extra\": 1"));
        assert_eq!(e.code, FileErrorCode::Parse);
    }
}
