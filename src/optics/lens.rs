//! The lens model: a flat list of surfaces (pbrt-style, with explicit kinds), a table of variable
//! gaps for focus and zoom, and the immutable [`LensState`] that a focus/zoom setting resolves to.
//!
//! ```text
//!  object  | s0 |  gap 0  | s1 |  gap 1  | ... | s(N-1) |  gap N-1  | image plane
//!   n = 1       n0 (t0)        n1 (t1)                    n(N-1) (t(N-1))
//! ```
//! Surface *i* owns the gap after it (`thickness_mm`, medium `n`). Gap *N−1* ends at the image plane.
use serde::{Deserialize, Serialize};

use super::error::OpticsError;
use super::profile::Profile;

/// Medium after a surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Medium {
    /// Refractive index at the design line (see [`Lens::index_line`]).
    pub n: f64,
    /// Abbe number (`None` for air).
    pub abbe: Option<f64>,
}

impl Medium {
    /// Air, n = 1.
    pub const AIR: Medium = Medium { n: 1.0, abbe: None };
}

/// What a surface does to a ray.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SurfaceKind {
    /// Refracts (Snell) and clips at its clear semi-diameter.
    Refracting,
    /// Aperture stop: a plane that only clips; the medium is the same on both sides.
    Stop,
}

/// One surface of the lens and the gap after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Surface {
    /// Label as in the source (patent surface number, `STO`, `8A` for aspheres).
    pub label: String,
    /// Shape in the local frame of the vertex.
    pub profile: Profile,
    /// Axial distance to the next vertex (or the image plane) at the design state, mm.
    pub thickness_mm: f64,
    /// Medium after the surface.
    pub medium: Medium,
    /// Clear semi-diameter (radius of the usable aperture), mm. For the stop: the stop radius.
    pub semi_diameter_mm: f64,
    /// Refracting surface or aperture stop.
    pub kind: SurfaceKind,
}

/// A gap whose thickness depends on the focus and/or zoom state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariableGap {
    /// Index of the surface whose `thickness_mm` varies (the gap after it).
    pub gap_index: usize,
    /// `values_mm[zoom][focus]`: thickness at each tabulated zoom position and focus state
    /// (one zoom row for primes).
    pub values_mm: Vec<Vec<f64>>,
}

/// How the lens focuses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum FocusMechanism {
    /// Unit focus: the whole lens moves; only the last gap (to the image plane) changes.
    Unit,
    /// One or more groups move inside the lens; the listed gaps (surface indices) change.
    Groups {
        /// Indices of the gaps that change with focus.
        gaps: Vec<usize>,
    },
}

/// A lens prescription with its focus/zoom tables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lens {
    /// Lens name.
    pub name: String,
    /// Provenance (patent and example).
    pub source: String,
    /// Free-text notes kept from the source (normalisations, errata).
    pub notes: Vec<String>,
    /// Spectral line of the indices (e.g. "d").
    pub index_line: String,
    /// Surfaces in order from the object side.
    pub surfaces: Vec<Surface>,
    /// Gaps that change with focus or zoom.
    pub variable_gaps: Vec<VariableGap>,
    /// Zoom coordinate of each tabulated zoom position (nominal focal length, mm); empty for primes.
    pub zoom_positions_mm: Vec<f64>,
    /// Focus parameter of each tabulated focus state (0 = infinity, 1 = closest), ascending.
    pub focus_positions: Vec<f64>,
    /// Closest focus distance from the source, if given (m, as photographers quote it).
    pub closest_focus_m: Option<f64>,
    /// Focus mechanism.
    pub focus_mechanism: FocusMechanism,
    /// Free-text description of the focus mechanism from the source.
    pub focus_description: String,
    /// Nominal f-number at infinity (from the source).
    pub f_number: f64,
    /// Design focal length(s) from the source, mm (one per end of the zoom range for zooms).
    pub design_focal_length_mm: Vec<f64>,
    /// The rule the clear semi-diameters were sized with (`None` when all come from the file).
    pub aperture_sizing: Option<super::aperture::ApertureSpec>,
}

/// One surface of a resolved state, with its vertex position.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSurface {
    /// Label.
    pub label: String,
    /// Shape.
    pub profile: Profile,
    /// Vertex position on the axis, lens frame (mm).
    pub z_mm: f64,
    /// Thickness to the next vertex (or the image plane), resolved for this state.
    pub thickness_mm: f64,
    /// Index after the surface.
    pub n_after: f64,
    /// Index before the surface.
    pub n_before: f64,
    /// Clear semi-diameter, mm.
    pub semi_diameter_mm: f64,
    /// Kind.
    pub kind: SurfaceKind,
}

/// An immutable focus/zoom state of a lens, ready to trace (made by [`Lens::state`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LensState {
    /// Lens name (for messages).
    pub lens_name: String,
    /// Surfaces with resolved thicknesses and vertex positions.
    pub surfaces: Vec<StateSurface>,
    /// Index of the aperture stop in `surfaces`.
    pub stop_index: usize,
    /// Focus parameter of this state (0 = tabulated infinity state).
    pub focus: f64,
    /// Zoom coordinate (mm) of this state, `None` for primes.
    pub zoom_mm: Option<f64>,
}

impl LensState {
    /// Axial position of the image plane (end of the last gap), lens frame, mm.
    pub fn image_plane_z_mm(&self) -> f64 {
        let last = self.surfaces.last().expect("a state has surfaces");
        last.z_mm + last.thickness_mm
    }
    /// Axial position of the last vertex, lens frame, mm.
    pub fn last_vertex_z_mm(&self) -> f64 {
        self.surfaces.last().expect("a state has surfaces").z_mm
    }
    /// Axial position of the aperture stop, lens frame, mm.
    pub fn stop_z_mm(&self) -> f64 {
        self.surfaces[self.stop_index].z_mm
    }
    /// Number of surfaces.
    pub fn len(&self) -> usize {
        self.surfaces.len()
    }
    /// Never true for a valid state (kept for clippy's `len_without_is_empty`).
    pub fn is_empty(&self) -> bool {
        self.surfaces.is_empty()
    }
}

/// Piecewise-linear interpolation over ascending knots with linear extrapolation from the end
/// segments. `knots.len() == values.len() >= 1`.
pub(crate) fn interp_linear(knots: &[f64], values: &[f64], x: f64) -> f64 {
    if knots.len() == 1 {
        return values[0];
    }
    let mut k = 0;
    while k + 2 < knots.len() && x > knots[k + 1] {
        k += 1;
    }
    let (x0, x1) = (knots[k], knots[k + 1]);
    let (y0, y1) = (values[k], values[k + 1]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

impl Lens {
    /// Index of the aperture stop.
    pub fn stop_index(&self) -> Result<usize, OpticsError> {
        self.surfaces
            .iter()
            .position(|s| s.kind == SurfaceKind::Stop)
            .ok_or_else(|| OpticsError::NoStop {
                lens: self.name.clone(),
            })
    }

    /// True when the lens has more than one tabulated zoom position.
    pub fn is_zoom(&self) -> bool {
        self.zoom_positions_mm.len() > 1
    }

    /// Zoom coordinate of the design (first tabulated) position, `None` for primes.
    pub fn design_zoom_mm(&self) -> Option<f64> {
        self.zoom_positions_mm
            .first()
            .copied()
            .filter(|_| self.is_zoom())
    }

    /// Thickness of variable gap `g` at focus parameter `focus` and zoom coordinate `zoom_mm`.
    ///
    /// Interpolation: piecewise-linear in the focus parameter between tabulated focus states
    /// (linear extrapolation outside [first, last]); then piecewise-linear in the zoom coordinate
    /// between tabulated zoom positions (no extrapolation: outside the range is an error).
    pub fn gap_thickness_mm(
        &self,
        g: &VariableGap,
        focus: f64,
        zoom_mm: Option<f64>,
    ) -> Result<f64, OpticsError> {
        let per_zoom: Vec<f64> = g
            .values_mm
            .iter()
            .map(|row| interp_linear(&self.focus_positions[..row.len()], row, focus))
            .collect();
        if !self.is_zoom() {
            return Ok(per_zoom[0]);
        }
        let z = zoom_mm.unwrap_or(self.zoom_positions_mm[0]);
        let (lo, hi) = (
            self.zoom_positions_mm[0],
            *self.zoom_positions_mm.last().unwrap_or(&z),
        );
        let tol = 1e-9 * hi.abs().max(1.0);
        if !(z >= lo - tol && z <= hi + tol) {
            return Err(OpticsError::Focus {
                lens: self.name.clone(),
                reason: format!(
                    "zoom coordinate {z} mm outside the tabulated range [{lo}, {hi}] mm"
                ),
            });
        }
        Ok(interp_linear(
            &self.zoom_positions_mm,
            &per_zoom,
            z.clamp(lo, hi),
        ))
    }

    /// Resolves a focus/zoom state: focus parameter (0 = tabulated infinity state, 1 = closest
    /// tabulated state; values outside extrapolate linearly) and zoom coordinate in mm (`None`: the
    /// first tabulated position; ignored for primes). Fails on a negative resolved thickness or a
    /// missing stop.
    pub fn state(&self, focus: f64, zoom_mm: Option<f64>) -> Result<LensState, OpticsError> {
        if !focus.is_finite() {
            return Err(OpticsError::Argument {
                name: "focus".into(),
                reason: format!("not finite: {focus}"),
            });
        }
        let stop_index = self.stop_index()?;
        let mut thick: Vec<f64> = self.surfaces.iter().map(|s| s.thickness_mm).collect();
        for g in &self.variable_gaps {
            thick[g.gap_index] = self.gap_thickness_mm(g, focus, zoom_mm)?;
        }
        let mut z = 0.0;
        let mut n_before = 1.0;
        let mut out = Vec::with_capacity(self.surfaces.len());
        for (s, &t) in self.surfaces.iter().zip(&thick) {
            if t < 0.0 {
                return Err(OpticsError::Geometry {
                    lens: self.name.clone(),
                    label: s.label.clone(),
                    reason: format!(
                        "thickness after the surface resolves to {t} mm < 0 at focus {focus}, zoom {zoom_mm:?}"
                    ),
                });
            }
            out.push(StateSurface {
                label: s.label.clone(),
                profile: s.profile.clone(),
                z_mm: z,
                thickness_mm: t,
                n_after: s.medium.n,
                n_before,
                semi_diameter_mm: s.semi_diameter_mm,
                kind: s.kind,
            });
            n_before = s.medium.n;
            z += t;
        }
        Ok(LensState {
            lens_name: self.name.clone(),
            surfaces: out,
            stop_index,
            focus,
            zoom_mm: if self.is_zoom() {
                Some(zoom_mm.unwrap_or(self.zoom_positions_mm[0]))
            } else {
                None
            },
        })
    }

    /// The design state: infinity focus (focus parameter 0), first tabulated zoom position.
    pub fn design_state(&self) -> Result<LensState, OpticsError> {
        self.state(0.0, None)
    }

    /// Index of the surface with label `label`.
    pub fn surface_index(&self, label: &str) -> Option<usize> {
        self.surfaces.iter().position(|s| s.label == label)
    }
}
