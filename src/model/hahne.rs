//! Hahne et al.'s refocusing distance by chief-ray intersection (paper Sec. 4.1, Eqs. 17–22, and
//! Appendix B.1), implemented as the geometry is written there, not by algebraic shortcut.
//!
//! Frame of this module (a horizontal cross-section): z is measured along the optical axis from
//! the MLA toward the main lens (so the sensor is at z = −f_m and H_cam at z = d); a ray is the
//! line y(z) = slope·z + y0 with y0 its height in the MLA plane. The central microlens sits on
//! the optical axis; microlens j has its centre at s_j = j·d_ML (Table A5 with the array centred).

use super::error::{finite, is_pole, ModelError};
use super::params::SpcParams;
use super::projection::d_mli_mm;
use super::thin_lens;

/// A camera-side ray y(z) = `slope`·z + `y0_mm` in this module's frame (z from the MLA toward the
/// main lens).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChiefRay {
    /// dy/dz (dimensionless).
    pub slope: f64,
    /// Height at the MLA plane z = 0, mm.
    pub y0_mm: f64,
}

impl ChiefRay {
    /// Height at `z_mm`.
    pub fn at(&self, z_mm: f64) -> f64 {
        self.slope * z_mm + self.y0_mm
    }

    /// z where this ray meets `other`; a pole when they are parallel.
    pub fn intersect_z_mm(&self, other: &ChiefRay) -> Result<f64, ModelError> {
        let ds = self.slope - other.slope;
        if is_pole(ds, self.slope.abs() + other.slope.abs()) {
            return Err(ModelError::Pole {
                equation: "Eq. 19 z_i",
                name: "slope difference",
                value: ds,
                reason: "the rays are parallel: the virtual image is at infinity",
            });
        }
        finite("z_i", (other.y0_mm - self.y0_mm) / ds)
    }
}

/// Ŝ = −s_px/S (Eq. 17), mm: the metric disparity on the sensor between the images of one scene
/// point behind neighbouring microlenses, relative to their MICs. (A shift of S pixels per
/// sub-aperture step means one microlens step per 1/S pixels; the sign flip is Hahne et al.'s
/// convention.) Pole at S = 0: the point is imaged onto the MLA and seen by a single microlens.
pub fn metric_disparity_mm(cam: &SpcParams, s_px: f64) -> Result<f64, ModelError> {
    cam.validate()?;
    finite("s_px", s_px)?;
    if s_px == 0.0 {
        return Err(ModelError::Pole {
            equation: "Eq. 17 Ŝ(S)",
            name: "s_px",
            value: s_px,
            reason: "S = 0: the point lies in the MLA plane (infinite disparity)",
        });
    }
    finite("S_hat", -cam.s_px_mm / s_px)
}

/// The ray from the sensor position u = j·d_MLI + `pixel_offset_mm` (the MIC of microlens j plus an
/// offset, Table A5's u_{c+i,j}) through the microlens centre s_j = j·d_ML (Eq. A1):
/// slope (s_j − u)/f_m, height s_j at the MLA.
pub fn chief_ray(cam: &SpcParams, j: i64, pixel_offset_mm: f64) -> Result<ChiefRay, ModelError> {
    let d_mli = d_mli_mm(cam)?;
    finite("pixel_offset_mm", pixel_offset_mm)?;
    let s_j = j as f64 * cam.d_ml_mm;
    let u = j as f64 * d_mli + pixel_offset_mm;
    Ok(ChiefRay {
        slope: finite("slope", (s_j - u) / cam.f_m_mm)?,
        y0_mm: finite("s_j", s_j)?,
    })
}

/// z_i = −d_ML·f_m/(d_ML − (d_MLI + Ŝ)) (Eqs. 19, 21): where the axial ray f(z) = 0 (from the
/// central MIC) meets f̃(z) (from the pixel at d_MLI + Ŝ behind the neighbouring microlens, Eq. 18);
/// computed by intersecting the two rays. At S = 0 (Ŝ → ∞) the limit z_i = 0 is returned: the
/// image lies in the MLA plane.
pub fn intersection_z_mm(cam: &SpcParams, s_px: f64) -> Result<f64, ModelError> {
    cam.validate()?;
    if s_px == 0.0 {
        return Ok(0.0);
    }
    let s_hat = metric_disparity_mm(cam, s_px)?;
    let f = chief_ray(cam, 0, 0.0)?;
    let f_tilde = chief_ray(cam, 1, s_hat)?;
    f.intersect_z_mm(&f_tilde)
}

/// Hahne et al.'s refocusing distance o = (1/f_M − 1/i)⁻¹ with i = d − z_i (Eq. 22), mm from
/// H_scene, for a sub-aperture shift `s_px` (this crate's sign of S). Numerically equal to Eq. 7,
/// with the same domain: a shift whose distance would be ≤ 0 is [`ModelError::OutOfDomain`].
pub fn refocus_distance_mm(cam: &SpcParams, s_px: f64) -> Result<f64, ModelError> {
    let z_i = intersection_z_mm(cam, s_px)?;
    let i_mm = cam.d_mm - z_i;
    let o = thin_lens::object_distance_mm(cam.f_main_mm, i_mm)?;
    if o <= 0.0 {
        return Err(ModelError::OutOfDomain {
            equation: "Eq. 22 o(S)",
            name: "s_px",
            value: s_px,
            reason: "no real object (o > 0) refocuses with this shift (beyond infinity)",
        });
    }
    Ok(o)
}
