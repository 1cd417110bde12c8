//! Pertuz et al.'s metric refocusing model (paper Sec. 4.3, Eqs. 26–28), its correction for light
//! fields decoded as in Dansereau et al. (Eqs. 30–32), the a1 ratio of Eq. 33, and the fit of
//! Experiment V (grid search containing both directly calculated parameter sets, then Nelder–Mead).
//!
//! The model is o(ρ) = o_f·(1 − a0·ρ)/(1 − a1·ρ) (Eq. 26). In Pertuz et al.'s convention ρ is
//! positive when refocusing beyond o_f, the opposite of this crate's shift S, so the corrected model
//! is evaluated at ρ = −S (Eq. 32): o(S) = o_f·(1 + a0·S)/(1 + a1·S).
//!
//! Neither model covers o_f = ∞; as in the paper (Sec. 5.3 V) a camera focused at infinity is
//! replaced by one focused at [`INFINITE_FOCUS_APPROX_MM`] (10⁶ m), see [`model_camera`].

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};

use super::error::{finite, is_pole, ModelError};
use super::params::SpcParams;
use super::thin_lens;

/// The finite focus distance (mm) that stands in for o_f = ∞ in Pertuz-type models: 10⁶ m.
pub const INFINITE_FOCUS_APPROX_MM: f64 = 1e9;

/// A model o(ρ) = o_f·(1 − a0·ρ)/(1 − a1·ρ) (Eq. 26 / Eq. 32).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PertuzModel {
    /// o_f: focus distance from H_scene (mm), finite.
    pub o_f_mm: f64,
    /// a0 (dimensionless, per pixel of shift).
    pub a0: f64,
    /// a1 (dimensionless, per pixel of shift).
    pub a1: f64,
}

impl PertuzModel {
    /// o(ρ) = o_f·(1 − a0·ρ)/(1 − a1·ρ) (Eq. 26), mm. Pole at ρ = 1/a1.
    pub fn distance_mm(&self, rho: f64) -> Result<f64, ModelError> {
        finite("rho", rho)?;
        finite("o_f_mm", self.o_f_mm)?;
        finite("a0", self.a0)?;
        finite("a1", self.a1)?;
        let den = 1.0 - self.a1 * rho;
        if is_pole(den, 1.0 + (self.a1 * rho).abs()) {
            return Err(ModelError::Pole {
                equation: "Eq. 26 o(ρ)",
                name: "rho",
                value: rho,
                reason: "ρ = 1/a1: the model distance is infinite",
            });
        }
        finite("o", self.o_f_mm * (1.0 - self.a0 * rho) / den)
    }

    /// The model at ρ = −S for a shift `s_px` in this crate's convention (Eq. 32), mm.
    pub fn distance_from_shift_mm(&self, s_px: f64) -> Result<f64, ModelError> {
        self.distance_mm(-s_px)
    }
}

fn checked(m: PertuzModel) -> Result<PertuzModel, ModelError> {
    finite("o_f_mm", m.o_f_mm)?;
    finite("a0", m.a0)?;
    finite("a1", m.a1)?;
    Ok(m)
}

/// The camera and focus distance the Pertuz-type models are evaluated with: `cam` and its o_f if
/// finite; for a camera focused at infinity, a copy with d = f_M·o_f/(o_f − f_M) for
/// o_f = [`INFINITE_FOCUS_APPROX_MM`] (d = f_M + ε, paper Eq. 33).
pub fn model_camera(cam: &SpcParams) -> Result<(SpcParams, f64), ModelError> {
    let o_f = cam.focus_distance_mm()?;
    if o_f.is_finite() {
        return Ok((*cam, o_f));
    }
    let o_f = INFINITE_FOCUS_APPROX_MM;
    let d_mm = thin_lens::image_distance_mm(cam.f_main_mm, o_f)?;
    let c = SpcParams { d_mm, ..*cam };
    c.validate()?;
    Ok((c, o_f))
}

/// Pertuz et al.'s shift parameter ρ = s_px·(F − F')/(f_m·d_ML) (Eq. 28) for an object at `o_mm`,
/// with their F = d and F' = i(o) (X = 0, microlens grid = MIC grid; Eq. 29's last lines).
/// Pole at o = f_M.
pub fn rho(cam: &SpcParams, o_mm: f64) -> Result<f64, ModelError> {
    cam.validate()?;
    let i_mm = thin_lens::image_distance_mm(cam.f_main_mm, o_mm)?;
    finite(
        "rho",
        cam.s_px_mm * (cam.d_mm - i_mm) / (cam.f_m_mm * cam.d_ml_mm),
    )
}

/// Pertuz et al.'s parameters (Eq. 27): a0 = f_m·d_ML/(s_px·d), a1 = o_f·a0/f_M, with the camera of
/// [`model_camera`].
pub fn pertuz_params(cam: &SpcParams) -> Result<PertuzModel, ModelError> {
    let (c, o_f) = model_camera(cam)?;
    let a0 = c.f_m_mm * c.d_ml_mm / (c.s_px_mm * c.d_mm);
    checked(PertuzModel {
        o_f_mm: o_f,
        a0,
        a1: o_f * a0 / c.f_main_mm,
    })
}

/// The corrected parameters with the exit pupil (Eq. 32): a0 = −X/(Δ·d),
/// a1 = (f_M − X)/(Δ·(d − f_M)), with the camera of [`model_camera`]. Evaluate with
/// [`PertuzModel::distance_from_shift_mm`]; it then equals Eq. 7 exactly (for finite o_f).
pub fn corrected_params(cam: &SpcParams) -> Result<PertuzModel, ModelError> {
    let (c, o_f) = model_camera(cam)?;
    let delta = c.delta()?;
    checked(PertuzModel {
        o_f_mm: o_f,
        // `+ 0.0` turns −0 (X = 0) into +0 for display.
        a0: -c.x_mm / (delta * c.d_mm) + 0.0,
        a1: (c.f_main_mm - c.x_mm) / (delta * (c.d_mm - c.f_main_mm)),
    })
}

/// The corrected model without the exit pupil (Eq. 30): a0 = 0 and the single parameter
/// a1 = o_f·f_m·d_ML/(d²·s_px). (The printed Eq. 30 shows f_M in this parameter; its derivation
/// from Eq. 10, f_M/(Δ̃(d − f_M)), and the paper's following sentence give f_m.)
pub fn corrected_params_x0(cam: &SpcParams) -> Result<PertuzModel, ModelError> {
    let (c, o_f) = model_camera(cam)?;
    checked(PertuzModel {
        o_f_mm: o_f,
        a0: 0.0,
        a1: o_f * c.f_m_mm * c.d_ml_mm / (c.d_mm * c.d_mm * c.s_px_mm),
    })
}

/// a1(Pertuz)/a1(Eq. 32) = (d − X)/(f_M − X) (Eq. 33), with the camera of [`model_camera`];
/// → 1 as o_f → ∞ (d = f_M + ε gives 1 + ε/(f_M − X)). Pole at X = f_M.
pub fn a1_ratio_pertuz_over_corrected(cam: &SpcParams) -> Result<f64, ModelError> {
    let (c, _) = model_camera(cam)?;
    let den = c.f_main_mm - c.x_mm;
    if is_pole(den, c.f_main_mm) {
        return Err(ModelError::Pole {
            equation: "Eq. 33",
            name: "x_mm",
            value: c.x_mm,
            reason: "X = f_M: the corrected a1 vanishes",
        });
    }
    finite("a1 ratio", (c.d_mm - c.x_mm) / den)
}

/// One measurement of Experiment II used in the fit: a shift and the distance it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShiftDistance {
    /// Sub-aperture shift S (pixels, this crate's sign).
    pub s_px: f64,
    /// Object distance o from H_scene (mm).
    pub o_mm: f64,
}

/// RMSE in mm of `model` (evaluated at ρ = −S) over `data`. An error if `data` is empty or the
/// model has a pole at one of the shifts.
pub fn rmse_mm(model: &PertuzModel, data: &[ShiftDistance]) -> Result<f64, ModelError> {
    if data.is_empty() {
        return Err(ModelError::Fit {
            reason: "no data points".into(),
        });
    }
    let mut sum = 0.0;
    for p in data {
        finite("o_mm", p.o_mm)?;
        let e = model.distance_from_shift_mm(p.s_px)? - p.o_mm;
        sum += e * e;
    }
    finite("rmse", (sum / data.len() as f64).sqrt())
}

/// Options of [`fit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitOptions {
    /// Grid points per parameter (the anchors are added exactly on top).
    pub grid_n: usize,
    /// Grid padding beyond the anchors' range, as a multiple of max(range, 0.25·|largest anchor|).
    pub grid_pad: f64,
    /// Nelder–Mead iteration cap.
    pub max_iters: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            grid_n: 41,
            grid_pad: 1.0,
            max_iters: 2000,
        }
    }
}

/// Result of [`fit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FitResult {
    /// The fitted model.
    pub model: PertuzModel,
    /// Its RMSE over the data, mm.
    pub rmse_mm: f64,
    /// The best grid point (start of the local optimisation).
    pub grid_best: PertuzModel,
    /// RMSE at the best grid point, mm.
    pub grid_rmse_mm: f64,
    /// Nelder–Mead iterations used.
    pub iterations: u64,
}

struct RmseCost<'a> {
    data: &'a [ShiftDistance],
    o_f_mm: f64,
}

impl CostFunction for RmseCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        let m = PertuzModel {
            o_f_mm: self.o_f_mm,
            a0: p[0],
            a1: p[1],
        };
        // A pole inside the data is an infinitely bad fit, not a failure of the search.
        Ok(rmse_mm(&m, self.data).unwrap_or(f64::MAX))
    }
}

fn grid_axis(values: &[f64], n: usize, pad: f64) -> Vec<f64> {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let big = lo.abs().max(hi.abs());
    let w = pad * (hi - lo).max(0.25 * big).max(1e-9);
    let (a, b) = (lo - w, hi + w);
    let mut axis: Vec<f64> = (0..n.max(2))
        .map(|k| a + (b - a) * k as f64 / (n.max(2) - 1) as f64)
        .collect();
    axis.extend_from_slice(values);
    axis.sort_by(f64::total_cmp);
    axis.dedup();
    axis
}

/// Fits (a0, a1) of the model o(S) = o_f·(1 + a0·S)/(1 + a1·S) to `data` by RMSE (Experiment V):
/// a grid search over a rectangle that contains every `anchors` set exactly (e.g. Pertuz et al.'s
/// and Eq. 32's direct parameters), then Nelder–Mead (argmin) from the best grid point. `o_f_mm` is
/// held fixed. The better of grid point and local optimum is returned.
pub fn fit(
    data: &[ShiftDistance],
    o_f_mm: f64,
    anchors: &[PertuzModel],
    opts: &FitOptions,
) -> Result<FitResult, ModelError> {
    finite("o_f_mm", o_f_mm)?;
    if data.len() < 2 {
        return Err(ModelError::Fit {
            reason: format!("need at least 2 data points, got {}", data.len()),
        });
    }
    if anchors.is_empty() {
        return Err(ModelError::Fit {
            reason: "need at least one anchor parameter set for the grid".into(),
        });
    }
    let a0s: Vec<f64> = anchors.iter().map(|m| m.a0).collect();
    let a1s: Vec<f64> = anchors.iter().map(|m| m.a1).collect();
    for &v in a0s.iter().chain(&a1s) {
        finite("anchor parameter", v)?;
    }
    let ax0 = grid_axis(&a0s, opts.grid_n, opts.grid_pad);
    let ax1 = grid_axis(&a1s, opts.grid_n, opts.grid_pad);
    let mut best: Option<(f64, usize, usize)> = None;
    for (i, &a0) in ax0.iter().enumerate() {
        for (j, &a1) in ax1.iter().enumerate() {
            let m = PertuzModel { o_f_mm, a0, a1 };
            if let Ok(r) = rmse_mm(&m, data) {
                if best.is_none_or(|(b, _, _)| r < b) {
                    best = Some((r, i, j));
                }
            }
        }
    }
    let (grid_rmse, bi, bj) = best.ok_or_else(|| ModelError::Fit {
        reason: "every grid point has a pole inside the data".into(),
    })?;
    let grid_best = PertuzModel {
        o_f_mm,
        a0: ax0[bi],
        a1: ax1[bj],
    };
    let step = |ax: &[f64], k: usize| {
        let nb = if k + 1 < ax.len() {
            ax[k + 1] - ax[k]
        } else {
            ax[k] - ax[k - 1]
        };
        nb.abs().max(1e-12 * ax[k].abs().max(1.0))
    };
    let (h0, h1) = (step(&ax0, bi), step(&ax1, bj));
    let p0 = vec![grid_best.a0, grid_best.a1];
    let simplex = vec![p0.clone(), vec![p0[0] + h0, p0[1]], vec![p0[0], p0[1] + h1]];
    let cost = RmseCost { data, o_f_mm };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(grid_rmse.max(1e-300) * 1e-12)
        .map_err(|e| ModelError::Fit {
            reason: e.to_string(),
        })?;
    let res = Executor::new(cost, solver)
        .configure(|s| s.max_iters(opts.max_iters))
        .run()
        .map_err(|e| ModelError::Fit {
            reason: format!("Nelder–Mead: {e}"),
        })?;
    let state = res.state();
    let iterations = state.get_iter();
    let (model, rmse) = match state.get_best_param() {
        Some(p) => {
            let m = PertuzModel {
                o_f_mm,
                a0: p[0],
                a1: p[1],
            };
            match rmse_mm(&m, data) {
                Ok(r) if r <= grid_rmse => (m, r),
                _ => (grid_best, grid_rmse),
            }
        }
        None => (grid_best, grid_rmse),
    };
    Ok(FitResult {
        model,
        rmse_mm: rmse,
        grid_best,
        grid_rmse_mm: grid_rmse,
        iterations,
    })
}
