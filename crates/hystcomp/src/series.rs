//! A series of blocks, `y = B_n[... B_2[B_1[u]]]`: operators of the core
//! (rate-independent ones, creep, other series) and linear transfer functions,
//! each stepped in turn (docs/models.md, "Series"). Kuhnen's modified P-I is the
//! series of a P-I operator and a dead-zone operator; Shan & Leang's cascade is
//! the series of an operator and the stage's dynamics.
//!
//! The state is the blocks' states one after another. The inverse is the
//! reversed series of the blocks' inverses; a linear block's inverse is
//! `den / num`, which must be causal (`num[0] != 0`) and stable (every zero
//! strictly inside the unit circle, by the Schur-Cohn test).
use alloc::vec::Vec;

use crate::affine::Affine;
use crate::discrete_tf::DiscreteTF;
use crate::error::{check_count, Error, Result};
use crate::math::abs;
use crate::operator::Operator;
use crate::AnyOperator;

/// Most blocks a series may have.
pub const MAX_BLOCKS: usize = 64;

/// The condition for a linear block's inverse (the name [`Error::NoInverse`] carries).
pub const LINEAR_INVERSE: &str = "blocks (a linear block's inverse den/num must be causal, \
     num[0] != 0, and stable, every zero strictly inside the unit circle)";

/// One block of a series.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    /// An operator of the core.
    Operator(AnyOperator),
    /// A linear transfer function.
    Linear(DiscreteTF),
}

impl Block {
    fn state_len(&self) -> usize {
        match self {
            Block::Operator(o) => o.state_len(),
            Block::Linear(t) => t.state_len(),
        }
    }

    fn inverse(&self) -> Result<Block> {
        match self {
            Block::Operator(o) => Ok(Block::Operator(o.inverse()?)),
            Block::Linear(t) => Ok(Block::Linear(linear_inverse(t)?)),
        }
    }
}

/// Whether every root of `c[0] z^n + c[1] z^(n-1) + ... + c[n]` lies strictly
/// inside the unit circle (Schur-Cohn step-down; `c[0] != 0`).
pub fn schur_stable(c: &[f64]) -> bool {
    let mut a: Vec<f64> = c.iter().map(|x| x / c[0]).collect();
    while a.len() > 1 && a[a.len() - 1] == 0.0 {
        a.pop(); // a root at z = 0
    }
    let mut n = a.len() - 1;
    while n > 0 {
        let k = a[n];
        if k.is_nan() || abs(k) >= 1.0 {
            return false;
        }
        let scale = 1.0 - k * k;
        let prev = a.clone();
        for i in 0..n {
            a[i] = (prev[i] - k * prev[n - i]) / scale;
        }
        a.truncate(n);
        n -= 1;
    }
    true
}

/// `den / num` of a causal, minimum-phase `num / den`.
fn linear_inverse(t: &DiscreteTF) -> Result<DiscreteTF> {
    let num = t.num();
    if num[0] == 0.0 || !schur_stable(num) {
        return Err(Error::NoInverse(LINEAR_INVERSE));
    }
    DiscreteTF::new(t.den(), num)
}

/// A series of blocks, validated; see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    blocks: Vec<Block>,
    state_len: usize,
    dt: Option<f64>,
}

impl Series {
    /// Build the series of `blocks` (at least one, at most [`MAX_BLOCKS`]);
    /// its sample time is its first timed operator block's (a transfer
    /// function carries none: [`Series::at_sample_time`] gives it).
    pub fn new(blocks: Vec<Block>) -> Result<Self> {
        check_count("blocks", blocks.len(), MAX_BLOCKS, "blocks")?;
        let state_len = blocks.iter().map(Block::state_len).sum();
        let dt = blocks.iter().find_map(|b| match b {
            Block::Operator(o) => o.sample_time(),
            Block::Linear(_) => None,
        });
        Ok(Series {
            blocks,
            state_len,
            dt,
        })
    }

    /// The series with the sample time `dt` of its linear blocks (seconds),
    /// when it has one: what a controller checks against its own.
    pub fn at_sample_time(mut self, dt: Option<f64>) -> Self {
        if dt.is_some() {
            self.dt = dt;
        }
        self
    }

    /// The blocks, first to last.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// The reversed series of the blocks' inverses: [`Error::NoInverse`] from
    /// the first block without one (a linear block's names [`LINEAR_INVERSE`]).
    pub fn inverse(&self) -> Result<Series> {
        let blocks = self
            .blocks
            .iter()
            .rev()
            .map(Block::inverse)
            .collect::<Result<Vec<_>>>()?;
        Ok(Series::new(blocks)?.at_sample_time(self.dt))
    }
}

impl Operator for Series {
    fn state_len(&self) -> usize {
        self.state_len
    }

    fn init_state(&self, state: &mut [f64]) {
        let mut rest = state;
        for b in &self.blocks {
            let (mine, tail) = rest.split_at_mut(b.state_len().min(rest.len()));
            match b {
                Block::Operator(o) => o.init_state(mine),
                Block::Linear(t) => t.init_state(mine),
            }
            rest = tail;
        }
    }

    #[inline]
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        if state.len() != self.state_len {
            return f64::NAN;
        }
        let mut rest = state;
        let mut v = x;
        for b in &self.blocks {
            let (mine, tail) = rest.split_at_mut(b.state_len());
            v = match b {
                Block::Operator(o) => o.step(mine, v),
                Block::Linear(t) => t.step(mine, v),
            };
            rest = tail;
        }
        v
    }

    /// The length, then each block's own check of its part.
    fn check_state(&self, state: &[f64]) -> Result<()> {
        if state.len() != self.state_len {
            return Err(Error::BadState("state"));
        }
        let mut rest = state;
        for b in &self.blocks {
            let (mine, tail) = rest.split_at(b.state_len());
            match b {
                Block::Operator(o) => o.check_state(mine)?,
                Block::Linear(t) => t.check_state(mine)?,
            }
            rest = tail;
        }
        Ok(())
    }

    /// The first block's range, when it is an operator with one.
    fn input_range(&self) -> Option<(f64, f64)> {
        match self.blocks.first() {
            Some(Block::Operator(o)) => o.input_range(),
            _ => None,
        }
    }
}

#[cfg(feature = "alloc")]
impl crate::OperatorKind for Series {
    fn inverse_any(&self) -> Result<AnyOperator> {
        Ok(AnyOperator::Series(self.inverse()?))
    }

    /// The blocks' common sample time, when one of them is timed.
    fn sample_time(&self) -> Option<f64> {
        self.dt
    }
}

/// Most samples [`rest_output`] holds a model at rest before it gives up.
pub const MAX_SETTLE: usize = 1 << 22;

/// The output `op` settles at when held at the input `u_rest` from its initial
/// state: the first sample for a rate-independent model, the steady state for
/// one with linear blocks (held until the output changes by no more than a
/// few roundings per sample). `NonFinite("u_rest")`; `Expected("u_rest", ..)`
/// for an input the model refuses (outside its range) or one at which it does
/// not settle within [`MAX_SETTLE`] samples. Allocates the state (start-up,
/// not the real-time loop).
pub fn rest_output(op: &AnyOperator, u_rest: f64) -> Result<f64> {
    crate::error::check_finite1("u_rest", u_rest)?;
    let mut state = alloc::vec![0.0; op.state_len()];
    op.init_state(&mut state);
    let mut spare = alloc::vec![0.0; op.state_len()];
    let refused = Error::Expected(
        "u_rest",
        "a rest command inside the model's input range, whose output is finite",
    );
    let mut prev = op
        .step_finite(&mut state, &mut spare, u_rest)
        .ok_or(refused)?;
    for _ in 0..MAX_SETTLE {
        let y = op
            .step_finite(&mut state, &mut spare, u_rest)
            .ok_or(refused)?;
        if abs(y - prev) <= 4.0 * f64::EPSILON * (1.0 + abs(y)) {
            return Ok(y);
        }
        prev = y;
    }
    Err(Error::Expected(
        "u_rest",
        "a model that settles when held at rest (its output still moves after MAX_SETTLE samples)",
    ))
}

/// The re-zeroing offset of a model: `y_rest - rest_output(op, u_rest)`, the
/// shift of its output that makes it predict the measured rest position
/// `y_rest` (`NonFinite("y_rest")`; `Expected("y_rest", ..)` when the
/// difference overflows).
pub fn rest_offset(op: &AnyOperator, y_rest: f64, u_rest: f64) -> Result<f64> {
    crate::error::check_finite1("y_rest", y_rest)?;
    let d = y_rest - rest_output(op, u_rest)?;
    if !d.is_finite() {
        return Err(Error::Expected(
            "y_rest",
            "a rest position whose distance from the model's within the range of a double",
        ));
    }
    Ok(d)
}

/// `op` with its output shifted by `d`, `y = op(x) + d`: the offset of its
/// last block moved when that is an [`Affine`] (a fit's saved output gain and
/// offset), else an `Affine(1, d)` appended (to the series' blocks when `op`
/// is a series).
pub fn shift_output(op: &AnyOperator, d: f64) -> Result<AnyOperator> {
    let moved = |a: &Affine| Affine::new(a.gain(), a.offset() + d);
    edit_end(op, true, moved, Affine::new(1.0, d)?)
}

/// `op` with its input shifted by `d`, `y = op(x - d)`: the offset of its
/// first block moved when that is an [`Affine`] `gain x + offset` (to
/// `offset - gain d`: a compensator that is the inverse of a fit's saved
/// model starts with one), else an `Affine(1, -d)` put first.
pub fn shift_input(op: &AnyOperator, d: f64) -> Result<AnyOperator> {
    let moved = |a: &Affine| Affine::new(a.gain(), a.offset() - a.gain() * d);
    edit_end(op, false, moved, Affine::new(1.0, -d)?)
}

/// Re-zero a model: [`shift_output`] by its [`rest_offset`].
pub fn rezero_model(op: &AnyOperator, y_rest: f64, u_rest: f64) -> Result<AnyOperator> {
    shift_output(op, rest_offset(op, y_rest, u_rest)?)
}

/// Re-zero a compensator (the inverse of a model): the model is its inverse
/// (`NoInverse("compensator")` without one), and the compensator's input is
/// shifted by the model's [`rest_offset`], so that it maps a wanted position
/// measured from the new zero to the command that reaches it.
pub fn rezero_compensator(comp: &AnyOperator, y_rest: f64, u_rest: f64) -> Result<AnyOperator> {
    shift_input(comp, compensator_rest_offset(comp, y_rest, u_rest)?)
}

/// The [`rest_offset`] of the model a compensator inverts (its inverse;
/// `NoInverse("compensator")` without one).
pub fn compensator_rest_offset(comp: &AnyOperator, y_rest: f64, u_rest: f64) -> Result<f64> {
    let model = comp
        .inverse()
        .map_err(|_| Error::NoInverse("compensator"))?;
    rest_offset(&model, y_rest, u_rest)
}

/// `op` with the [`Affine`] at its last (`last`) or first block replaced by
/// `moved(affine)`, or `extra` added at that end when there is none.
fn edit_end(
    op: &AnyOperator,
    last: bool,
    moved: impl Fn(&Affine) -> Result<Affine>,
    extra: Affine,
) -> Result<AnyOperator> {
    let dt = op.sample_time();
    let mut blocks = match op {
        AnyOperator::Affine(a) => return Ok(AnyOperator::Affine(moved(a)?)),
        AnyOperator::Series(s) => s.blocks.clone(),
        other => alloc::vec![Block::Operator(other.clone())],
    };
    let end = if last { blocks.len() - 1 } else { 0 };
    match blocks.get_mut(end) {
        Some(Block::Operator(AnyOperator::Affine(a))) => *a = moved(a)?,
        _ if last => blocks.push(Block::Operator(AnyOperator::Affine(extra))),
        _ => blocks.insert(0, Block::Operator(AnyOperator::Affine(extra))),
    }
    Ok(AnyOperator::Series(Series::new(blocks)?.at_sample_time(dt)))
}

// The series' model-file params: its blocks, each a nested model.
model_file_params! {
    use super::{Block, Series, MAX_BLOCKS};
    params SeriesParams;

    /// `"Series"`: `{"blocks": [model, ...]}`, each block a whole model file of
    /// an operator kind or `"DiscreteTF"`, first block first.
    #[derive(Debug, Clone, PartialEq)]
    pub struct SeriesParams {
        /// The blocks' params, first to last.
        pub blocks: Vec<Params>,
        /// The blocks' `meta` blocks (units, provenance), one per block.
        pub metas: Vec<Option<Meta>>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct SeriesRaw<'a> {
        #[serde(borrow)]
        blocks: Vec<&'a RawValue>,
    }

    impl KindParams for SeriesParams {
        fn decode(kind: &str, raw: &RawValue) -> Result<Self, FileError> {
            let r: SeriesRaw<'_> = typed(kind, raw)?;
            let (blocks, metas) = nested_models(kind, "blocks", &r.blocks, MAX_BLOCKS, "blocks")?;
            Ok(SeriesParams { blocks, metas })
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("blocks", Field::Models(&self.blocks, &self.metas));
        }

        /// Every block an operator or a transfer function, the linear blocks
        /// at one sample time.
        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let core = core(kind);
            let mut blocks = Vec::with_capacity(self.blocks.len());
            let mut dt: Option<f64> = None;
            for b in &self.blocks {
                let (block, block_dt) = match b.build().map_err(|e| e.context(kind))? {
                    Model::DiscreteTf(tf, d) => (Block::Linear(tf), Some(d)),
                    other => match other.into_operator() {
                        Some(op) => {
                            let d = op.sample_time();
                            (Block::Operator(op), d)
                        }
                        None => {
                            return Err(core(Error::Expected(
                                "blocks",
                                "operators and linear blocks (DiscreteTF, Creep) only",
                            )))
                        }
                    },
                };
                if let Some(d) = block_dt {
                    match dt {
                        Some(d0) if (d - d0).abs() > 1e-9 * d0 => {
                            return Err(core(Error::Expected(
                                "blocks",
                                "the same sample time dt in every linear block",
                            )))
                        }
                        _ => dt = Some(d),
                    }
                }
                blocks.push(block);
            }
            Ok(Model::Series(
                Series::new(blocks).map_err(core)?.at_sample_time(dt),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Creep, DeadZone, PrandtlIshlinskii};
    use proptest::prelude::*;
    use std::vec;

    use crate::operator::run_steps as run;

    #[test]
    fn a_series_carries_its_blocks_sample_time_through_inverse_and_rezero() {
        let creep = Creep::new(vec![0.1], vec![0.2], 1.0, 1e-3).unwrap();
        let s = Series::new(vec![
            Block::Operator(AnyOperator::Creep(creep)),
            Block::Operator(AnyOperator::Affine(Affine::new(2.0, 0.5).unwrap())),
        ])
        .unwrap();
        assert_eq!(crate::OperatorKind::sample_time(&s), Some(1e-3));
        assert_eq!(
            crate::OperatorKind::sample_time(&s.inverse().unwrap()),
            Some(1e-3)
        );
        // a transfer function carries no sample time of its own: the file's is given
        let g = DiscreteTF::new(&[0.0, 0.5], &[1.0, -0.5]).unwrap();
        let lin = Series::new(vec![Block::Linear(g)]).unwrap();
        assert_eq!(crate::OperatorKind::sample_time(&lin), None);
        let timed = lin.at_sample_time(Some(2e-4));
        assert_eq!(crate::OperatorKind::sample_time(&timed), Some(2e-4));
        let moved = edit_end(
            &AnyOperator::Series(timed),
            true,
            |a| Ok(*a),
            Affine::new(1.0, 0.1).unwrap(),
        )
        .unwrap();
        assert_eq!(moved.sample_time(), Some(2e-4));
    }

    #[test]
    fn rezeroing_moves_the_affine_offset_or_adds_one() {
        // y = 2 H[u] + 0.3 with H a P-I of plays from zero: H[0] = 0, so the
        // model rests at 0.3 and a sensor reading 1.0 at rest shifts it by 0.7.
        let pi =
            PrandtlIshlinskii::new(vec![0.0, 0.2], vec![0.6, 0.2], 1.0, 1.0, 0.0, 0.0).unwrap();
        let h = AnyOperator::PrandtlIshlinskii(pi);
        let a = AnyOperator::Affine(Affine::new(2.0, 0.3).unwrap());
        let model = AnyOperator::Series(
            Series::new(vec![Block::Operator(h.clone()), Block::Operator(a)]).unwrap(),
        );
        assert!((rest_offset(&model, 1.0, 0.0).unwrap() - 0.7).abs() < 1e-15);
        let u: Vec<f64> = (0..200).map(|k| (k as f64 * 0.07).sin()).collect();
        let again = rezero_model(&model, 1.0, 0.0).unwrap();
        let (y0, y1) = (run(&model, &u), run(&again, &u));
        assert!(y0.iter().zip(&y1).all(|(a, b)| (b - a - 0.7).abs() < 1e-12));
        let AnyOperator::Series(s) = &again else {
            panic!()
        };
        assert_eq!(s.blocks().len(), 2, "the offset moved, no block added");
        // Its compensator, re-zeroed, inverts the re-zeroed model.
        let comp = rezero_compensator(&model.inverse().unwrap(), 1.0, 0.0).unwrap();
        let back = run(&comp, &y1);
        assert!(back.iter().zip(&u).all(|(a, b)| (a - b).abs() < 1e-12));
        // A bare operator gets an Affine(1, d) at the right end.
        let bare = shift_output(&h, 0.25).unwrap();
        assert!(run(&bare, &u)
            .iter()
            .zip(run(&h, &u))
            .all(|(a, b)| (a - b - 0.25).abs() < 1e-15));
        let first = shift_input(&h, 0.25).unwrap();
        let shifted: Vec<f64> = u.iter().map(|x| x - 0.25).collect();
        assert_eq!(run(&first, &u), run(&h, &shifted));
        assert_eq!(
            rest_offset(&model, f64::NAN, 0.0),
            Err(Error::NonFinite("y_rest"))
        );
        assert_eq!(
            rest_offset(&model, 0.0, f64::INFINITY),
            Err(Error::NonFinite("u_rest"))
        );
    }

    #[test]
    fn the_rest_of_a_linear_block_is_its_steady_state() {
        // 0.4 z^-1 / (1 - 0.8 z^-1) has DC gain 2.
        let g = DiscreteTF::new(&[0.0, 0.4], &[1.0, -0.8]).unwrap();
        let op = AnyOperator::Series(Series::new(vec![Block::Linear(g)]).unwrap());
        assert!((rest_output(&op, 0.5).unwrap() - 1.0).abs() < 1e-13);
    }

    fn modified_pi_with_creep() -> Series {
        let pi = PrandtlIshlinskii::new(
            vec![0.25, 0.5, 1.0],
            vec![0.5, 0.3, 0.2],
            0.5,
            1.0,
            0.0,
            0.0,
        )
        .unwrap();
        let dz = DeadZone::new(vec![-1.0, 0.0, 1.5], vec![0.2, 1.0, 0.3]).unwrap();
        let creep = Creep::new(vec![0.5, 5.0], vec![0.02, 0.01], 1.0, 0.01).unwrap();
        Series::new(vec![
            Block::Operator(AnyOperator::PrandtlIshlinskii(pi)),
            Block::Operator(AnyOperator::DeadZone(dz)),
            Block::Operator(AnyOperator::Creep(creep)),
        ])
        .unwrap()
    }

    #[test]
    fn schur_cohn_agrees_with_known_roots() {
        assert!(schur_stable(&[1.0, -0.5])); // z = 0.5
        assert!(!schur_stable(&[1.0, 1.5])); // z = -1.5
        assert!(schur_stable(&[1.0, -1.2, 0.5])); // |z| = sqrt(0.5)
        assert!(!schur_stable(&[1.0, -2.5, 1.0])); // z = 2, 0.5
        assert!(!schur_stable(&[1.0, 0.0, 1.0])); // z = +-j, on the circle
        assert!(schur_stable(&[2.0, 0.0, 0.0])); // z = 0 twice
    }

    #[test]
    fn linear_inverses_are_refused_unless_causal_and_stable() {
        let delay = DiscreteTF::new(&[0.0, 1.0], &[1.0, -0.5]).unwrap();
        let s = Series::new(vec![Block::Linear(delay)]).unwrap();
        assert_eq!(s.inverse(), Err(Error::NoInverse(LINEAR_INVERSE)));
        let nmp = DiscreteTF::new(&[1.0, 1.5], &[1.0, -0.5]).unwrap();
        let s = Series::new(vec![Block::Linear(nmp)]).unwrap();
        assert_eq!(s.inverse(), Err(Error::NoInverse(LINEAR_INVERSE)));
        let ok = DiscreteTF::new(&[1.0, -0.3], &[1.0, -0.5]).unwrap();
        assert!(Series::new(vec![Block::Linear(ok)])
            .unwrap()
            .inverse()
            .is_ok());
    }

    proptest! {
        #[test]
        fn inverse_round_trip(y in prop::collection::vec(-2.0f64..2.0, 1..60)) {
            let s = modified_pi_with_creep();
            let u = run(&s.inverse().unwrap(), &y);
            for (a, b) in y.iter().zip(run(&s, &u)) {
                prop_assert!((a - b).abs() < 1e-9);
            }
        }

        #[test]
        fn equals_the_blocks_in_turn(u in prop::collection::vec(-2.0f64..2.0, 1..60)) {
            let s = modified_pi_with_creep();
            let mut v = u.clone();
            for b in s.blocks() {
                let one = Series::new(vec![b.clone()]).unwrap();
                v = run(&one, &v);
            }
            prop_assert!(run(&s, &u).iter().zip(&v).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}
