//! One enum over every rate-independent operator of the core, so that bindings,
//! loops and loaders can hold "some operator" without generics or boxing.
use crate::inverse_play::InversePlay;
use crate::operator::Operator;
use crate::play::Play;
use crate::prandtl_ishlinskii::PrandtlIshlinskii;
use crate::preisach::{Preisach, PreisachInverse};

/// Any operator of the core. Dispatch costs one `match` per call; the block
/// form dispatches once per block.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyOperator {
    /// The play operator.
    Play(Play),
    /// A Prandtl-Ishlinskii operator (also the exact inverse of one).
    PrandtlIshlinskii(PrandtlIshlinskii),
    /// The inverse-play model of Shan & Leang.
    InversePlay(InversePlay),
    /// A Preisach model (Leang & Devasia).
    Preisach(Preisach),
    /// The numerical inverse of a Preisach model.
    PreisachInverse(PreisachInverse),
}

macro_rules! dispatch {
    ($self:ident, $op:ident => $e:expr) => {
        match $self {
            AnyOperator::Play($op) => $e,
            AnyOperator::PrandtlIshlinskii($op) => $e,
            AnyOperator::InversePlay($op) => $e,
            AnyOperator::Preisach($op) => $e,
            AnyOperator::PreisachInverse($op) => $e,
        }
    };
}

impl Operator for AnyOperator {
    fn state_len(&self) -> usize {
        dispatch!(self, op => op.state_len())
    }
    fn init_state(&self, state: &mut [f64]) {
        dispatch!(self, op => op.init_state(state))
    }
    #[inline]
    fn step(&self, state: &mut [f64], x: f64) -> f64 {
        dispatch!(self, op => op.step(state, x))
    }
    fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
        dispatch!(self, op => op.step_block(state, input, output))
    }
    fn check_state(&self, state: &[f64]) -> crate::error::Result<()> {
        dispatch!(self, op => op.check_state(state))
    }
}
