//! hystcomp core: rate-independent hysteresis operators (play, Prandtl-Ishlinskii,
//! inverse-play, Preisach), linear systems and controllers for piezo positioners.
//!
//! Every operator keeps its parameters (validated once, immutable) apart from its
//! state (small, `Copy` where possible). `step(&self, &mut state, x)` never
//! allocates, never panics and never re-validates.
//!
//! # Features and `no_std`
//! The crate is `#![no_std]` unless the `std` feature (on by default) is on.
//! Without any feature it needs no heap: the play, the P-I operator and its
//! exact inverse on caller-provided arrays
//! ([`prandtl_ishlinskii::PrandtlIshlinskiiRef`]), the inverse-play model on
//! caller arrays ([`inverse_play::InversePlayRef`]), the PID, transfer
//! functions of bounded order ([`discrete_tf::FixedDiscreteTF`]) and the
//! repetitive controller on a caller-provided delay line
//! ([`repetitive::RcStateRef`]). `alloc` adds the types that own heap memory:
//! [`PrandtlIshlinskii`], [`InversePlay`], [`discrete_tf::DiscreteTF`],
//! [`repetitive::RcState`], the Preisach model, the closed loop and
//! [`AnyOperator`]. `std` adds `std::error::Error` for [`Error`].
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "alloc")]
extern crate alloc;
#[cfg(all(test, not(feature = "std")))]
extern crate std;

mod math;
mod monotone_root;

pub use monotone_root::SLOPE_RATIO;

pub mod bouc_wen;
#[cfg(feature = "alloc")]
pub mod closed_loop;
#[cfg(feature = "alloc")]
pub mod controller;
#[cfg(feature = "alloc")]
pub mod creep;
#[cfg(feature = "alloc")]
pub mod dead_zone;
pub mod discrete_tf;
pub mod duhem;
pub mod error;
pub mod pid;
pub mod play;
pub mod repetitive;
pub mod time_parallel;

pub use error::Error;
pub mod operator;
pub mod papers;

pub use operator::Operator;
pub mod inverse_play;
#[cfg(feature = "alloc")]
pub mod pi_jacobian;
pub mod prandtl_ishlinskii;
#[cfg(feature = "alloc")]
pub mod preisach;
#[cfg(feature = "alloc")]
pub mod series;

pub use bouc_wen::BoucWen;
#[cfg(feature = "alloc")]
pub use controller::Controller;
#[cfg(feature = "alloc")]
pub use creep::Creep;
#[cfg(feature = "alloc")]
pub use dead_zone::DeadZone;
pub use duhem::Duhem;
#[cfg(feature = "alloc")]
pub use inverse_play::InversePlay;
pub use play::Play;
#[cfg(feature = "alloc")]
pub use prandtl_ishlinskii::PrandtlIshlinskii;
#[cfg(feature = "alloc")]
pub use preisach::{Preisach, PreisachInverse};
#[cfg(feature = "alloc")]
pub use series::Series;
#[cfg(feature = "alloc")]
pub mod any_operator;
#[cfg(feature = "serde")]
pub mod model_file;

// The operator kinds, one line each (a new operator adds its module above and
// its line here; the model-file schema adds its kind in `model_file`).
#[cfg(feature = "alloc")]
any_operator! {
    /// The play operator.
    Play(Play) = "Play", inverse |_p| Err(Error::NoInverse("kind"));
    /// A Prandtl-Ishlinskii operator (also the exact inverse of one).
    PrandtlIshlinskii(PrandtlIshlinskii) = "PrandtlIshlinskii",
        inverse |p| Ok(AnyOperator::PrandtlIshlinskii(p.inverse()?));
    /// The inverse-play model of Shan & Leang.
    InversePlay(InversePlay) = "InversePlay",
        inverse |p| Ok(AnyOperator::PrandtlIshlinskii(p.inverse()?));
    /// A Preisach model (Leang & Devasia).
    Preisach(Preisach) = "Preisach", inverse |p| Ok(AnyOperator::PreisachInverse(p.inverse()));
    /// The numerical inverse of a Preisach model.
    PreisachInverse(PreisachInverse) = "PreisachInverse",
        inverse |p| Ok(AnyOperator::Preisach(p.forward().clone()));
    /// The piezo Bouc-Wen model (or its exact or approximate inverse).
    BoucWen(BoucWen) = "BoucWen", inverse |p| Ok(AnyOperator::BoucWen(p.inverse()?));
    /// The generalized Duhem model (or its exact inverse).
    Duhem(Duhem) = "Duhem", inverse |p| Ok(AnyOperator::Duhem(p.inverse()?));
    /// Kuhnen's dead-zone (superposition) operator, memoryless.
    DeadZone(DeadZone) = "DeadZone", inverse |p| Ok(AnyOperator::DeadZone(p.inverse()?));
    /// A linear creep block (sum of first-order sections) or its inverse: not
    /// rate-independent, but stepped like an operator.
    Creep(Creep) = "Creep", inverse |p| Ok(AnyOperator::Creep(p.inverse()?));
    /// A series of operators and linear blocks.
    Series(Series) = "Series", inverse |p| Ok(AnyOperator::Series(p.inverse()?));
}
