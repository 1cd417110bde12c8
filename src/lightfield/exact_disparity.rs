//! Exact-ray disparity of a depth light field: the sub-aperture shift S_exact(o) of
//! [`crate::camera::truth`] beside the paper's Eq. 6.
//!
//! [`super::depth::disparity_field`] turns a depth o into S(o) by Eq. 6 (paraxial, with the exit
//! pupil). The shift the decoded views really show differs from it by the optics term
//! S_exact(o) − S(o) (aberrations of the main lens and the microlenses; on the demo camera
//! −0.016 px at 500 mm, +0.016 px at 700 mm, +0.067 px at 2 m — more than the HCI benchmark's
//! finest BadPix threshold of 0.01 px). Tracing the truth per sample would cost seconds per sample,
//! so [`ExactShiftTable`] traces it once per camera at a few depths and interpolates:
//!
//! - **Nodes**: `nodes` depths equally spaced in u = 1/o over the depth range of the data
//!   (u = 0 is infinity, included when the range reaches it). At each node the on-axis
//!   S_exact of [`crate::camera::truth::exact_shift_px`] (views per axis = the light field's, so
//!   the fit uses the decoder's views) and Eq. 6's S.
//! - **Interpolation**: S_exact(o) = S(o) + Δ(1/o), Δ = S_exact − S piecewise linear in u between
//!   the nodes (constant beyond the end nodes). Eq. 6 carries the 1/o shape exactly; the optics
//!   term Δ is nearly linear in u (on the demo camera its slope in u changes by < 2 % from 500 mm
//!   to 2 m), so a few nodes suffice.
//! - **Refinement and interpolation error**: the table traces the truth also at every interval's
//!   midpoint in u (the error of linear interpolation is largest near the midpoints); an interval
//!   whose midpoint misses by more than [`REFINE_TOL_PX`] is split at it, until every midpoint is
//!   within it or the table has [`MAX_NODES`] nodes. The largest remaining miss is reported as
//!   `interpolation_error_px` (the truth's own sampling noise, about 0.001–0.003 px, is part of
//!   it, so it does not fall far below that).
//!
//! The truth is on axis: the field dependence of S_exact (see `plenosim camera truth`'s field map)
//! is not in the table, so off-axis samples carry the on-axis optics term.
use std::str::FromStr;

use serde::Serialize;

use super::{LightField, LightFieldError};
use crate::camera::truth::{exact_shift_px, spc_params, TruthOptions};
use crate::camera::Camera;
use crate::model::{refocus::shift_px, SpcParams};

/// Default number of starting nodes of an [`ExactShiftTable`].
pub const DEFAULT_NODES: usize = 5;

/// An interval whose midpoint misses the interpolation by more than this gets split (px).
pub const REFINE_TOL_PX: f64 = 0.002;

/// Most nodes a table grows to by refinement.
pub const MAX_NODES: usize = 33;

/// Default pupil grid of the truth traced at each node (as `plenosim camera truth`).
pub const DEFAULT_TRUTH_RAYS: u32 = 100;

/// How depth becomes disparity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DisparityModel {
    /// The paper's Eq. 6 (paraxial, with the exit pupil).
    #[default]
    Model,
    /// The exact-ray shift of [`crate::camera::truth`], tabulated ([`ExactShiftTable`]).
    Exact,
}

impl FromStr for DisparityModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "model" => Ok(Self::Model),
            "exact" => Ok(Self::Exact),
            other => Err(format!("`{other}` is not one of model, exact")),
        }
    }
}

impl std::fmt::Display for DisparityModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Model => "model",
            Self::Exact => "exact",
        })
    }
}

/// One node of the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ShiftNode {
    /// Object distance from H_scene, mm (`None`: infinity).
    pub o_mm: Option<f64>,
    /// u = 1/o, 1/mm.
    pub u_per_mm: f64,
    /// S(o) by Eq. 6, px.
    pub s_model_px: f64,
    /// On-axis S_exact(o), px.
    pub s_exact_px: f64,
}

/// S_exact(o) tabulated at a few depths (see the module docs).
#[derive(Debug, Clone, Serialize)]
pub struct ExactShiftTable {
    /// Eq. 6's parameters of the camera.
    pub params: SpcParams,
    /// Nodes, ascending in u (from the farthest depth to the nearest).
    pub nodes: Vec<ShiftNode>,
    /// Largest |S_exact − interpolated| at the interval midpoints, px (0 with one node).
    pub interpolation_error_px: f64,
    /// Pupil grid of the truth.
    pub rays_across: u32,
    /// Views per axis of the truth's fit.
    pub views: usize,
}

fn truth_err(e: impl std::fmt::Display) -> LightFieldError {
    LightFieldError::param("camera truth", e.to_string())
}

impl ExactShiftTable {
    /// Traces the truth of `camera` at `nodes` depths spanning `o_range_mm` = (nearest, farthest)
    /// (mm from H_scene; the farthest may be +∞) and at the midpoints between them. `views`:
    /// views per axis of the light field the disparity is for.
    pub fn new(
        camera: &Camera,
        o_range_mm: (f64, f64),
        nodes: usize,
        rays_across: u32,
        views: usize,
    ) -> Result<Self, LightFieldError> {
        let (near, far) = o_range_mm;
        if !(near.is_finite() && near > 0.0 && far >= near) {
            return Err(LightFieldError::param(
                "depth range",
                format!("need 0 < nearest ≤ farthest, got {near} … {far} mm"),
            ));
        }
        if nodes < 2 {
            return Err(LightFieldError::param(
                "nodes",
                format!("need at least 2, got {nodes}"),
            ));
        }
        let params = spc_params(camera).map_err(truth_err)?;
        let opts = TruthOptions {
            rays_across,
            views: Some(views),
        };
        let at = |u: f64| -> Result<ShiftNode, LightFieldError> {
            let o = if u == 0.0 { f64::INFINITY } else { 1.0 / u };
            let object = (u != 0.0).then_some(o);
            let s_model_px = shift_px(&params, o).map_err(truth_err)?;
            let s_exact_px = exact_shift_px(camera, object, &opts).map_err(truth_err)?;
            Ok(ShiftNode {
                o_mm: object,
                u_per_mm: u,
                s_model_px,
                s_exact_px,
            })
        };
        let (u_lo, u_hi) = (1.0 / far, 1.0 / near);
        // one depth only (within 1 ppm, e.g. a plane decoded in f32): one node, exact there
        let n = if (u_hi - u_lo) <= 1e-6 * u_hi {
            1
        } else {
            nodes
        };
        let u_of = |k: f64| u_lo + (u_hi - u_lo) * k / (n.max(2) - 1) as f64;
        let mut table = Self {
            params,
            nodes: (0..n)
                .map(|k| at(if n == 1 { u_hi } else { u_of(k as f64) }))
                .collect::<Result<Vec<_>, _>>()?,
            interpolation_error_px: 0.0,
            rays_across,
            views,
        };
        if n == 1 {
            return Ok(table);
        }
        // Adaptive refinement: trace every interval's midpoint; an interval whose midpoint misses
        // the interpolation by more than REFINE_TOL_PX gets the midpoint as a new node, and its
        // two halves are checked again, until every midpoint is within the tolerance or the table
        // has MAX_NODES nodes. The reported error is the largest miss of the final intervals.
        let mut pending: Vec<(f64, f64)> = table
            .nodes
            .windows(2)
            .map(|w| (w[0].u_per_mm, w[1].u_per_mm))
            .collect();
        while let Some((a, b)) = pending.pop() {
            let mid = at(0.5 * (a + b))?;
            let err = (mid.s_exact_px - table.shift_at_u(mid.u_per_mm, mid.s_model_px)).abs();
            if err > REFINE_TOL_PX && table.nodes.len() < MAX_NODES {
                let k = table.nodes.partition_point(|q| q.u_per_mm < mid.u_per_mm);
                table.nodes.insert(k, mid);
                pending.push((a, mid.u_per_mm));
                pending.push((mid.u_per_mm, b));
            } else {
                table.interpolation_error_px = table.interpolation_error_px.max(err);
            }
        }
        Ok(table)
    }

    /// Δ(u) = S_exact − S interpolated, added to Eq. 6's `s_model_px` at the same u.
    fn shift_at_u(&self, u: f64, s_model_px: f64) -> f64 {
        let n = &self.nodes;
        let delta = |q: &ShiftNode| q.s_exact_px - q.s_model_px;
        let d = if u <= n[0].u_per_mm {
            delta(&n[0])
        } else if u >= n[n.len() - 1].u_per_mm {
            delta(&n[n.len() - 1])
        } else {
            let k = n.partition_point(|q| q.u_per_mm <= u) - 1;
            let (a, b) = (&n[k], &n[k + 1]);
            let t = (u - a.u_per_mm) / (b.u_per_mm - a.u_per_mm);
            delta(a) + t * (delta(b) - delta(a))
        };
        s_model_px + d
    }

    /// S_exact(o) interpolated (px); `o_mm` > 0 or +∞ (errors where Eq. 6 has none).
    pub fn shift_px(&self, o_mm: f64) -> Result<f64, LightFieldError> {
        let s = shift_px(&self.params, o_mm).map_err(truth_err)?;
        let u = if o_mm == f64::INFINITY {
            0.0
        } else {
            1.0 / o_mm
        };
        Ok(self.shift_at_u(u, s))
    }
}

/// The range (nearest, farthest) of the positive depths in `values` (mm; +∞ counts, NaN does
/// not); `None` when there is none.
pub fn depth_range_mm(values: &[f32]) -> Option<(f64, f64)> {
    let mut range: Option<(f64, f64)> = None;
    for &v in values {
        let o = f64::from(v);
        if o > 0.0 {
            range = Some(range.map_or((o, o), |(a, b)| (a.min(o), b.max(o))));
        }
    }
    // only infinity: no finite nearest depth to trace
    range.filter(|(a, _)| a.is_finite())
}

/// Per sample, S_exact(o) of `table` (px) for the depth o of `depth` (mm from H_scene); NaN
/// where the depth is NaN or outside Eq. 6's domain.
pub fn exact_disparity_field(
    depth: &LightField,
    table: &ExactShiftTable,
) -> Result<LightField, LightFieldError> {
    let mut out = depth.clone();
    for v in out.data_mut() {
        let o = f64::from(*v);
        *v = if o > 0.0 {
            table.shift_px(o).map_or(f32::NAN, |s| s as f32)
        } else {
            f32::NAN
        };
    }
    Ok(out)
}
