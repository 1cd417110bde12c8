//! [`SpcParams`]: the paraxial description of a standard plenoptic camera in the paper's notation
//! (Appendix A, Table A1).

use serde::{Deserialize, Serialize};

use super::error::{finite, positive, ModelError};
use super::thin_lens;

/// Paraxial parameters of a standard plenoptic camera (SPC), in the paper's notation.
///
/// Sign conventions (paper, Fig. 2 and Appendix A): distances along the optical axis, positive
/// toward the sensor. `d_mm` is measured from the main lens camera-side principal plane H_cam to the
/// MLA (its scene-side principal plane); `x_mm` is the signed distance from H_cam to the exit pupil
/// (positive when the exit pupil lies on the sensor side of H_cam). The MLA–sensor distance equals
/// `f_m_mm` (an SPC). Object distances o are measured from H_scene toward the scene, image distances
/// i from H_cam toward the sensor.
///
/// Fields are public for convenience; every model function validates them with
/// [`SpcParams::validate`] and returns a [`ModelError`] for impossible values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpcParams {
    /// f_M: main lens focal length (mm), > 0.
    pub f_main_mm: f64,
    /// X: signed distance H_cam → exit pupil (mm), + toward the sensor.
    pub x_mm: f64,
    /// d: distance H_cam → MLA (mm), > 0 and > X.
    pub d_mm: f64,
    /// f_m: microlens focal length (mm) = MLA–sensor distance, > 0.
    pub f_m_mm: f64,
    /// d_ML: microlens pitch (mm), > 0.
    pub d_ml_mm: f64,
    /// s_px: pixel pitch (mm), > 0.
    pub s_px_mm: f64,
}

/// Relative tolerance within which `d = f_M` counts as focused at infinity.
const INFINITY_FOCUS_RTOL: f64 = 1e-12;

impl SpcParams {
    /// A camera focused at object distance `o_f_mm` (from H_scene): d from the thin lens equation
    /// (Eq. 1), d = f_M·o_f/(o_f − f_M), or d = f_M when `o_f_mm` is `+∞` (as in the paper, Sec. 5.2).
    ///
    /// Errors if o_f ≤ f_M (no real image) or any parameter is invalid.
    pub fn focused_at(
        f_main_mm: f64,
        x_mm: f64,
        o_f_mm: f64,
        f_m_mm: f64,
        d_ml_mm: f64,
        s_px_mm: f64,
    ) -> Result<Self, ModelError> {
        let d_mm = if o_f_mm == f64::INFINITY {
            positive("f_main_mm", f_main_mm)?
        } else {
            thin_lens::image_distance_mm(f_main_mm, o_f_mm)?
        };
        let p = Self {
            f_main_mm,
            x_mm,
            d_mm,
            f_m_mm,
            d_ml_mm,
            s_px_mm,
        };
        p.validate()?;
        Ok(p)
    }

    /// Checks the domain: all finite, f_M, d, f_m, d_ML, s_px > 0, and F = d − X > 0 (the exit
    /// pupil lies in front of the MLA), and d ≥ f_M (a real focus distance, possibly infinite).
    pub fn validate(&self) -> Result<(), ModelError> {
        positive("f_main_mm", self.f_main_mm)?;
        finite("x_mm", self.x_mm)?;
        positive("d_mm", self.d_mm)?;
        positive("f_m_mm", self.f_m_mm)?;
        positive("d_ml_mm", self.d_ml_mm)?;
        positive("s_px_mm", self.s_px_mm)?;
        if self.d_mm - self.x_mm <= 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "x_mm",
                value: self.x_mm,
                reason: "the exit pupil must lie in front of the MLA (F = d − X > 0)",
            });
        }
        if self.d_mm < self.f_main_mm * (1.0 - INFINITY_FOCUS_RTOL) {
            return Err(ModelError::InvalidParameter {
                name: "d_mm",
                value: self.d_mm,
                reason: "d < f_M: the MLA is inside the focal length, no real focus distance",
            });
        }
        Ok(())
    }

    /// F = d − X: distance between the UV plane (exit pupil) and the ST plane (MLA), mm (Sec. 2.2).
    pub fn f_uv_st_mm(&self) -> Result<f64, ModelError> {
        self.validate()?;
        finite("F", self.d_mm - self.x_mm)
    }

    /// Δ = Δ_UV/Δ_ST = s_px·(d − X)/(f_m·d_ML) (Sec. 2.3, used in Eqs. 5–7), dimensionless.
    pub fn delta(&self) -> Result<f64, ModelError> {
        self.validate()?;
        delta_checked(self.s_px_mm * (self.d_mm - self.x_mm) / (self.f_m_mm * self.d_ml_mm))
    }

    /// Δ̃ = Δ at X = 0 = s_px·d/(f_m·d_ML) (Eq. 8), dimensionless.
    pub fn delta_x0(&self) -> Result<f64, ModelError> {
        self.validate()?;
        delta_checked(self.s_px_mm * self.d_mm / (self.f_m_mm * self.d_ml_mm))
    }

    /// True when d = f_M (within 1e-12 relative): the camera is focused at infinity.
    pub fn is_focused_at_infinity(&self) -> bool {
        (self.d_mm - self.f_main_mm).abs() <= INFINITY_FOCUS_RTOL * self.f_main_mm.abs()
    }

    /// o_f: focus distance from H_scene (mm), by Eq. 1 from d: o_f = f_M·d/(d − f_M).
    /// Returns `f64::INFINITY` (documented, not an error) when d = f_M.
    pub fn focus_distance_mm(&self) -> Result<f64, ModelError> {
        self.validate()?;
        if self.is_focused_at_infinity() {
            return Ok(f64::INFINITY);
        }
        thin_lens::object_distance_mm(self.f_main_mm, self.d_mm)
    }

    /// The same camera with X = 0 (the exit pupil moved into H_cam), the assumption of Eqs. 8–10.
    pub fn with_x0(&self) -> Self {
        Self { x_mm: 0.0, ..*self }
    }
}

/// Δ must be finite and > 0 (it is a ratio of positive lengths; 0 or ∞ means the parameters are
/// too extreme for f64).
fn delta_checked(delta: f64) -> Result<f64, ModelError> {
    if delta.is_finite() && delta > 0.0 {
        Ok(delta)
    } else {
        Err(ModelError::InvalidParameter {
            name: "delta",
            value: delta,
            reason:
                "Δ = s_px(d − X)/(f_m·d_ML) under- or overflows: camera parameters out of range",
        })
    }
}
