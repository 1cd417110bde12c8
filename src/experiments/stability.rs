//! Where the paper's models stop being trustworthy, per setup (the stability map of the report and
//! the README). Model-only numbers, from the setup's paraxial parameters:
//!
//! - **Far range**: the distance beyond which a shift error of 0.01 px (the measured accuracy of the
//!   shift search at paper scale) moves the distance by more than 1 % / 5 % (|do/dS|·0.01/o, Eq. 7).
//! - **Near range** (λ → 0): the λ = o/o_f below which the X = 0 models are off by more than 10 %
//!   (|ERR_õ| > 0.1, Eq. 13), and the closest real object, o = f_M (α has its pole there, Eq. 3).
//! - **Poles** of ERR_õ (Eq. 14) and ERR_S̃ (Eq. 16) in λ, and the shift of infinity S(∞) (Eq. 7's pole).
//! - **Diffraction**: the microlens f-number N* = s_px/(1.22 λ) at which the Airy radius 1.22 λ N
//!   reaches one pixel (λ = 550 nm, [`super::diffraction::WAVELENGTH_NM`]), and whether the
//!   setup's microlens (N = f_m/d_ML) is beyond it: then geometric ray tracing is sharper than the
//!   real camera at the pixel.
//!
//! Against the exact-ray truth ([`crate::camera::truth`]), for the setups whose error budget was
//! computed ([`with_truth`], from [`super::budget`]): the largest |S_exact − S(o)| over the measured
//! distances (how far the paraxial Eq. 6 is from the truth at all) and the largest
//! |o(S) − o_exact(S)| / o_exact over the preset shifts (what that does to the distance, Eq. 7).
//! The model-only columns stay beside them.
use serde::Serialize;

use super::report::{fmt_opt, fmt_sig, Table};
use super::ExperimentError;
use crate::model::{errors, refocus, ModelError, SpcParams};

/// Shift error used for the far-range limits (px).
pub const SHIFT_ERROR_PX: f64 = 0.01;

/// One setup's limits.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityRow {
    /// Setup name.
    pub name: String,
    /// Focus distance o_f (mm; `inf` at infinity focus).
    pub o_f_mm: f64,
    /// X/f_M.
    pub x_over_f: f64,
    /// Distance beyond which 0.01 px of shift error is > 1 % of o (mm); `None`: not within 100 m.
    pub far_1pct_mm: Option<f64>,
    /// Same for 5 %.
    pub far_5pct_mm: Option<f64>,
    /// λ below which |ERR_õ| > 0.1 (finite focus); `None`: not reached above λ = 0.01 or X = 0.
    pub near_err_o_tilde_10pct_lambda: Option<f64>,
    /// Pole of ERR_õ in λ (Eq. 14).
    pub err_o_tilde_pole_lambda: Option<f64>,
    /// Pole of ERR_S̃ in λ (Eq. 16).
    pub err_s_tilde_pole_lambda: Option<f64>,
    /// S(∞), px: shifts beyond it refocus past infinity (no real distance).
    pub shift_at_infinity_px: f64,
    /// Microlens f-number f_m/d_ML.
    pub microlens_f_number: f64,
    /// N* = s_px/(1.22 λ) at 550 nm: the Airy radius exceeds one pixel beyond it.
    pub airy_pixel_f_number: f64,
    /// Largest |S_exact − S(o)| over the measured distances (px); `None`: no budget for the setup.
    pub exact_max_shift_error_px: Option<f64>,
    /// Largest |o(S) − o_exact(S)| / o_exact over the preset shifts; `None`: no budget.
    pub exact_max_rel_distance_error: Option<f64>,
}

/// Fills `row`'s exact-ray columns from the setup's error budget (its S_exact at the measured
/// distances and o_exact at the preset shifts).
pub fn with_truth(row: &mut StabilityRow, budget: &super::budget::SetupBudget) {
    let max = |v: Vec<f64>| v.into_iter().reduce(f64::max);
    row.exact_max_shift_error_px = max(budget
        .shifts
        .iter()
        .map(|p| (p.s_exact_px - p.s_model_px).abs())
        .collect());
    row.exact_max_rel_distance_error = max(budget
        .distances
        .iter()
        .map(|p| ((p.o_model_mm - p.o_exact_mm) / p.o_exact_mm).abs())
        .collect());
}

fn relative_distance_error(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    let s = refocus::shift_px(cam, o_mm)?;
    Ok(refocus::distance_per_shift_mm_per_px(cam, s)?.abs() * SHIFT_ERROR_PX / o_mm)
}

/// Limits of one camera. Scans o from 1.05 f_M to 100 m and λ from 1 down to 0.01 (geometric).
pub fn limits(name: &str, cam: &SpcParams) -> Result<StabilityRow, ModelError> {
    let o_f = cam.focus_distance_mm()?;
    let f = cam.f_main_mm;
    let scan_o: Vec<f64> = (0..=400)
        .map(|k| 1.05 * f * (100_000.0 / (1.05 * f)).powf(f64::from(k) / 400.0))
        .collect();
    let first_above = |limit: f64| -> Option<f64> {
        scan_o
            .iter()
            .copied()
            .find(|&o| relative_distance_error(cam, o).is_ok_and(|e| e > limit))
    };
    let near = if o_f.is_finite() && cam.x_mm != 0.0 {
        (0..=200)
            .map(|k| 0.01f64.powf(f64::from(k) / 200.0))
            .find(|&l| errors::err_o_tilde_lambda(cam, l).map_or(true, |e| e.abs() > 0.1))
    } else {
        None
    };
    Ok(StabilityRow {
        name: name.to_string(),
        o_f_mm: o_f,
        x_over_f: cam.x_mm / f,
        far_1pct_mm: first_above(0.01),
        far_5pct_mm: first_above(0.05),
        near_err_o_tilde_10pct_lambda: near,
        err_o_tilde_pole_lambda: errors::err_o_tilde_pole_lambda(cam)?,
        err_s_tilde_pole_lambda: errors::err_s_tilde_pole_lambda(cam)?,
        shift_at_infinity_px: refocus::shift_at_infinity_px(cam)?,
        microlens_f_number: super::diffraction::microlens_f_number(cam),
        airy_pixel_f_number: super::diffraction::airy_limit_f_number(
            cam.s_px_mm,
            super::diffraction::WAVELENGTH_NM,
        ),
        exact_max_shift_error_px: None,
        exact_max_rel_distance_error: None,
    })
}

/// The table of [`limits`] over setups (CSV + Markdown via [`Table`]).
pub fn table(rows: &[StabilityRow]) -> Result<Table, ExperimentError> {
    let mut t = Table::new(
        "stability",
        &[
            "setup",
            "o_f (mm)",
            "X/f_M",
            "0.01 px → >1 % in o beyond (mm)",
            "→ >5 % beyond (mm)",
            "|ERR_õ| > 0.1 below λ",
            "ERR_õ pole λ",
            "ERR_S̃ pole λ",
            "S(∞) (px)",
            "max |S_exact − S| (px)",
            "max |o(S) − o_exact|/o_exact (%)",
            "microlens N (Airy > 1 px beyond N*)",
        ],
    );
    for r in rows {
        t.push(vec![
            r.name.clone(),
            fmt_sig(r.o_f_mm, 4),
            fmt_sig(r.x_over_f, 3),
            fmt_opt(r.far_1pct_mm, 3),
            fmt_opt(r.far_5pct_mm, 3),
            fmt_opt(r.near_err_o_tilde_10pct_lambda, 3),
            fmt_opt(r.err_o_tilde_pole_lambda, 4),
            fmt_opt(r.err_s_tilde_pole_lambda, 4),
            fmt_sig(r.shift_at_infinity_px, 4),
            fmt_opt(r.exact_max_shift_error_px, 2),
            fmt_opt(r.exact_max_rel_distance_error.map(|e| 100.0 * e), 2),
            format!(
                "{:.2} ({} N* = {:.1})",
                r.microlens_f_number,
                if r.microlens_f_number > r.airy_pixel_f_number {
                    "beyond"
                } else {
                    "below"
                },
                r.airy_pixel_f_number
            ),
        ])?;
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sironar-like camera at 500 mm: the far limit solves |do/dS|·0.01 = 0.01·o by bisection on
    /// the closed form do/dS = −f²Δ(d − X)/(S(f − X) − Δ(f − d))² — independent of the scan.
    #[test]
    fn far_limit_matches_bisection_on_the_closed_form() {
        let cam = SpcParams::focused_at(100.0, 0.0, 500.0, 1.29, 0.178158, 0.018).unwrap();
        let row = limits("s", &cam).unwrap();
        let (f, x, d) = (cam.f_main_mm, cam.x_mm, cam.d_mm);
        let delta = cam.delta().unwrap();
        let g = |o: f64| {
            let s = refocus::shift_px(&cam, o).unwrap();
            let den = s * (f - x) - delta * (f - d);
            (f * f * delta * (d - x) / (den * den)).abs() * SHIFT_ERROR_PX / o - 0.01
        };
        let (mut a, mut b) = (600.0, 100_000.0);
        assert!(g(a) < 0.0 && g(b) > 0.0);
        for _ in 0..100 {
            let m = 0.5 * (a + b);
            if g(m) > 0.0 {
                b = m
            } else {
                a = m
            }
        }
        let far = row.far_1pct_mm.unwrap();
        // The scan steps by 1.8 % in o.
        assert!((far / a - 1.0).abs() < 0.02, "scan {far} vs bisection {a}");
        assert!(
            row.near_err_o_tilde_10pct_lambda.is_none(),
            "X = 0: no error"
        );
    }
}
