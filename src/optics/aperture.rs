//! Apertures: the stop radius from a requested f-number, and clear semi-diameters of the other
//! surfaces from paraxial marginal and chief rays, checked against the sag limits.
//!
//! Sizing rule: at every tabulated zoom position (infinity focus; closer focus states may vignette
//! more, as real lenses do), trace the paraxial marginal ray
//! (object at infinity, height = entrance-pupil radius) and the paraxial chief ray (through the
//! entrance-pupil centre, slope = field image height / EFL); a surface's semi-diameter is
//! `max(|y_marginal|, |y_chief| + (1 − 2v)|y_marginal|)·(1 + margin)`, the maximum over states, where
//! `v` is the allowed vignetting: the fraction of the full-field beam's meridional width that may be
//! clipped at that surface (v = 0: paraxially unvignetted field; v = 0.5: the full-field chief ray
//! still passes; the axial beam is never clipped except by the stop).
//! Checks: `sd < |R|` (or the conic's domain limit) and, for each gap at its thinnest state, no
//! interpenetration at the rim: `t + sag_{i+1}(r) − sag_i(r) > 0` at `r = min(sd_i, sd_{i+1})`.
use serde::{Deserialize, Serialize};

use super::error::OpticsError;
use super::lens::{Lens, LensState, SurfaceKind};
use super::paraxial::{surface_power, Conjugate, FirstOrder};

/// Half-diagonal of the paper's 23.22 mm × 23.22 mm sensor (mm): the default field.
pub const DEFAULT_FIELD_HALF_DIAGONAL_MM: f64 = 23.22 * std::f64::consts::FRAC_1_SQRT_2;

/// How to size the apertures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApertureSpec {
    /// f-number at infinity at the design state (entrance pupil radius = EFL / (2N)).
    pub f_number: f64,
    /// Image height of the chief ray that must pass unvignetted (mm).
    pub field_image_height_mm: f64,
    /// Relative margin added to every non-stop semi-diameter (0.05 = 5 %).
    pub margin: f64,
    /// Allowed vignetting v of the full-field beam at each surface, 0 ≤ v ≤ 0.5 (see module docs).
    pub vignetting: f64,
}

impl ApertureSpec {
    /// Nominal f-number of the lens, default field and a 5 % margin.
    pub fn nominal(lens: &Lens) -> Self {
        Self {
            f_number: lens.f_number,
            field_image_height_mm: DEFAULT_FIELD_HALF_DIAGONAL_MM,
            margin: 0.05,
            vignetting: 0.0,
        }
    }
}

fn arg(name: &str, reason: String) -> OpticsError {
    OpticsError::Argument {
        name: name.into(),
        reason,
    }
}

/// Sets the stop radius so that the f-number at infinity of the state (`focus`, `zoom_mm`) is
/// `f_number` (entrance pupil radius = EFL/(2N)). Other semi-diameters are unchanged.
pub fn set_f_number(
    lens: &mut Lens,
    f_number: f64,
    focus: f64,
    zoom_mm: Option<f64>,
) -> Result<(), OpticsError> {
    if !(f_number.is_finite() && f_number > 0.0) {
        return Err(arg(
            "f_number",
            format!("must be a positive number, got {f_number}"),
        ));
    }
    let k = lens.stop_index()?;
    // First order is linear in the stop radius: evaluate at radius 1.
    let mut probe = lens.clone();
    probe.surfaces[k].semi_diameter_mm = 1.0;
    let fo = FirstOrder::compute(&probe.state(focus, zoom_mm)?, Conjugate::Infinity)?;
    let target_ep = fo.efl_mm.abs() / (2.0 * f_number);
    lens.surfaces[k].semi_diameter_mm = target_ep / fo.entrance_pupil_radius_mm;
    Ok(())
}

/// Every tabulated (focus, zoom) state of a lens.
pub fn tabulated_states(lens: &Lens) -> Result<Vec<LensState>, OpticsError> {
    let zooms: Vec<Option<f64>> = if lens.is_zoom() {
        lens.zoom_positions_mm.iter().map(|&z| Some(z)).collect()
    } else {
        vec![None]
    };
    let focuses: Vec<f64> = if lens.focus_positions.is_empty() {
        vec![0.0]
    } else {
        lens.focus_positions.clone()
    };
    let mut out = Vec::new();
    for z in &zooms {
        for &f in &focuses {
            out.push(lens.state(f, *z)?);
        }
    }
    Ok(out)
}

/// Sizes the stop (at the design state) and the semi-diameters of the surfaces whose entry in
/// `fixed` is false (all when `fixed` is empty), then checks sag limits. See the module docs.
pub fn size_apertures(
    lens: &mut Lens,
    spec: ApertureSpec,
    fixed: &[bool],
) -> Result<(), OpticsError> {
    if !(spec.field_image_height_mm.is_finite() && spec.field_image_height_mm >= 0.0) {
        return Err(arg(
            "field_image_height_mm",
            format!("must be ≥ 0, got {}", spec.field_image_height_mm),
        ));
    }
    if !(0.0..=0.5).contains(&spec.vignetting) {
        return Err(arg(
            "vignetting",
            format!("must be in [0, 0.5], got {}", spec.vignetting),
        ));
    }
    if !(spec.margin.is_finite() && spec.margin >= 0.0) {
        return Err(arg("margin", format!("must be ≥ 0, got {}", spec.margin)));
    }
    let k = lens.stop_index()?;
    let is_fixed = |i: usize| fixed.get(i).copied().unwrap_or(false);
    if !is_fixed(k) {
        set_f_number(lens, spec.f_number, 0.0, None)?;
    }
    let n = lens.surfaces.len();
    let mut need = vec![0.0f64; n];
    let zooms: Vec<Option<f64>> = if lens.is_zoom() {
        lens.zoom_positions_mm.iter().map(|&z| Some(z)).collect()
    } else {
        vec![None]
    };
    for z in zooms {
        let st = lens.state(0.0, z)?;
        let fo = FirstOrder::compute(&st, Conjugate::Infinity)?;
        let u_chief = spec.field_image_height_mm / fo.efl_mm.abs();
        let (mut ym, mut num) = (fo.entrance_pupil_radius_mm, 0.0);
        let (mut yc, mut nuc) = (-fo.entrance_pupil_z_mm * u_chief, u_chief);
        for (i, s) in st.surfaces.iter().enumerate() {
            let v = spec.vignetting;
            need[i] = need[i].max(ym.abs().max(yc.abs() + (1.0 - 2.0 * v) * ym.abs()));
            let phi = surface_power(&st, i);
            num -= ym * phi;
            nuc -= yc * phi;
            if i + 1 < n {
                ym += s.thickness_mm / s.n_after * num;
                yc += s.thickness_mm / s.n_after * nuc;
            }
        }
    }
    for (i, s) in lens.surfaces.iter_mut().enumerate() {
        if s.kind != SurfaceKind::Stop && !is_fixed(i) {
            s.semi_diameter_mm = need[i] * (1.0 + spec.margin);
        }
    }
    check_sag_limits(lens)
}

/// Checks `sd < |R|` (domain of the sag) and rim interpenetration at the thinnest tabulated state.
pub fn check_sag_limits(lens: &Lens) -> Result<(), OpticsError> {
    let geo = |label: &str, reason: String| OpticsError::Geometry {
        lens: lens.name.clone(),
        label: label.to_string(),
        reason,
    };
    for s in &lens.surfaces {
        let lim = s.profile.max_radius_mm();
        if !(s.semi_diameter_mm.is_finite() && s.semi_diameter_mm > 0.0) {
            return Err(geo(
                &s.label,
                format!("semi-diameter {} mm is not positive", s.semi_diameter_mm),
            ));
        }
        if s.semi_diameter_mm >= lim {
            return Err(geo(
                &s.label,
                format!(
                    "semi-diameter {:.4} mm reaches the sag limit {:.4} mm (|R| or conic domain)",
                    s.semi_diameter_mm, lim
                ),
            ));
        }
    }
    let states = tabulated_states(lens)?;
    for i in 0..lens.surfaces.len().saturating_sub(1) {
        let t_min = states
            .iter()
            .map(|st| st.surfaces[i].thickness_mm)
            .fold(f64::INFINITY, f64::min);
        let (a, b) = (&lens.surfaces[i], &lens.surfaces[i + 1]);
        let r = a.semi_diameter_mm.min(b.semi_diameter_mm);
        let (Some(sa), Some(sb)) = (a.profile.sag(r), b.profile.sag(r)) else {
            return Err(geo(
                &a.label,
                format!("sag undefined at the rim radius {r:.4} mm"),
            ));
        };
        let edge = t_min + sb - sa;
        if edge <= 0.0 {
            return Err(geo(
                &a.label,
                format!(
                    "surfaces {:?} and {:?} interpenetrate at the rim (r = {r:.4} mm, edge gap {edge:.4} mm at the thinnest state)",
                    a.label, b.label
                ),
            ));
        }
    }
    Ok(())
}
