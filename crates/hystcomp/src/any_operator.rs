//! What an operator kind adds to [`Operator`] to be a variant of
//! [`AnyOperator`], the one enum over every operator of the core, so that
//! bindings, loops and loaders can hold "some operator" without generics or
//! boxing.
//!
//! `AnyOperator` itself is generated from the registry lines in `lib.rs` (see
//! [`registry`](crate::registry)): an operator kind implements this trait in
//! its own module and names its type on its line; the bindings, which ask the
//! enum for the kind, the inverse and linearity, need no new arm.
use crate::error::Result;
use crate::operator::Operator;
use crate::AnyOperator;

/// An operator kind of the registry.
pub trait OperatorKind: Operator {
    /// The inverse the core offers for this operator, as an [`AnyOperator`]
    /// (exact, numerical, or the forward model of an inverse), or the core's
    /// `NoInverse` naming the condition that fails.
    fn inverse_any(&self) -> Result<AnyOperator>;

    /// The sample time of a linear block that carries one (seconds); `None`
    /// for an operator that is not tied to a sample time.
    fn sample_time(&self) -> Option<f64> {
        None
    }
}
