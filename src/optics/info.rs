//! One-call first-order report for a lens at a focus/zoom/f-number request (used by `lens info`).
use serde::Serialize;

use super::aperture::set_f_number;
use super::error::OpticsError;
use super::focus::{focus, zoom_to_efl, FocusSolution, FocusTarget, ZoomSolution};
use super::lens::Lens;
use super::paraxial::{Conjugate, FirstOrder};

/// What to report.
#[derive(Debug, Clone, Copy, Default)]
pub struct InfoRequest {
    /// Focus target (`None`: the tabulated infinity state, focus parameter 0).
    pub focus: Option<FocusTarget>,
    /// Zoom to this EFL (mm) first (zoom lenses only; solved on the zoom coordinate).
    pub zoom_efl_mm: Option<f64>,
    /// Or: use this zoom coordinate directly (mm on the tabulated axis, e.g. a tabulated position).
    pub zoom_coordinate_mm: Option<f64>,
    /// Set the stop for this f-number at infinity (at the requested zoom) before reporting.
    pub f_number: Option<f64>,
}

/// First-order report of one state.
#[derive(Debug, Clone, Serialize)]
pub struct LensInfo {
    /// Lens name.
    pub name: String,
    /// Provenance.
    pub source: String,
    /// Focus parameter of the reported state.
    pub focus_parameter: f64,
    /// Zoom coordinate (mm) of the reported state.
    pub zoom_mm: Option<f64>,
    /// Zoom solve, if requested.
    pub zoom: Option<ZoomSolution>,
    /// Focus solve, if requested.
    pub focus: Option<FocusSolution>,
    /// First-order data (serialised flat: `efl_mm`, `h_cam_mm`, … at the top level).
    #[serde(flatten)]
    pub first_order: FirstOrder,
}

/// Resolves the request on a copy of `lens` and returns the report.
pub fn lens_info(lens: &Lens, req: InfoRequest) -> Result<LensInfo, OpticsError> {
    let mut lens = lens.clone();
    let zoom = match req.zoom_efl_mm {
        Some(f) => Some(zoom_to_efl(&lens, f, 0.0)?),
        None => None,
    };
    let zoom_mm = zoom
        .map(|z| z.zoom_mm)
        .or(req.zoom_coordinate_mm)
        .or(lens.design_zoom_mm());
    if let Some(n) = req.f_number {
        set_f_number(&mut lens, n, 0.0, zoom_mm)?;
    }
    let (p, sol) = match req.focus {
        None => (0.0, None),
        Some(t) => {
            let s = focus(&lens, t, zoom_mm)?;
            (s.focus, Some(s))
        }
    };
    let st = lens.state(p, zoom_mm)?;
    let conj = match sol.as_ref().and_then(|s| s.object_z_mm) {
        Some(z) => Conjugate::ObjectZ(z),
        None => Conjugate::Infinity,
    };
    let first_order = FirstOrder::compute(&st, conj)?;
    Ok(LensInfo {
        name: lens.name.clone(),
        source: lens.source.clone(),
        focus_parameter: p,
        zoom_mm: st.zoom_mm,
        zoom,
        focus: sol,
        first_order,
    })
}
