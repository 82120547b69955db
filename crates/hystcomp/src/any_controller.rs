//! Either controller a user deploys, behind one type: the single-axis
//! [`Controller`] or the multi-axis [`MimoController`], with the state of
//! either. The bindings hold one of these per controller handle, so that a
//! model file of either kind loads through one loader and the vector step,
//! the reset and the flat state are written once.
use crate::controller::{Controller, ControllerState};
use crate::error::{Error, Result};
use crate::mimo::{MimoController, MimoControllerState};

/// A deployable controller of either kind (immutable once built).
// (a binding holds one per handle, behind a pointer: boxing the variants
// would add an indirection to every step)
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum AnyController {
    /// One axis: a scalar reference, measurement and command.
    Single(Controller),
    /// Several axes around a decoupler: vectors of `p` references and
    /// measurements, `m` commands.
    Multi(MimoController),
}

/// The state of an [`AnyController`], of the same kind; made by
/// [`AnyController::state`].
#[derive(Debug, Clone, PartialEq)]
pub enum AnyControllerState {
    /// A single-axis controller's state.
    Single(ControllerState),
    /// A multi-axis controller's state.
    Multi(MimoControllerState),
}

/// The refusal of a state of the other kind of controller.
const OTHER_KIND: Error = Error::BadState("state");

impl AnyController {
    /// The single-axis controller, if it is one.
    pub fn single(&self) -> Option<&Controller> {
        match self {
            AnyController::Single(c) => Some(c),
            AnyController::Multi(_) => None,
        }
    }

    /// The multi-axis controller, if it is one.
    pub fn multi(&self) -> Option<&MimoController> {
        match self {
            AnyController::Single(_) => None,
            AnyController::Multi(c) => Some(c),
        }
    }

    /// The length `p` of a reference and of a measurement vector (1 for a
    /// single axis).
    pub fn inputs(&self) -> usize {
        match self {
            AnyController::Single(_) => 1,
            AnyController::Multi(c) => c.inputs(),
        }
    }

    /// The length `m` of a command vector (1 for a single axis).
    pub fn outputs(&self) -> usize {
        match self {
            AnyController::Single(_) => 1,
            AnyController::Multi(c) => c.outputs(),
        }
    }

    /// The sample time, seconds.
    pub fn dt(&self) -> f64 {
        match self {
            AnyController::Single(c) => c.dt(),
            AnyController::Multi(c) => c.dt(),
        }
    }

    /// A state at rest (allocated once).
    pub fn state(&self) -> AnyControllerState {
        match self {
            AnyController::Single(c) => AnyControllerState::Single(c.state()),
            AnyController::Multi(c) => AnyControllerState::Multi(c.state()),
        }
    }

    /// Return a state to rest (a state of the other kind is replaced by one
    /// at rest, which allocates).
    pub fn reset(&self, s: &mut AnyControllerState) {
        match (self, s) {
            (AnyController::Single(c), AnyControllerState::Single(st)) => c.reset(st),
            (AnyController::Multi(c), AnyControllerState::Multi(st)) => c.reset(st),
            (me, other) => *other = me.state(),
        }
    }

    /// One sample on vectors: `r` and `y` of [`AnyController::inputs`]
    /// values, `r_ahead` as many or none, `u` of [`AnyController::outputs`].
    /// A single axis takes vectors of one value (`LengthMismatch` naming
    /// the vector otherwise) and steps as [`Controller::step`]; several as
    /// [`MimoController::step_vec`]. Errors leave the state unchanged.
    /// Never allocates.
    pub fn step_vec(
        &self,
        s: &mut AnyControllerState,
        r: &[f64],
        y: &[f64],
        r_ahead: Option<&[f64]>,
        u: &mut [f64],
    ) -> Result<()> {
        match (self, s) {
            (AnyController::Single(c), AnyControllerState::Single(st)) => {
                let one = |x: &[f64], name| match x {
                    [v] => Ok(*v),
                    _ => Err(Error::LengthMismatch(name)),
                };
                let (rk, yk) = (one(r, "reference")?, one(y, "measurement")?);
                let ahead = match r_ahead {
                    Some(a) => one(a, "reference_ahead").and_then(|v| {
                        crate::error::check_finite1("reference_ahead", v).map(|()| v)
                    })?,
                    None => f64::NAN,
                };
                let [out] = u else {
                    return Err(Error::LengthMismatch("command"));
                };
                *out = c.step(st, rk, yk, ahead)?;
                Ok(())
            }
            (AnyController::Multi(c), AnyControllerState::Multi(st)) => {
                c.step_vec(st, r, y, r_ahead, u)
            }
            _ => Err(OTHER_KIND),
        }
    }

    /// Run over a block of rows: `r` and `y` row-major `(n, p)`, `u` `(n,
    /// m)` (for a single axis, `p = m = 1`: plain sequences), as
    /// [`Controller::run`] and [`MimoController::run`] do. On any error the
    /// state is as before the call. Never allocates.
    pub fn run(
        &self,
        s: &mut AnyControllerState,
        r: &[f64],
        y: &[f64],
        u: &mut [f64],
    ) -> Result<()> {
        match (self, s) {
            (AnyController::Single(c), AnyControllerState::Single(st)) => c.run(st, r, y, u),
            (AnyController::Multi(c), AnyControllerState::Multi(st)) => c.run(st, r, y, u),
            _ => Err(OTHER_KIND),
        }
    }

    /// Values in the flat form of a state.
    pub fn state_len(&self) -> usize {
        match self {
            AnyController::Single(c) => c.state_len(),
            AnyController::Multi(c) => c.state_len(),
        }
    }

    /// Write a state into `out` ([`Controller::get_state`],
    /// [`MimoController::get_state`]).
    pub fn get_state(&self, s: &AnyControllerState, out: &mut [f64]) -> Result<()> {
        match (self, s) {
            (AnyController::Single(c), AnyControllerState::Single(st)) => c.get_state(st, out),
            (AnyController::Multi(c), AnyControllerState::Multi(st)) => c.get_state(st, out),
            _ => Err(OTHER_KIND),
        }
    }

    /// Restore a state written by [`AnyController::get_state`]
    /// ([`Controller::set_state`], [`MimoController::set_state`]); a state
    /// of the other kind is replaced first.
    pub fn set_state(&self, s: &mut AnyControllerState, values: &[f64]) -> Result<()> {
        if values.len() != self.state_len() {
            return Err(Error::LengthMismatch("state"));
        }
        if !matches!(
            (self, &*s),
            (AnyController::Single(_), AnyControllerState::Single(_))
                | (AnyController::Multi(_), AnyControllerState::Multi(_))
        ) {
            *s = self.state();
        }
        match (self, s) {
            (AnyController::Single(c), AnyControllerState::Single(st)) => c.set_state(st, values),
            (AnyController::Multi(c), AnyControllerState::Multi(st)) => c.set_state(st, values),
            _ => Err(OTHER_KIND),
        }
    }
}

impl AnyControllerState {
    /// The single-axis state, if it is one.
    pub fn single_mut(&mut self) -> Option<&mut ControllerState> {
        match self {
            AnyControllerState::Single(s) => Some(s),
            AnyControllerState::Multi(_) => None,
        }
    }

    /// The multi-axis state, if it is one.
    pub fn multi_mut(&mut self) -> Option<&mut MimoControllerState> {
        match self {
            AnyControllerState::Single(_) => None,
            AnyControllerState::Multi(s) => Some(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mimo::controller::tests::axes;
    use std::vec;

    #[test]
    fn a_single_axis_steps_on_vectors_of_one() {
        let c = axes().remove(1);
        let any = AnyController::Single(c.clone());
        assert_eq!((any.inputs(), any.outputs()), (1, 1));
        let (mut s, mut t) = (any.state(), c.state());
        let mut u = [0.0];
        for k in 0..50 {
            let (r, y) = ((k as f64 * 0.1).sin(), (k as f64 * 0.1 - 0.3).sin());
            any.step_vec(&mut s, &[r], &[y], None, &mut u).unwrap();
            assert_eq!(u[0], c.step(&mut t, r, y, f64::NAN).unwrap());
        }
        let (r, y) = ([0.1, 0.2, 0.3], [0.0, 0.1, 0.1]);
        let (mut ua, mut ub) = ([0.0; 3], [0.0; 3]);
        any.run(&mut s, &r, &y, &mut ua).unwrap();
        c.run(&mut t, &r, &y, &mut ub).unwrap();
        assert_eq!(ua, ub);
        any.step_vec(&mut s, &[0.1], &[0.0], Some(&[0.2]), &mut u)
            .unwrap();
        assert_eq!(u[0], c.step(&mut t, 0.1, 0.0, 0.2).unwrap());
        for (r, y, a, m, name) in [
            (&[0.1, 0.2][..], &[0.0][..], None, 1, "reference"),
            (&[0.1], &[], None, 1, "measurement"),
            (&[0.1], &[0.0], Some(&[0.1, 0.2][..]), 1, "reference_ahead"),
            (&[0.1], &[0.0], Some(&[f64::NAN][..]), 1, "reference_ahead"),
            (&[0.1], &[0.0], None, 2, "command"),
        ] {
            let mut u = vec![0.0; m];
            let err = any.step_vec(&mut s, r, y, a, &mut u).unwrap_err();
            assert_eq!(err.parameter(), name);
        }
    }

    #[test]
    fn a_state_of_the_other_kind_is_refused_or_replaced() {
        let single = AnyController::Single(axes().remove(0));
        let multi =
            AnyController::Multi(MimoController::new(vec![1.0, 0.0, 0.0, 1.0], 2, axes()).unwrap());
        assert_eq!((multi.inputs(), multi.outputs()), (2, 2));
        let mut s = single.state();
        let mut u = [0.0; 2];
        let err = multi.step_vec(&mut s, &[0.0; 2], &[0.0; 2], None, &mut u);
        assert_eq!(err.unwrap_err(), Error::BadState("state"));
        let mut out = vec![0.0; multi.state_len()];
        assert!(multi.get_state(&s, &mut out).is_err());
        multi.reset(&mut s);
        assert_eq!(s, multi.state());
        let mut v = vec![0.0; single.state_len()];
        single.get_state(&single.state(), &mut v).unwrap();
        single.set_state(&mut s, &v).unwrap();
        assert!(matches!(s, AnyControllerState::Single(_)));
    }
}
