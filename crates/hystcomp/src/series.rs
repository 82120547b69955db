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
}

impl Series {
    /// Build the series of `blocks` (at least one, at most [`MAX_BLOCKS`]).
    pub fn new(blocks: Vec<Block>) -> Result<Self> {
        check_count("blocks", blocks.len(), MAX_BLOCKS, "blocks")?;
        let state_len = blocks.iter().map(Block::state_len).sum();
        Ok(Series { blocks, state_len })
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
        Series::new(blocks)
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

#[cfg(feature = "serde")]
pub use self::file::SeriesParams;

impl crate::OperatorKind for Series {
    fn inverse_any(&self) -> Result<AnyOperator> {
        Ok(AnyOperator::Series(self.inverse()?))
    }
}

/// The series' model-file params: its blocks, each a nested model.
#[cfg(feature = "serde")]
mod file {
    use super::{Block, Series, MAX_BLOCKS};
    use crate::model_file::kit::*;

    /// `"Series"`: `{"blocks": [model, ...]}`, each block a whole model file of
    /// an operator kind or `"DiscreteTF"`, first block first.
    #[derive(Debug, Clone, PartialEq)]
    pub struct SeriesParams {
        /// The blocks' params, first to last.
        pub blocks: Vec<Params>,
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
            if r.blocks.is_empty() {
                return Err(FileError::from_core(kind, Error::Empty("blocks")));
            }
            if r.blocks.len() > MAX_BLOCKS {
                let e = Error::AtMost("blocks", MAX_BLOCKS, "blocks");
                return Err(FileError::from_core(kind, e));
            }
            let mut blocks = Vec::with_capacity(r.blocks.len());
            for raw in r.blocks {
                let inner = envelope(raw.get(), "blocks").map_err(|e| e.context(kind))?;
                match Params::decode(&inner).map_err(|e| e.context(kind))? {
                    Some(p) => blocks.push(p),
                    None => {
                        return Err(FileError::parse(
                            "blocks",
                            format!(
                                "blocks: expected models of core kinds, got kind {:?}",
                                inner.kind
                            ),
                        ))
                    }
                }
            }
            Ok(SeriesParams { blocks })
        }

        fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
            f("blocks", Field::Models(&self.blocks));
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
            Ok(Model::Series(Series::new(blocks).map_err(core)?))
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
