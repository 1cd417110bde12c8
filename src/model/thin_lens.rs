//! The thin (thick) lens equation, Eq. 1: 1/f_M = 1/o + 1/i.
//!
//! o is measured from H_scene toward the scene, i from H_cam toward the sensor, both positive for a
//! real object and its real image.

use super::error::{finite, is_pole, positive, ModelError};

/// Image distance i = f·o/(o − f) from H_cam (Eq. 1), mm.
///
/// Algebraic over all finite `o_mm` (o < f gives a negative, virtual image distance, which the
/// paper's curves use for λ → 0); `+∞` gives i = f. Pole at o = f: the object in the front focal
/// plane images at infinity.
pub fn image_distance_mm(f_mm: f64, o_mm: f64) -> Result<f64, ModelError> {
    conjugate("Eq. 1 i(o)", "o_mm", f_mm, o_mm)
}

/// Object distance o = f·i/(i − f) from H_scene (Eq. 1), mm.
///
/// Algebraic over all finite `i_mm`; `+∞` gives o = f. Pole at i = f (the object is at infinity).
pub fn object_distance_mm(f_mm: f64, i_mm: f64) -> Result<f64, ModelError> {
    conjugate("Eq. 1 o(i)", "i_mm", f_mm, i_mm)
}

fn conjugate(
    equation: &'static str,
    name: &'static str,
    f_mm: f64,
    v_mm: f64,
) -> Result<f64, ModelError> {
    positive("f_mm", f_mm)?;
    if v_mm == f64::INFINITY {
        return Ok(f_mm);
    }
    finite(name, v_mm)?;
    let den = v_mm - f_mm;
    if is_pole(den, f_mm) {
        return Err(ModelError::Pole {
            equation,
            name,
            value: v_mm,
            reason: "distance equals the focal length: the conjugate is at infinity",
        });
    }
    finite("conjugate distance", f_mm * v_mm / den)
}
