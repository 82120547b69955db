//! The optional `"meta"` block of a model file: what a model is of and where
//! it came from. Files without it load as before; the reader checks its keys
//! and types like the params'.
use alloc::boxed::Box;
use alloc::format;
use alloc::string::{String, ToString};
use alloc::vec::Vec;

use serde::{Deserialize, Serialize};

use super::error::FileError;
use crate::error::SampleTime;

/// Longest delay a model file may declare, in samples (2^24, about 28 min at
/// 10 kHz).
pub const MAX_DELAY: u64 = crate::controller::MAX_DELAY as u64;

/// Declares a block of optional keys: every field is an `Option`, left out of
/// the file when `None`; unknown keys are refused.
macro_rules! optional_keys {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident: Option<$t:ty>,)* }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            $(
                $(#[$fm])*
                #[serde(default, skip_serializing_if = "Option::is_none")]
                pub $f: Option<$t>,
            )*
        }
    };
}

optional_keys! {
    /// Units, delay, sample time and provenance of a model. Every field is
    /// optional.
    pub struct Meta {
        /// Units of the model's input (e.g. "V").
        pub input_units: Option<String>,
        /// Units of the model's output (e.g. "um").
        pub output_units: Option<String>,
        /// Delay between input and output, in samples (at most [`MAX_DELAY`]).
        pub delay: Option<u64>,
        /// The sample time the model was identified at, in seconds.
        pub dt: Option<f64>,
        /// Where the model came from (boxed: a nested model's meta stays small).
        pub provenance: Option<Box<Provenance>>,
        /// The scan a controller was designed for.
        pub scan: Option<Box<Scan>>,
    }
}

optional_keys! {
    /// The triangle scan a controller was designed for: every key given.
    pub struct Scan {
        /// Scan frequency, Hz (> 0).
        pub frequency_hz: Option<f64>,
        /// Lowest position of the scan, output units.
        pub lo: Option<f64>,
        /// Highest position of the scan, output units (> lo).
        pub hi: Option<f64>,
    }
}

impl Scan {
    /// `(frequency_hz, lo, hi)`, every key given, finite, a frequency > 0 and
    /// `lo < hi`; else the message naming what is wrong.
    pub fn values(&self) -> Result<(f64, f64, f64), String> {
        let (Some(f), Some(lo), Some(hi)) = (self.frequency_hz, self.lo, self.hi) else {
            return Err("meta: scan: expected frequency_hz, lo and hi".to_string());
        };
        if !(f.is_finite() && f > 0.0) {
            return Err(format!(
                "meta: scan.frequency_hz: expected a finite frequency > 0 (Hz), got {f}"
            ));
        }
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "meta: scan.hi: expected finite lo < hi, got lo = {lo}, hi = {hi}"
            ));
        }
        Ok((f, lo, hi))
    }
}

optional_keys! {
    /// What a model was fitted from, when, how, and how well.
    pub struct Provenance {
        /// What the model was fitted from (a recording's file name, a stage).
        pub source: Option<String>,
        /// When (ISO 8601).
        pub created: Option<String>,
        /// How (the fit method, e.g. "fit_pi(form='free')").
        pub method: Option<String>,
        /// The tool and version that wrote the file.
        pub software: Option<String>,
        /// Samples the model was fitted on.
        pub samples: Option<u64>,
        /// Fit error on the training data: max |e| in percent of output range.
        pub e_max: Option<f64>,
        /// Fit error on the training data: rms in percent of output range.
        pub e_rms: Option<f64>,
        /// Validation error (held-out data): max |e| in percent of output range.
        pub val_e_max: Option<f64>,
        /// Validation error (held-out data): rms in percent of output range.
        pub val_e_rms: Option<f64>,
        /// The recording's noise floor: rms in percent of output range.
        pub noise_floor: Option<f64>,
        /// How the validation errors were measured (e.g. "5-fold blocked
        /// cross-validation").
        pub validation: Option<String>,
        /// The families the model was chosen from, when it was chosen.
        pub candidates: Option<Vec<Candidate>>,
    }
}

optional_keys! {
    /// One family a model was chosen from, and how well it predicted held-out data.
    pub struct Candidate {
        /// The fit method's name.
        pub method: Option<String>,
        /// Its held-out error: rms in percent of output range (the mean over the
        /// folds when cross-validated).
        pub val_e_rms: Option<f64>,
        /// The standard error of that mean over the folds.
        pub cv_se: Option<f64>,
        /// How many coefficients it fitted.
        pub params: Option<u64>,
        /// "ok", "skipped" or "failed".
        pub status: Option<String>,
    }
}

impl Meta {
    /// Read and check a meta block from raw JSON text.
    pub fn read(text: &str) -> Result<Meta, FileError> {
        if !super::envelope::is_object(text) {
            return Err(FileError::parse(
                "meta",
                format!(
                    "meta: expected a dict (JSON object), got {}",
                    super::envelope::json_type(text)
                ),
            ));
        }
        let de = &mut serde_json::Deserializer::from_str(text);
        let meta: Meta = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e
                .into_inner()
                .to_string()
                .replace("unknown field", "unknown key")
                .replace("duplicate field", "duplicated key");
            FileError::parse("meta", format!("meta: {path}: {inner}"))
        })?;
        meta.check()?;
        Ok(meta)
    }

    /// Check the values (delay within [`MAX_DELAY`], a valid sample time,
    /// errors >= 0).
    pub fn check(&self) -> Result<(), FileError> {
        let bad = |m: String| Err(FileError::new(super::FileErrorCode::Invalid, "meta", m));
        if let Some(d) = self.delay {
            if d > MAX_DELAY {
                return bad(format!(
                    "meta: delay: expected at most {MAX_DELAY} samples, got {d}"
                ));
            }
        }
        if let Some(dt) = self.dt {
            if let Err(e) = SampleTime::check("dt", dt) {
                return bad(format!(
                    "meta: {e} (seconds, {} to {})",
                    SampleTime::MIN,
                    SampleTime::MAX
                ));
            }
        }
        if let Some(scan) = &self.scan {
            if let Err(m) = scan.values() {
                return bad(m);
            }
        }
        if let Some(p) = &self.provenance {
            for (name, v) in [
                ("e_max", p.e_max),
                ("e_rms", p.e_rms),
                ("val_e_max", p.val_e_max),
                ("val_e_rms", p.val_e_rms),
                ("noise_floor", p.noise_floor),
            ]
            .into_iter()
            .chain(p.candidates.iter().flatten().flat_map(|c| {
                [
                    ("candidates.val_e_rms", c.val_e_rms),
                    ("candidates.cv_se", c.cv_se),
                ]
            })) {
                if let Some(v) = v {
                    if v < 0.0 {
                        return bad(format!(
                            "meta: provenance.{name}: expected a value >= 0 (percent), got {v}"
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The block as JSON text (for bindings that hand it on).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_else(|_| "{}".to_string())
    }
}
