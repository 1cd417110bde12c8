//! The error type of the paper's equations: every pole or empty domain is a named error, never a
//! silent `inf` or `NaN`.

use thiserror::Error;

/// Why an equation of the paper could not be evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// An input or camera parameter is NaN or infinite where a finite value is required.
    #[error("{name} = {value}: must be a finite number")]
    NonFinite {
        /// Parameter name in the paper's notation (e.g. `o_mm`, `d_mm`).
        name: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A parameter lies outside the physical domain of the model (e.g. a non-positive pitch).
    #[error("{name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name in the paper's notation.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the domain is.
        reason: &'static str,
    },
    /// The equation has a pole at this input (its denominator vanishes).
    #[error("{equation}: pole at {name} = {value} ({reason})")]
    Pole {
        /// Equation label, e.g. `"Eq. 7 o(S)"`.
        equation: &'static str,
        /// Name of the input at which the pole lies.
        name: &'static str,
        /// The input value.
        value: f64,
        /// The geometric meaning of the pole.
        reason: &'static str,
    },
    /// The result exists algebraically but has no physical meaning (e.g. a negative object
    /// distance for a shift that focuses "beyond infinity").
    #[error("{equation}: no real solution for {name} = {value} ({reason})")]
    OutOfDomain {
        /// Equation label.
        equation: &'static str,
        /// Name of the input.
        name: &'static str,
        /// The input value.
        value: f64,
        /// Why there is no physical solution.
        reason: &'static str,
    },
    /// A λ = o/o_f form was asked for a camera focused at infinity (o_f = ∞, d = f_M).
    #[error("{equation}: needs a finite focus distance o_f, but the camera is focused at infinity (d = f_M)")]
    InfiniteFocus {
        /// Equation label.
        equation: &'static str,
    },
    /// A model fit could not be carried out.
    #[error("fit: {reason}")]
    Fit {
        /// What went wrong.
        reason: String,
    },
}

/// Relative tolerance below which a denominator counts as zero (a pole).
pub(crate) const POLE_RTOL: f64 = 1e-12;

/// `Ok(v)` if `v` is finite, else [`ModelError::NonFinite`].
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NonFinite { name, value })
    }
}

/// `Ok(v)` if `v` is finite and `> 0`.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, ModelError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::InvalidParameter {
            name,
            value,
            reason: "must be > 0",
        })
    }
}

/// True when `den` is zero relative to `scale` (the size of the terms that make it up).
pub(crate) fn is_pole(den: f64, scale: f64) -> bool {
    !den.is_finite() || den.abs() <= POLE_RTOL * scale.abs().max(f64::MIN_POSITIVE)
}
