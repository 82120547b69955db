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
//! [`repetitive::RcState`], the Preisach model, the closed loop,
//! [`AnyOperator`] and the multi-input models of [`mimo`] ([`AnyMimo`]). `std` adds `std::error::Error` for [`Error`].
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "alloc")]
extern crate alloc;
#[cfg(all(test, not(feature = "std")))]
extern crate std;

#[macro_use]
pub mod registry;
mod math;
mod monotone_root;

pub use monotone_root::SLOPE_RATIO;

pub mod affine;
#[cfg(feature = "alloc")]
pub mod any_controller;
pub mod biquad;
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
pub mod mimo;
#[cfg(feature = "alloc")]
pub mod pi_jacobian;
pub mod prandtl_ishlinskii;
#[cfg(feature = "alloc")]
pub mod preisach;
#[cfg(feature = "alloc")]
pub mod rate_prandtl_ishlinskii;
#[cfg(feature = "alloc")]
pub mod series;

pub use affine::Affine;
pub use biquad::Biquad;
pub use bouc_wen::BoucWen;
pub use duhem::Duhem;
pub use play::Play;
// Behind `alloc`: the types that own heap memory.
#[cfg(feature = "alloc")]
pub use crate::{
    any_controller::AnyController,
    any_operator::OperatorKind,
    controller::Controller,
    creep::Creep,
    dead_zone::DeadZone,
    inverse_play::InversePlay,
    mimo::{MimoController, MimoOperator},
    prandtl_ishlinskii::PrandtlIshlinskii,
    preisach::{Preisach, PreisachInverse},
    rate_prandtl_ishlinskii::RatePrandtlIshlinskii,
    series::Series,
};
#[cfg(feature = "alloc")]
pub mod any_operator;
#[cfg(feature = "serde")]
pub mod model_file;

/// The registry of model kinds: a kind the core runs, by its number (in C,
/// `hystcomp_model_kind`; numbers are part of the C ABI and new kinds are only
/// appended) and its name in model files (`hystcomp_model_kind_name()`).
/// `Other` stands for a valid model file of a kind the core does not run (a
/// composite that a binding builds from core kinds, such as the Python
/// package's stages).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A valid hystcomp model file of a kind the core does not run.
    Other = 0,
    /// `"Play"`: the play operator.
    Play = 1,
    /// `"PrandtlIshlinskii"`: a P-I operator (also the exact inverse of one).
    PrandtlIshlinskii = 2,
    /// `"InversePlay"`: Shan & Leang's inverse-play model.
    InversePlay = 3,
    /// `"Preisach"`: a Preisach model.
    Preisach = 4,
    /// `"PreisachInverse"`: the numerical inverse of a Preisach model (the
    /// file holds the forward model).
    PreisachInverse = 5,
    /// `"DiscreteTF"`: a discrete transfer function.
    DiscreteTf = 6,
    /// `"PID"`: the discrete PID.
    Pid = 7,
    /// `"RepetitiveControl"`: the plug-in repetitive controller.
    RepetitiveControl = 8,
    /// `"BoucWen"`: the piezo Bouc-Wen model, its exact or approximate inverse.
    BoucWen = 9,
    /// `"Controller"`: PID, repetitive control and a feedforward compensator,
    /// deployed as one (not an operator).
    Controller = 10,
    /// `"Duhem"`: the generalized Duhem model or its exact inverse.
    Duhem = 11,
    /// `"DeadZone"`: Kuhnen's dead-zone (superposition) operator.
    DeadZone = 12,
    /// `"Creep"`: a linear creep block (sum of first-order sections) or its inverse.
    Creep = 13,
    /// `"Series"`: a series of operators and linear blocks.
    Series = 14,
    /// `"Biquad"`: a second-order section (a notch, for one).
    Biquad = 15,
    /// `"Affine"`: the memoryless map `gain x + offset` (a fit's output gain
    /// and offset).
    Affine = 16,
    /// `"RatePrandtlIshlinskii"`: a rate-dependent P-I operator (thresholds
    /// that grow with the input's rate) or its exact inverse.
    RatePrandtlIshlinskii = 17,
    /// `"StateSpace"`: a discrete multi-input multi-output state space with
    /// per-input delays (not an operator: its samples are vectors).
    StateSpace = 18,
    /// `"Hammerstein"`: one SISO operator per input, then a state space.
    Hammerstein = 19,
    /// `"LFR"`: a state space with SISO operators inside its loop (a linear
    /// fractional representation).
    Lfr = 20,
    /// `"MimoController"`: a decoupling matrix and one `"Controller"` per
    /// axis, deployed as one (not an operator).
    MimoController = 21,
}

// The registry: one line per kind, in number order (see `registry`). A line
// names the kind's model-file params, what building them gives (the `Model`
// variant) and, for a kind stepped as an operator, whether it is linear and
// its `AnyOperator` type.
kinds! {
    /// A play operator.
    Play = "Play", play::PlayParams => (Play), nonlinear operator Play;
    /// A P-I operator (also the exact inverse of one).
    PrandtlIshlinskii = "PrandtlIshlinskii", prandtl_ishlinskii::PiParams
        => (PrandtlIshlinskii), nonlinear operator PrandtlIshlinskii;
    /// An inverse-play model (Shan & Leang).
    InversePlay = "InversePlay", inverse_play::InversePlayParams
        => (InversePlay), nonlinear operator InversePlay;
    /// A Preisach model (Leang & Devasia).
    Preisach = "Preisach", preisach::PreisachParams => (Preisach), nonlinear operator Preisach;
    /// The numerical inverse of the Preisach model held here (the forward).
    PreisachInverse = "PreisachInverse", preisach::PreisachInverseParams
        => (Preisach), nonlinear operator PreisachInverse;
    /// A transfer function and its sample time.
    DiscreteTf = "DiscreteTF", discrete_tf::DiscreteTfParams => (discrete_tf::DiscreteTF, f64);
    /// A PID and its sample time.
    Pid = "PID", pid::PidParams => (pid::Pid, f64);
    /// A repetitive controller and the sample time it was designed for.
    RepetitiveControl = "RepetitiveControl", repetitive::RcParams
        => (repetitive::RepetitiveControl, Option<f64>);
    /// A Bouc-Wen model (in its mode).
    BoucWen = "BoucWen", bouc_wen::BoucWenParams => (BoucWen), nonlinear operator BoucWen;
    /// A controller (not an operator).
    Controller = "Controller", model_file::ControllerParams => (Controller);
    /// A generalized Duhem model (in its mode).
    Duhem = "Duhem", duhem::DuhemParams => (Duhem), nonlinear operator Duhem;
    /// Kuhnen's dead-zone (superposition) operator, memoryless.
    DeadZone = "DeadZone", dead_zone::DeadZoneParams => (DeadZone), nonlinear operator DeadZone;
    /// A linear creep block (sum of first-order sections) or its inverse: not
    /// rate-independent, but stepped like an operator; it carries its sample time.
    Creep = "Creep", creep::CreepParams => (Creep), linear operator Creep;
    /// A series of operators and linear blocks.
    Series = "Series", series::SeriesParams => (Series), nonlinear operator Series;
    /// A second-order section (biquad), linear; it carries its sample time.
    Biquad = "Biquad", biquad::BiquadParams => (Biquad), linear operator Biquad;
    /// The affine map `gain x + offset`, memoryless, with its exact inverse.
    Affine = "Affine", affine::AffineParams => (Affine), nonlinear operator Affine;
    /// A rate-dependent P-I operator (in its mode); it carries its sample time.
    RatePrandtlIshlinskii = "RatePrandtlIshlinskii", rate_prandtl_ishlinskii::RatePiParams
        => (RatePrandtlIshlinskii), nonlinear operator RatePrandtlIshlinskii;
    /// A multi-input multi-output state space with per-input delays.
    StateSpace = "StateSpace", mimo::StateSpaceParams => (mimo::StateSpace)
        as mimo mimo::StateSpace;
    /// One SISO operator per input, then a state space.
    Hammerstein = "Hammerstein", mimo::HammersteinParams => (mimo::Hammerstein)
        as mimo mimo::Hammerstein;
    /// A state space with SISO operators inside its loop.
    Lfr = "LFR", mimo::LfrParams => (mimo::Lfr) as mimo mimo::Lfr;
    /// A multi-axis controller (not an operator).
    MimoController = "MimoController", mimo::MimoControllerParams => (mimo::MimoController);
}
