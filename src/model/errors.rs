//! Error models for ignoring the exit pupil (paper Sec. 3, Eqs. 11–16), in the o form and in the
//! λ = o/o_f form. All are relative errors (dimensionless); negative values are underestimates.
//!
//! - ERR_S: relative error of the shift S̃(o) predicted with X = 0 (Eqs. 11, 12).
//! - ERR_õ: correct (measured) shift S(o), distance from the X = 0 model õ(S) (Eqs. 13, 14).
//! - ERR_S̃: shift from the X = 0 model S̃(o), distance from the correct o(S) (Eqs. 15, 16).
//!
//! The o forms accept cameras focused at infinity (terms in 1/o_f vanish); the λ forms need a
//! finite o_f and return [`ModelError::InfiniteFocus`] otherwise. o must be > 0, λ must be > 0
//! (all errors diverge for λ → 0).

use super::error::{finite, is_pole, ModelError};
use super::params::SpcParams;
use super::refocus::object_distance;

fn finite_focus(equation: &'static str, cam: &SpcParams) -> Result<f64, ModelError> {
    let o_f = cam.focus_distance_mm()?;
    if o_f.is_finite() {
        Ok(o_f)
    } else {
        Err(ModelError::InfiniteFocus { equation })
    }
}

fn lambda_arg(lambda: f64) -> Result<f64, ModelError> {
    object_distance("lambda", lambda, false)
}

fn pole(
    equation: &'static str,
    name: &'static str,
    value: f64,
    reason: &'static str,
) -> ModelError {
    ModelError::Pole {
        equation,
        name,
        value,
        reason,
    }
}

/// ERR_S(o) = (S̃(o) − S(o))/S(o) = X·(d·f_M − o(d − f_M))/(o·f_M·(d − X)) (Eq. 11).
///
/// Finite at o = o_f (where S = 0) in this closed form: it is 0 there.
pub fn err_s(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    cam.validate()?;
    let o = object_distance("o_mm", o_mm, false)?;
    let (f, x, d) = (cam.f_main_mm, cam.x_mm, cam.d_mm);
    finite("ERR_S", x * (d * f - o * (d - f)) / (o * f * (d - x)))
}

/// ERR_S(λ) = X(λ − 1)/(λ·o_f·(X/d − 1)) (Eq. 12), λ = o/o_f.
pub fn err_s_lambda(cam: &SpcParams, lambda: f64) -> Result<f64, ModelError> {
    let o_f = finite_focus("Eq. 12 ERR_S(λ)", cam)?;
    let l = lambda_arg(lambda)?;
    let (x, d) = (cam.x_mm, cam.d_mm);
    finite("ERR_S", x * (l - 1.0) / (l * o_f * (x / d - 1.0)))
}

/// lim_{λ→∞} ERR_S(λ) = X/(o_f·(X/d − 1)) (Sec. 3, after Eq. 16).
pub fn err_s_lambda_limit(cam: &SpcParams) -> Result<f64, ModelError> {
    let o_f = finite_focus("ERR_S(λ → ∞)", cam)?;
    let (x, d) = (cam.x_mm, cam.d_mm);
    finite("ERR_S limit", x / (o_f * (x / d - 1.0)))
}

/// ERR_õ(o) = (õ(S(o)) − o)/o in the closed form of Eq. 13:
/// −(X(d − f_M) + (o/o_f)X(f_M − d) + X·f_M·d(1/o_f − 1/o)) / (f_M(d − X) + (o/o_f)X(f_M − d) + X·f_M·d/o_f).
///
/// Pole where the denominator vanishes: S(o) equals the pole of Eq. 10 (õ at infinity).
pub fn err_o_tilde(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    cam.validate()?;
    let o = object_distance("o_mm", o_mm, false)?;
    let o_f = cam.focus_distance_mm()?;
    let (f, x, d) = (cam.f_main_mm, cam.x_mm, cam.d_mm);
    let r = o / o_f; // 0 when o_f = ∞
    let inv_of = 1.0 / o_f;
    let num = x * (d - f) + r * x * (f - d) + x * f * d * (inv_of - 1.0 / o);
    let den = f * (d - x) + r * x * (f - d) + x * f * d * inv_of;
    let scale = (f * (d - x)).abs() + (r * x * (f - d)).abs() + (x * f * d * inv_of).abs();
    if is_pole(den, scale) {
        return Err(pole(
            "Eq. 13 ERR_õ(o)",
            "o_mm",
            o,
            "S(o) is the pole of õ(S): the X = 0 model puts the object at infinity",
        ));
    }
    finite("ERR_õ", -num / den)
}

/// ERR_õ(λ) = X(λ − 1)²/(λ·o_f(1 − X/d) − X(λ − 1)λ) (Eq. 14).
pub fn err_o_tilde_lambda(cam: &SpcParams, lambda: f64) -> Result<f64, ModelError> {
    let o_f = finite_focus("Eq. 14 ERR_õ(λ)", cam)?;
    let l = lambda_arg(lambda)?;
    let (x, d) = (cam.x_mm, cam.d_mm);
    let a = l * o_f * (1.0 - x / d);
    let b = x * (l - 1.0) * l;
    if is_pole(a - b, a.abs() + b.abs()) {
        return Err(pole(
            "Eq. 14 ERR_õ(λ)",
            "lambda",
            l,
            "S(λ·o_f) is the pole of õ(S): the X = 0 model puts the object at infinity",
        ));
    }
    finite("ERR_õ", x * (l - 1.0).powi(2) / (a - b))
}

/// ERR_S̃(o) = o(S̃(o))/o − 1 in the closed form of Eq. 15:
/// (f_M·Δ − f_M·X·Δ̃(1/o − 1/o_f)) / (Δ̃(1 − o/o_f)(f_M − X) + Δ·f_M·o/o_f) − 1.
///
/// Pole where the denominator vanishes: S̃(o) is the pole of Eq. 7 (o(S̃) at infinity).
pub fn err_s_tilde(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    cam.validate()?;
    let o = object_distance("o_mm", o_mm, false)?;
    let o_f = cam.focus_distance_mm()?;
    let (f, x) = (cam.f_main_mm, cam.x_mm);
    let (delta, delta_t) = (cam.delta()?, cam.delta_x0()?);
    let r = o / o_f;
    let num = f * delta - f * x * delta_t * (1.0 / o - 1.0 / o_f);
    let a = delta_t * (1.0 - r) * (f - x);
    let b = delta * f * r;
    if is_pole(a + b, a.abs() + b.abs()) {
        return Err(pole(
            "Eq. 15 ERR_S̃(o)",
            "o_mm",
            o,
            "S̃(o) is the pole of o(S): the correct model puts the object at infinity",
        ));
    }
    finite("ERR_S̃", num / (a + b) - 1.0)
}

/// ERR_S̃(λ) = X(λ − 1)²/(λ·o_f(X/f_M − 1) − λ²X) (Eq. 16).
pub fn err_s_tilde_lambda(cam: &SpcParams, lambda: f64) -> Result<f64, ModelError> {
    let o_f = finite_focus("Eq. 16 ERR_S̃(λ)", cam)?;
    let l = lambda_arg(lambda)?;
    let (f, x) = (cam.f_main_mm, cam.x_mm);
    let a = l * o_f * (x / f - 1.0);
    let b = l * l * x;
    if is_pole(a - b, a.abs() + b.abs()) {
        return Err(pole(
            "Eq. 16 ERR_S̃(λ)",
            "lambda",
            l,
            "S̃(λ·o_f) is the pole of o(S): the correct model puts the object at infinity",
        ));
    }
    finite("ERR_S̃", x * (l - 1.0).powi(2) / (a - b))
}

/// λ of the pole of ERR_õ (Eq. 14), λ = 1 + o_f(d − X)/(X·d): beyond it the X = 0 distance model
/// assigns no real distance to the correct shift. `None` if it is not at λ > 0 (X ≤ 0 or X = 0) or
/// the camera is focused at infinity.
pub fn err_o_tilde_pole_lambda(cam: &SpcParams) -> Result<Option<f64>, ModelError> {
    cam.validate()?;
    let o_f = cam.focus_distance_mm()?;
    let (x, d) = (cam.x_mm, cam.d_mm);
    if !o_f.is_finite() || x == 0.0 {
        return Ok(None);
    }
    let l = 1.0 + o_f * (d - x) / (x * d);
    Ok((l.is_finite() && l > 0.0).then_some(l))
}

/// λ of the pole of ERR_S̃ (Eq. 16), λ = o_f(X/f_M − 1)/X: beyond it the X = 0 shift refocuses
/// the correct model past infinity. `None` if it is not at λ > 0 (0 ≤ X < f_M) or the camera is
/// focused at infinity.
pub fn err_s_tilde_pole_lambda(cam: &SpcParams) -> Result<Option<f64>, ModelError> {
    cam.validate()?;
    let o_f = cam.focus_distance_mm()?;
    let (f, x) = (cam.f_main_mm, cam.x_mm);
    if !o_f.is_finite() || x == 0.0 {
        return Ok(None);
    }
    let l = o_f * (x / f - 1.0) / x;
    Ok((l.is_finite() && l > 0.0).then_some(l))
}
