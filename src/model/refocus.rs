//! Refocusing with the exit pupil (paper Sec. 2.3): α (Eq. 3), S(α) (Eq. 5), S(o) (Eq. 6),
//! o(S) (Eq. 7), and the X = 0 variants S̃(o) (Eq. 9) and õ(S) (Eq. 10).
//!
//! S is the shift in pixels between neighbouring sub-aperture images (integer light-field
//! indexing as in Dansereau et al.): refocusing onto o means L_F'(i,j,k,l) = L_F(i + k·S, j + l·S,
//! k, l). S = 0 at the focus distance o_f; S > 0 for o < o_f (α > 1), S < 0 beyond o_f.
//! Object distances o are from H_scene and must be > 0 (`+∞` allowed where stated).

use super::error::{finite, is_pole, ModelError};
use super::params::SpcParams;

/// Checks an object distance: > 0 and finite, or `+∞` when `allow_inf`.
pub(crate) fn object_distance(
    name: &'static str,
    o_mm: f64,
    allow_inf: bool,
) -> Result<f64, ModelError> {
    if allow_inf && o_mm == f64::INFINITY {
        return Ok(o_mm);
    }
    finite(name, o_mm)?;
    if o_mm <= 0.0 {
        return Err(ModelError::InvalidParameter {
            name,
            value: o_mm,
            reason: "object distance must be > 0 (a real object in front of H_scene)",
        });
    }
    Ok(o_mm)
}

/// α = F'/F = (o(f_M − X) + f_M·X)/((o − f_M)(d − X)) (Eq. 3): the refocusing parameter that
/// moves the virtual sensor from the MLA (distance F = d − X from the exit pupil) to the image of
/// `o_mm` (distance F' = i − X). `o_mm = +∞` gives (f_M − X)/(d − X).
///
/// Pole at o = f_M (the image is at infinity).
pub fn alpha(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    cam.validate()?;
    let o = object_distance("o_mm", o_mm, true)?;
    let (f, x, d) = (cam.f_main_mm, cam.x_mm, cam.d_mm);
    if o == f64::INFINITY {
        return finite("alpha", (f - x) / (d - x));
    }
    let den = (o - f) * (d - x);
    if is_pole(o - f, f) {
        return Err(ModelError::Pole {
            equation: "Eq. 3 α(o)",
            name: "o_mm",
            value: o,
            reason: "o = f_M: the image is at infinity",
        });
    }
    finite("alpha", (o * (f - x) + f * x) / den)
}

/// S(α) = Δ·(1 − 1/α) (Eq. 5), pixels. Pole at α = 0 (virtual sensor in the exit pupil).
pub fn shift_from_alpha_px(cam: &SpcParams, alpha: f64) -> Result<f64, ModelError> {
    let delta = cam.delta()?;
    finite("alpha", alpha)?;
    if alpha == 0.0 {
        return Err(ModelError::Pole {
            equation: "Eq. 5 S(α)",
            name: "alpha",
            value: alpha,
            reason: "α = 0: the virtual sensor lies in the exit pupil",
        });
    }
    finite("S", delta * (1.0 - 1.0 / alpha))
}

/// S(o) = Δ·(o(f_M − d) + f_M·d)/(o(f_M − X) + f_M·X) (Eq. 6), pixels.
///
/// `o_mm` > 0 or `+∞` (S(∞) = Δ(f_M − d)/(f_M − X)). Pole where o(f_M − X) + f_M·X = 0, i.e.
/// o = −f_M·X/(f_M − X): the object whose image lies in the exit pupil (α = 0); this is at o > 0
/// for X < 0 or X > f_M.
pub fn shift_px(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    shift_with_delta("Eq. 6 S(o)", cam, cam.delta()?, cam.x_mm, o_mm)
}

/// S̃(o) = Δ̃·(o(f_M − d) + f_M·d)/(o·f_M) (Eq. 9): Eq. 6 with X = 0, pixels (the shift a model
/// that ignores the exit pupil predicts). `o_mm` > 0 or `+∞`.
pub fn shift_x0_px(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    shift_with_delta("Eq. 9 S̃(o)", cam, cam.delta_x0()?, 0.0, o_mm)
}

fn shift_with_delta(
    equation: &'static str,
    cam: &SpcParams,
    delta: f64,
    x: f64,
    o_mm: f64,
) -> Result<f64, ModelError> {
    let o = object_distance("o_mm", o_mm, true)?;
    let (f, d) = (cam.f_main_mm, cam.d_mm);
    if o == f64::INFINITY {
        return finite("S", delta * (f - d) / (f - x));
    }
    let den = o * (f - x) + f * x;
    if is_pole(den, o * f) {
        return Err(ModelError::Pole {
            equation,
            name: "o_mm",
            value: o,
            reason: "o(f_M − X) + f_M·X = 0: the image lies in the exit pupil",
        });
    }
    finite("S", delta * (o * (f - d) + f * d) / den)
}

/// o(S) = f_M·(d·Δ − S·X)/(S(f_M − X) − Δ(f_M − d)) (Eq. 7), mm from H_scene: the refocusing
/// distance of a sub-aperture shift `s_px`.
///
/// Pole at S = Δ(f_M − d)/(f_M − X) = S(∞) (refocused to infinity). A shift whose distance
/// would be ≤ 0 (beyond infinity, or behind H_scene) is [`ModelError::OutOfDomain`].
pub fn distance_mm(cam: &SpcParams, s_px: f64) -> Result<f64, ModelError> {
    distance_with_delta("Eq. 7 o(S)", cam, cam.delta()?, cam.x_mm, s_px)
}

/// õ(S) = f_M·d·Δ̃/(S·f_M − Δ̃(f_M − d)) (Eq. 10): Eq. 7 with X = 0, mm (the distance a model
/// that ignores the exit pupil assigns to shift `s_px`). Pole at S = Δ̃(f_M − d)/f_M.
pub fn distance_x0_mm(cam: &SpcParams, s_px: f64) -> Result<f64, ModelError> {
    distance_with_delta("Eq. 10 õ(S)", cam, cam.delta_x0()?, 0.0, s_px)
}

fn distance_with_delta(
    equation: &'static str,
    cam: &SpcParams,
    delta: f64,
    x: f64,
    s_px: f64,
) -> Result<f64, ModelError> {
    finite("s_px", s_px)?;
    let (f, d) = (cam.f_main_mm, cam.d_mm);
    let den = s_px * (f - x) - delta * (f - d);
    let scale = (s_px * (f - x)).abs() + (delta * (f - d)).abs() + delta * f * 1e-3;
    if is_pole(den, scale) {
        return Err(ModelError::Pole {
            equation,
            name: "s_px",
            value: s_px,
            reason: "the shift refocuses to infinity",
        });
    }
    let o = f * (d * delta - s_px * x) / den;
    if !o.is_finite() || o <= 0.0 {
        return Err(ModelError::OutOfDomain {
            equation,
            name: "s_px",
            value: s_px,
            reason: "no real object (o > 0) refocuses with this shift (beyond infinity)",
        });
    }
    Ok(o)
}

/// S(∞) = Δ(f_M − d)/(f_M − X), pixels: the shift that refocuses to infinity, i.e. the pole of
/// Eq. 7. Shifts on the far side of it (S < S(∞) for X < f_M) have no real object distance.
pub fn shift_at_infinity_px(cam: &SpcParams) -> Result<f64, ModelError> {
    shift_px(cam, f64::INFINITY)
}

/// The object distance o = −f_M·X/(f_M − X) (mm) at the pole of Eq. 6, where the image lies in
/// the exit pupil (α = 0); `None` when that distance is not a real object (≤ 0 or X = f_M), which
/// is the case for 0 ≤ X < f_M.
pub fn shift_pole_distance_mm(cam: &SpcParams) -> Result<Option<f64>, ModelError> {
    cam.validate()?;
    let (f, x) = (cam.f_main_mm, cam.x_mm);
    if is_pole(f - x, f) {
        return Ok(None);
    }
    let o = -f * x / (f - x);
    Ok((o.is_finite() && o > 0.0).then_some(o))
}

/// do/dS of Eq. 7 (mm per pixel of shift): −f_M²·Δ·(d − X)/(S(f_M − X) − Δ(f_M − d))².
///
/// The sensitivity of the refocusing distance to a shift error: a shift measured δS off moves
/// the distance by ≈ |do/dS|·δS. It grows as S approaches S(∞) (the pole of Eq. 7), which is why
/// cameras focused at infinity resolve far distances poorly (paper Sec. 5.3, II). Same domain as
/// [`distance_mm`].
pub fn distance_per_shift_mm_per_px(cam: &SpcParams, s_px: f64) -> Result<f64, ModelError> {
    distance_mm(cam, s_px)?;
    let delta = cam.delta()?;
    let (f, x, d) = (cam.f_main_mm, cam.x_mm, cam.d_mm);
    let den = s_px * (f - x) - delta * (f - d);
    finite("do/dS", -f * f * delta * (d - x) / (den * den))
}
