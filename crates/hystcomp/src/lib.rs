//! hystcomp core: rate-independent hysteresis operators (play, Prandtl-Ishlinskii,
//! inverse-play, Preisach), linear systems and controllers for piezo positioners.
//!
//! Every operator keeps its parameters (validated once, immutable) apart from its
//! state (small, `Copy` where possible). `step(&self, &mut state, x)` never
//! allocates, never panics and never re-validates.
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod closed_loop;
pub mod discrete_tf;
pub mod error;
pub mod pid;
pub mod play;
pub mod repetitive;

pub use error::Error;
pub mod operator;
pub mod papers;

pub use operator::Operator;
pub mod inverse_play;
pub mod prandtl_ishlinskii;
pub mod preisach;

pub use inverse_play::InversePlay;
pub use play::Play;
pub use prandtl_ishlinskii::PrandtlIshlinskii;
pub use preisach::{Preisach, PreisachInverse};
pub mod any_operator;
#[cfg(feature = "serde")]
pub mod model_file;

pub use any_operator::AnyOperator;
