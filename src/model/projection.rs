//! Microlens image centres and the MIC-grid scaling (paper Sec. 4.1–4.2): d_MLI (Eq. 20) and
//! M_proj (Eqs. 24, 25).
//!
//! The MICs are the projections of the exit-pupil centre (at X from H_cam) through the microlens
//! centres onto the sensor, f_m behind the MLA; so the MIC grid is the microlens grid scaled by
//! (1 + f_m/(d − X)) (Fig. 8).

use super::error::{finite, ModelError};
use super::params::SpcParams;

/// d_MLI = d_ML·f_m/(d − X) + d_ML (Eq. 20): distance between neighbouring microlens image
/// centres on the sensor, mm (projection centre: the exit pupil).
pub fn d_mli_mm(cam: &SpcParams) -> Result<f64, ModelError> {
    cam.validate()?;
    finite(
        "d_MLI",
        cam.d_ml_mm * cam.f_m_mm / (cam.d_mm - cam.x_mm) + cam.d_ml_mm,
    )
}

/// d_MLI under the thin-lens assumption X = 0 (projection centre H_cam): d_ML·(1 + f_m/d), mm.
pub fn d_mli_x0_mm(cam: &SpcParams) -> Result<f64, ModelError> {
    d_mli_mm(&cam.with_x0())
}

/// d_MLI in pixels: [`d_mli_mm`] / s_px.
pub fn d_mli_px(cam: &SpcParams) -> Result<f64, ModelError> {
    finite("d_MLI_px", d_mli_mm(cam)? / cam.s_px_mm)
}

/// M_proj = (1 + f_m/d)⁻¹ (Eq. 24): Dansereau et al.'s scaling between the MIC grid and the
/// microlens grid, which assumes the projection centre at H_cam (X = 0).
pub fn m_proj_dansereau(cam: &SpcParams) -> Result<f64, ModelError> {
    cam.validate()?;
    finite("M_proj", 1.0 / (1.0 + cam.f_m_mm / cam.d_mm))
}

/// M_proj = (1 + f_m/(d − X))⁻¹ (Eq. 25): the scaling with the exit pupil as projection centre;
/// equals d_ML/d_MLI.
pub fn m_proj(cam: &SpcParams) -> Result<f64, ModelError> {
    cam.validate()?;
    finite("M_proj", 1.0 / (1.0 + cam.f_m_mm / (cam.d_mm - cam.x_mm)))
}
