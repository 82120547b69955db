//! The Preisach model of Leang & Devasia (sections III-IV): a weighted grid of relays
//! over the Preisach plane, simulated by its memory curve, with a numerical
//! inverse, initial states, bounded memory and a Gaussian weight constructor.
//! See `docs/preisach.md` for the equations and conventions.

// `!(a > b)` is used on purpose: it is also true when either side is NaN, which
// keeps the per-sample code panic-free and NaN-safe without extra branches.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
mod gaussian;
mod grid;
mod inverse;
mod model;

#[cfg(test)]
mod tests;

pub use gaussian::{gaussian_weights, GaussianShape};
pub use grid::{Density, MAX_LEVELS};
#[cfg(feature = "serde")]
pub use inverse::PreisachInverseParams;
pub use inverse::{InverseStep, PreisachInverse, Saturation};
pub use model::{
    Initial, Preisach, PreisachConfig, DEMAG_CYCLES_PER_LEVEL, DEMAG_MIN_CYCLES,
    DEMAG_SAMPLES_PER_CYCLE, HEADER, MAX_CAPACITY, MIN_CAPACITY,
};
#[cfg(feature = "serde")]
pub use model::{PreisachInitial, PreisachParams};
