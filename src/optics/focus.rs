//! Focusing and zooming by the lens's own moving groups (the variable gaps).
//!
//! **Focus** is a 1-D root find on the focus parameter `p` (0 = tabulated infinity state, 1 = the
//! closest tabulated state; gaps piecewise-linear in `p` between tabulated states, extrapolated
//! linearly from the end segments outside [0, 1]). The residual is the paraxial height, at the image
//! plane, of a ray from the axial object point (unit reduced angle; for infinity, a unit-height
//! parallel ray): zero exactly when the paraxial image lies on the image plane. The object distance
//! is measured from H_scene of the *same* state (paper Eq. 1), or from the image plane. Bracketing on
//! the tabulated knots and a 1/32 grid over p ∈ [−4, 16] (the sign change nearest to [0, 1]; probes
//! where a gap would turn negative are skipped), then bisection with secant steps
//! (Illinois) to |Δp| ≤ 1e-14. Infinity is solved the same way (exactly parallel input ray).
//! Optional refinement: minimum RMS spot of an exact on-axis bundle ([`refine_focus_rms`]).
//!
//! **Zoom** to a focal length: the zoom coordinate (tabulated positions in mm) is found by bisection
//! so that the paraxial EFL equals the request, with gaps piecewise-linear in the zoom coordinate;
//! the EFL reached is reported.
use glam::DVec3;
use serde::Serialize;

use super::error::OpticsError;
use super::lens::{Lens, LensState};
use super::paraxial::{range_matrix, Conjugate, FirstOrder};
use super::trace::{trace, Direction, Ray};

/// Where to focus.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum FocusTarget {
    /// Object at infinity.
    Infinity,
    /// Object at this distance (mm) in front of H_scene (paper Eq. 1).
    FromHScene(f64),
    /// Object at this distance (mm) in front of the image plane (photographers' convention).
    FromImagePlane(f64),
}

/// Result of a focus solve.
#[derive(Debug, Clone, Serialize)]
pub struct FocusSolution {
    /// Focus parameter found.
    pub focus: f64,
    /// True when the parameter lies outside the tabulated states (linear extrapolation).
    pub extrapolated: bool,
    /// Object point, lens-frame z (mm); `None` at infinity.
    pub object_z_mm: Option<f64>,
    /// Paraxial image − image plane (mm) at the solution.
    pub image_error_mm: f64,
}

fn focus_err(lens: &Lens, reason: String) -> OpticsError {
    OpticsError::Focus {
        lens: lens.name.clone(),
        reason,
    }
}

/// Object z of a target in a given state (None for infinity).
pub fn object_z(state: &LensState, target: FocusTarget) -> Result<Option<f64>, OpticsError> {
    Ok(match target {
        FocusTarget::Infinity => None,
        FocusTarget::FromHScene(o) => {
            Some(FirstOrder::compute(state, Conjugate::Infinity)?.h_scene_z_mm - o)
        }
        FocusTarget::FromImagePlane(o) => Some(state.image_plane_z_mm() - o),
    })
}

/// Paraxial ray height at the image plane (see module docs).
fn residual(state: &LensState, target: FocusTarget) -> Result<f64, OpticsError> {
    let m = range_matrix(state, 0..state.len());
    let (y1, nu1) = match object_z(state, target)? {
        None => (1.0, 0.0),
        Some(zo) => (-zo, 1.0),
    };
    let (yk, nuk) = m.apply(y1, nu1);
    let last = state.surfaces.last().expect("non-empty");
    Ok(yk + last.thickness_mm / last.n_after * nuk)
}

/// Solves the focus parameter for `target` at zoom coordinate `zoom_mm`.
pub fn focus(
    lens: &Lens,
    target: FocusTarget,
    zoom_mm: Option<f64>,
) -> Result<FocusSolution, OpticsError> {
    match target {
        FocusTarget::FromHScene(o) | FocusTarget::FromImagePlane(o)
            if !(o.is_finite() && o > 0.0) =>
        {
            return Err(OpticsError::Argument {
                name: "object_distance_mm".into(),
                reason: format!("must be a positive finite distance, got {o}"),
            })
        }
        _ => {}
    }
    let f = |p: f64| -> Result<f64, OpticsError> { residual(&lens.state(p, zoom_mm)?, target) };
    // probes: the tabulated states plus a grid of step 1/32 over [-4, 16] (states with a negative
    // gap are skipped)
    let mut knots: Vec<f64> = lens.focus_positions.clone();
    knots.extend((0..=640).map(|k| -4.0 + k as f64 / 32.0));
    knots.sort_by(|a, b| a.total_cmp(b));
    knots.dedup();
    // find the bracket nearest to [0, 1]
    let mut vals = Vec::with_capacity(knots.len());
    for &p in &knots {
        vals.push(
            lens.state(p, zoom_mm)
                .ok()
                .and_then(|s| residual(&s, target).ok()),
        );
    }
    let mut brackets: Vec<(f64, (f64, f64, f64, f64))> = Vec::new();
    for w in 0..knots.len() - 1 {
        if let (Some(a), Some(b)) = (vals[w], vals[w + 1]) {
            if a == 0.0 || a.signum() != b.signum() {
                let mid = 0.5 * (knots[w] + knots[w + 1]);
                let dist = if (0.0..=1.0).contains(&mid) {
                    0.0
                } else {
                    (mid - 0.5).abs()
                };
                brackets.push((dist, (knots[w], a, knots[w + 1], b)));
            }
        }
    }
    brackets.sort_by(|x, y| x.0.total_cmp(&y.0));
    let fail = || {
        focus_err(
            lens,
            format!(
                "cannot focus at {target:?}: no focus parameter in [-4, 16] brings the image onto the image plane{}",
                if vals.iter().any(Option::is_none) {
                    " (the focus group runs out of travel: beyond the feasible range a gap turns negative)"
                } else {
                    ""
                }
            ),
        )
    };
    // A sign change can also be a pole (H_scene at infinity near an afocal state): such brackets
    // fail to converge to a small image error and the next bracket is tried.
    for (_, br) in brackets {
        if let Ok(sol) = solve_bracket(lens, target, zoom_mm, br, &f) {
            if sol.image_error_mm.abs() < 1e-6 {
                return Ok(sol);
            }
        }
    }
    Err(fail())
}

fn solve_bracket(
    lens: &Lens,
    target: FocusTarget,
    zoom_mm: Option<f64>,
    (mut a, mut fa, mut b, mut fb): (f64, f64, f64, f64),
    f: &dyn Fn(f64) -> Result<f64, OpticsError>,
) -> Result<FocusSolution, OpticsError> {
    // Illinois regula falsi
    let mut side = 0;
    for _ in 0..200 {
        if fa == 0.0 {
            b = a;
            break;
        }
        let c = (a * fb - b * fa) / (fb - fa);
        let c = if c.is_finite() && c > a.min(b) && c < a.max(b) {
            c
        } else {
            0.5 * (a + b)
        };
        let fc = f(c)?;
        if fc == 0.0 || (b - a).abs() < 1e-14 {
            a = c;
            b = c;
            break;
        }
        if fc.signum() == fb.signum() {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    let p = 0.5 * (a + b);
    let st = lens.state(p, zoom_mm)?;
    let zo = object_z(&st, target)?;
    let conj = zo.map_or(Conjugate::Infinity, Conjugate::ObjectZ);
    let fo = FirstOrder::compute(&st, conj)?;
    let image_error_mm = match fo.image_z_mm {
        Some(zi) => zi - fo.image_plane_z_mm,
        None => fo.rear_focal_z_mm - fo.image_plane_z_mm,
    };
    let lo = lens.focus_positions.first().copied().unwrap_or(0.0);
    let hi = lens.focus_positions.last().copied().unwrap_or(0.0);
    Ok(FocusSolution {
        focus: p,
        extrapolated: p < lo - 1e-12 || p > hi + 1e-12,
        object_z_mm: zo,
        image_error_mm,
    })
}

/// RMS spot radius (mm) on the image plane of an exact on-axis bundle from the object of `target`
/// through the entrance pupil (`rings` rings × 12 azimuths, filling `pupil_fraction` of its radius).
pub fn rms_spot_mm(
    state: &LensState,
    target: FocusTarget,
    rings: usize,
    pupil_fraction: f64,
) -> Result<f64, OpticsError> {
    let fo = FirstOrder::compute(state, Conjugate::Infinity)?;
    let zo = object_z(state, target)?;
    let z_start = -1.0 - state.surfaces[0].semi_diameter_mm; // in front of the first vertex
    let z_img = state.image_plane_z_mm();
    let (mut sum, mut count) = (0.0, 0usize);
    for ring in 1..=rings {
        let rr = fo.entrance_pupil_radius_mm * pupil_fraction * ring as f64 / rings as f64;
        for k in 0..12 {
            let phi = k as f64 * std::f64::consts::TAU / 12.0;
            let pupil = DVec3::new(rr * phi.cos(), rr * phi.sin(), fo.entrance_pupil_z_mm);
            let ray = match zo {
                None => Ray::new(DVec3::new(pupil.x, pupil.y, z_start), DVec3::Z),
                Some(z) => {
                    let o = DVec3::new(0.0, 0.0, z);
                    Ray::new(o, pupil - o)
                }
            };
            if let Some(out) = trace(state, ray, Direction::Forward).passed() {
                if let Some(t) = out.t_at_z(z_img) {
                    let p = out.at(t);
                    sum += p.x * p.x + p.y * p.y;
                    count += 1;
                }
            }
        }
    }
    if count == 0 {
        return Err(OpticsError::Focus {
            lens: state.lens_name.clone(),
            reason: "no ray of the on-axis bundle passed".into(),
        });
    }
    Ok((sum / count as f64).sqrt())
}

/// Refines a paraxial focus solution by minimising the RMS spot of an exact on-axis bundle
/// (golden-section search on the focus parameter within ±`window` of the paraxial solution).
pub fn refine_focus_rms(
    lens: &Lens,
    target: FocusTarget,
    zoom_mm: Option<f64>,
    paraxial: &FocusSolution,
    window: f64,
) -> Result<(f64, f64), OpticsError> {
    let g = |p: f64| -> Result<f64, OpticsError> {
        rms_spot_mm(&lens.state(p, zoom_mm)?, target, 8, 1.0)
    };
    // Minimise the spot: maximise its negative (60 shrinks: the bracket ends 2·window·0.618⁶⁰ wide).
    let (p, neg_rms) = crate::numeric::golden_section_max(
        |p| g(p).map(|v| -v),
        paraxial.focus - window,
        paraxial.focus + window,
        0.0,
        60,
    )?;
    Ok((p, -neg_rms))
}

/// Result of a zoom solve.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ZoomSolution {
    /// Zoom coordinate found (mm, on the tabulated axis).
    pub zoom_mm: f64,
    /// Paraxial EFL reached (mm).
    pub efl_mm: f64,
}

/// Finds the zoom coordinate whose paraxial EFL (at focus parameter `focus`) equals `efl_mm`.
pub fn zoom_to_efl(lens: &Lens, efl_mm: f64, focus: f64) -> Result<ZoomSolution, OpticsError> {
    if !lens.is_zoom() {
        return Err(focus_err(lens, "not a zoom lens".into()));
    }
    let efl = |z: f64| -> Result<f64, OpticsError> {
        Ok(FirstOrder::compute(&lens.state(focus, Some(z))?, Conjugate::Infinity)?.efl_mm)
    };
    let zs = &lens.zoom_positions_mm;
    let mut bracket = None;
    for w in zs.windows(2) {
        let (ea, eb) = (efl(w[0])? - efl_mm, efl(w[1])? - efl_mm);
        if ea == 0.0 || ea.signum() != eb.signum() || eb == 0.0 {
            bracket = Some((w[0], ea, w[1]));
            break;
        }
    }
    let Some((mut a, mut fa, mut b)) = bracket else {
        let (e0, e1) = (efl(zs[0])?, efl(*zs.last().unwrap_or(&zs[0]))?);
        return Err(focus_err(
            lens,
            format!("EFL {efl_mm} mm outside the zoom range ({e0:.4} … {e1:.4} mm)"),
        ));
    };
    for _ in 0..200 {
        let c = 0.5 * (a + b);
        let fc = efl(c)? - efl_mm;
        if fc == 0.0 || (b - a).abs() < 1e-13 {
            a = c;
            b = c;
            break;
        }
        if fc.signum() == fa.signum() {
            a = c;
            fa = fc;
        } else {
            b = c;
        }
    }
    let z = 0.5 * (a + b);
    Ok(ZoomSolution {
        zoom_mm: z,
        efl_mm: efl(z)?,
    })
}
