//! The memoryless affine map `y = gain x + offset`: where a fitted model's
//! output gain and offset live. A fit of a hysteresis family works in
//! normalised units and predicts the recorded output as `gain H[u] + offset`
//! (the sensor's sign, scale and zero); saved as `Series(H, Affine(gain,
//! offset))`, the file reproduces the fit's predictions in Python and in C.
//!
//! Its exact inverse is the affine map `x = (y - offset) / gain`, i.e.
//! `Affine(1 / gain, -offset / gain)`, for `gain != 0`. No state. Re-zeroing a
//! deployed model at start-up is a change of `offset`.
use crate::error::{check_finite1, Error, Result};
use crate::operator::Operator;

/// A memoryless affine map, validated: `gain` finite and non-zero, `offset`
/// finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    gain: f64,
    offset: f64,
}

impl Affine {
    /// `y = gain x + offset`: both finite (`NonFinite`), `gain != 0`
    /// (`Expected("gain", ..)`: a zero gain maps every input to one output,
    /// which no model of a stage is).
    pub fn new(gain: f64, offset: f64) -> Result<Self> {
        check_finite1("gain", gain)?;
        check_finite1("offset", offset)?;
        if gain == 0.0 {
            return Err(Error::Expected("gain", "a non-zero gain"));
        }
        Ok(Affine { gain, offset })
    }

    /// The gain.
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// The offset.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// The exact inverse, `Affine(1 / gain, -offset / gain)`; refused
    /// (`NoInverse("gain")`) when `1 / gain` or `offset / gain` overflows.
    pub fn inverse(&self) -> Result<Self> {
        let g = 1.0 / self.gain;
        let o = -self.offset / self.gain;
        if !g.is_finite() || !o.is_finite() {
            return Err(Error::NoInverse("gain"));
        }
        Affine::new(g, o).map_err(|_| Error::NoInverse("gain"))
    }

    /// `gain x + offset`.
    #[inline]
    pub fn eval(&self, x: f64) -> f64 {
        self.gain * x + self.offset
    }
}

memoryless_operator!(Affine);

operator_kind!(Affine => Affine);

// The affine map's model-file params.
model_file_params! {
    use super::Affine;

    /// `"Affine"`: `{"gain": number, "offset": number = 0}`, the map `y = gain
    /// x + offset`.
    pub struct AffineParams {
        /// The gain, non-zero.
        pub gain: f64,
        /// The offset (default 0).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pub offset: Option<f64>,
    }

    impl PlainParams for AffineParams {
        fn build(&self, kind: &str) -> Result<Model, FileError> {
            let a = Affine::new(self.gain, self.offset.unwrap_or(0.0));
            Ok(Model::Affine(a.map_err(core(kind))?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_and_inverts_exactly() {
        let a = Affine::new(-2.5, 1e6).unwrap();
        assert_eq!(a.eval(3.0), -2.5 * 3.0 + 1e6);
        let inv = a.inverse().unwrap();
        for x in [-7.0, 0.0, 0.125, 3.0e5] {
            let back = inv.eval(a.eval(x));
            assert!((back - x).abs() <= 1e-15 * (1e6 + x.abs()), "{x}: {back}");
        }
        assert_eq!(inv.inverse().unwrap().gain(), -2.5);
        let mut state = [0.0; 0];
        assert_eq!(a.step(&mut state, 2.0), a.eval(2.0));
    }

    #[test]
    fn refuses_bad_parameters_naming_them() {
        assert_eq!(
            Affine::new(0.0, 1.0),
            Err(Error::Expected("gain", "a non-zero gain"))
        );
        assert_eq!(Affine::new(f64::NAN, 1.0), Err(Error::NonFinite("gain")));
        assert_eq!(
            Affine::new(1.0, f64::INFINITY),
            Err(Error::NonFinite("offset"))
        );
        assert_eq!(
            Affine::new(1e-310, 1.0).unwrap().inverse(),
            Err(Error::NoInverse("gain"))
        );
    }
}
