//! One enum over every rate-independent operator of the core, so that bindings,
//! loops and loaders can hold "some operator" without generics or boxing.
//!
//! The enum is declared in `lib.rs` with [`any_operator!`], one entry per
//! operator kind (its type, its name in model files, and its inverse), next to
//! the kind's module: adding an operator does not touch this file, and the
//! bindings, which ask the enum for the kind and the inverse, need no new arm.

/// Declare `AnyOperator` over the listed operator types, with its `Operator`
/// implementation (one `match` per call; the block form dispatches once per
/// block).
#[macro_export]
#[doc(hidden)]
macro_rules! any_operator {
    ($( $(#[$doc:meta])* $variant:ident($ty:ty) = $name:literal, inverse |$p:ident| $inv:expr; )*) => {
        /// Any operator of the core. Dispatch costs one `match` per call; the
        /// block form dispatches once per block.
        #[derive(Debug, Clone, PartialEq)]
        pub enum AnyOperator {
            $( $(#[$doc])* $variant($ty), )*
        }

        impl AnyOperator {
            /// The operator's name in model files (its kind in the registry).
            pub fn kind_name(&self) -> &'static str {
                match self { $( AnyOperator::$variant(_) => $name, )* }
            }

            /// The inverse the core offers for this operator (exact, numerical,
            /// or the forward model of an inverse), or the core's `NoInverse`
            /// naming the condition that fails.
            pub fn inverse(&self) -> $crate::error::Result<AnyOperator> {
                match self { $( AnyOperator::$variant($p) => $inv, )* }
            }
        }

        impl $crate::operator::Operator for AnyOperator {
            fn state_len(&self) -> usize {
                match self { $( AnyOperator::$variant(op) => op.state_len(), )* }
            }
            fn init_state(&self, state: &mut [f64]) {
                match self { $( AnyOperator::$variant(op) => op.init_state(state), )* }
            }
            #[inline]
            fn step(&self, state: &mut [f64], x: f64) -> f64 {
                match self { $( AnyOperator::$variant(op) => op.step(state, x), )* }
            }
            fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
                match self {
                    $( AnyOperator::$variant(op) => op.step_block(state, input, output), )*
                }
            }
            fn step_block_finite(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) -> bool {
                match self {
                    $( AnyOperator::$variant(op) => op.step_block_finite(state, input, output), )*
                }
            }
            fn check_state(&self, state: &[f64]) -> $crate::error::Result<()> {
                match self { $( AnyOperator::$variant(op) => op.check_state(state), )* }
            }
            fn input_range(&self) -> Option<(f64, f64)> {
                match self { $( AnyOperator::$variant(op) => op.input_range(), )* }
            }
        }
    };
}
