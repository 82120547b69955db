//! Multi-input multi-output models: the interface they share
//! ([`MimoOperator`]), their linear part ([`StateSpace`]), per-input
//! hysteresis before it ([`Hammerstein`]) and nonlinearity inside its loop
//! ([`Lfr`]), each about an operating point ([`OperatingPoint`]), and their control: the multi-axis controller
//! ([`MimoController`]) and its closed loop ([`MimoLoop`]). Equations:
//! docs/mimo.md.
mod closed_loop;
pub(crate) mod controller;
mod hammerstein;
mod lfr;
mod linear;
mod operating_point;
mod operator;
mod state_space;

pub use closed_loop::{MimoLoop, MimoLoopState};
#[cfg(feature = "serde")]
pub use controller::MimoControllerParams;
pub use controller::{MimoController, MimoControllerState};
pub use hammerstein::Hammerstein;
#[cfg(feature = "serde")]
pub use hammerstein::HammersteinParams;
pub use lfr::Lfr;
#[cfg(feature = "serde")]
pub use lfr::LfrParams;
pub use linear::{Delays, Matrix, MAX_CHANNELS, MAX_INPUT_DELAY, MAX_STATES};
pub use operating_point::OperatingPoint;
pub use operator::MimoOperator;
pub use state_space::StateSpace;
#[cfg(feature = "serde")]
pub use state_space::StateSpaceParams;
