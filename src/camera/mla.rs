//! Microlens array (MLA): lattice, microlens shape and pose.
//!
//! MLA frame: origin where the optical axis meets the MLA's principal (front vertex) plane, x and y as in
//! the sensor frame (see [`super::sensor`]), +z toward the sensor. Each microlens is plano-convex: a
//! spherical front surface (toward the main lens) of radius `R = f_m · (n − 1)` and a flat back, with
//! centre thickness `thickness_mm`. For a plano-convex lens the effective focal length is `R / (n − 1)`
//! whatever the thickness; its front principal plane lies at the curved vertex, the rear one
//! t · (1 − 1/n) behind it, and its back focal distance is `f_m − t / n` (the paper's Appendix C). A
//! thin-lens mode replaces it by an ideal lens of focal length f_m in the rear principal plane (so the
//! sensor stays in focus), so the effect of thickness can be measured.
//!
//! Multi-focus arrays (focused plenoptic cameras, Perwass & Wietzke's Raytrix design): with
//! `f_m_types_mm = [f₀, f₁, f₂]` the array holds three interleaved lens types, each with its own
//! focal length (its own front radius f_t · (n − 1)); `f_m_mm` must equal f₀. Types are assigned by
//! [`Mla::lens_type`]: on a hexagonal lattice `(q − r) mod 3` in axial coordinates (q = i − ⌊j/2⌋,
//! r = j), so each lens's six neighbours are of the two other types; on a rectangular lattice
//! `(i + j) mod 3` (the four edge neighbours differ).
use serde::{Deserialize, Serialize};

use super::CameraError;

/// Lattice of microlens centres.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Lattice {
    /// Square grid of pitch d_ML.
    #[default]
    Rectangular,
    /// Hexagonal grid: rows d_ML · √3/2 apart, every odd row shifted by d_ML / 2.
    Hexagonal,
}

/// Optical model of a microlens.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MicrolensModel {
    /// Exact refraction at a spherical front surface and a flat back (thick plano-convex); its
    /// aperture is the cell on the curved front, where neighbouring lenslets meet.
    #[default]
    Thick,
    /// Ideal thin lens of focal length f_m in the thick lens's rear principal plane, t·(1 − 1/n)
    /// behind the front vertex (so the sensor stays in focus); its aperture is the cell there.
    Thin,
}

/// A microlens array.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mla {
    /// Lattice type.
    #[serde(default)]
    pub lattice: Lattice,
    /// Number of microlenses along x.
    pub count_x: u32,
    /// Number of microlenses along y (rows).
    pub count_y: u32,
    /// Microlens pitch d_ML, mm.
    pub d_ml_mm: f64,
    /// Clear diameter of each microlens, mm (≤ pitch for a rectangular lattice without overlap).
    pub diameter_mm: f64,
    /// Microlens focal length f_m, mm.
    pub f_m_mm: f64,
    /// Centre thickness of the array (front vertex to flat back), mm.
    pub thickness_mm: f64,
    /// Refractive index of the array material.
    pub n: f64,
    /// Offset of the lattice centre from the optical axis, mm (x, y).
    #[serde(default)]
    pub offset_mm: [f64; 2],
    /// In-plane rotation of the lattice about the optical axis, radians (counter-clockwise seen from
    /// the main lens).
    #[serde(default)]
    pub rotation_rad: f64,
    /// Tilt of the array out of the sensor-parallel plane, radians: `[about x, about y]`, applied in
    /// that order (right-handed, lens frame) about the pivot where the lattice centre meets the front
    /// vertex plane. Zero for a perfectly mounted array; a few milliradians model assembly error. The
    /// microlens axes tilt with the array; the sensor stays put.
    #[serde(default, skip_serializing_if = "is_untilted")]
    pub tilt_rad: [f64; 2],
    /// Optical model used in tracing.
    #[serde(default)]
    pub model: MicrolensModel,
    /// Multi-focus array: focal lengths of lens types 0, 1, 2 (mm), see the module docs; `None`
    /// for a single-focus array (every lens has `f_m_mm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_m_types_mm: Option<[f64; 3]>,
}

fn is_untilted(t: &[f64; 2]) -> bool {
    t[0] == 0.0 && t[1] == 0.0
}

/// Largest tilt accepted, radians (≈ 5.7°): beyond it a microlens sees the sensor so obliquely that
/// the one-microlens-per-pixel sampling of the renderer would miss light.
pub const MAX_TILT_RAD: f64 = 0.1;

impl Mla {
    /// Checks every field for a physically possible array.
    pub fn validate(&self) -> Result<(), CameraError> {
        let bad = |field: &str, reason: String| {
            Err(CameraError::Invalid {
                field: format!("mla.{field}"),
                reason,
            })
        };
        if self.count_x == 0 || self.count_y == 0 {
            return bad(
                "count_x/count_y",
                format!("empty array ({} × {})", self.count_x, self.count_y),
            );
        }
        for (name, v) in [
            ("d_ml_mm", self.d_ml_mm),
            ("diameter_mm", self.diameter_mm),
            ("f_m_mm", self.f_m_mm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be positive and finite, got {v}"));
            }
        }
        if let Some(types) = self.f_m_types_mm {
            if !types.iter().all(|f| f.is_finite() && *f > 0.0) {
                return bad(
                    "f_m_types_mm",
                    format!("each focal length must be positive and finite, got {types:?}"),
                );
            }
            if types[0] != self.f_m_mm {
                return bad(
                    "f_m_types_mm",
                    format!(
                        "the first lens type's focal length {} mm must equal f_m_mm = {} mm",
                        types[0], self.f_m_mm
                    ),
                );
            }
        }
        if !(self.thickness_mm.is_finite() && self.thickness_mm >= 0.0) {
            return bad(
                "thickness_mm",
                format!("must be ≥ 0 and finite, got {}", self.thickness_mm),
            );
        }
        if !(self.n.is_finite() && self.n > 1.0) {
            return bad("n", format!("index must be > 1, got {}", self.n));
        }
        if !(self.offset_mm.iter().all(|v| v.is_finite()) && self.rotation_rad.is_finite()) {
            return bad("offset_mm/rotation_rad", "pose must be finite".into());
        }
        if !self
            .tilt_rad
            .iter()
            .all(|t| t.is_finite() && t.abs() <= MAX_TILT_RAD)
        {
            return bad(
                "tilt_rad",
                format!(
                    "tilt {:?} rad: each component must be finite and within ±{MAX_TILT_RAD} rad",
                    self.tilt_rad
                ),
            );
        }
        // The shortest focal length has the most curved front surface.
        let f_short = self.shortest_f_m_mm();
        let r_short = f_short * (self.n - 1.0);
        if self.diameter_mm > 2.0 * r_short {
            return bad(
                "diameter_mm",
                format!(
                    "diameter {} mm exceeds the sphere of radius {} mm (f_m · (n − 1), f_m = {} mm)",
                    self.diameter_mm, r_short, f_short
                ),
            );
        }
        let sag = r_short - (r_short * r_short - 0.25 * self.diameter_mm * self.diameter_mm).sqrt();
        if self.model == MicrolensModel::Thick && sag > self.thickness_mm {
            return bad(
                "thickness_mm",
                format!(
                    "rim sag {sag:.4} mm of the front surface (f_m = {f_short} mm) exceeds the array thickness {} mm",
                    self.thickness_mm
                ),
            );
        }
        Ok(())
    }

    /// Number of lens types (1, or 3 for a multi-focus array).
    pub fn lens_types(&self) -> usize {
        if self.f_m_types_mm.is_some() {
            3
        } else {
            1
        }
    }

    /// The type (0, 1 or 2) of microlens (i, j), see the module docs; 0 for a single-focus array.
    pub fn lens_type(&self, i: u32, j: u32) -> usize {
        if self.f_m_types_mm.is_none() {
            return 0;
        }
        let (i, j) = (i64::from(i), i64::from(j));
        let t = match self.lattice {
            Lattice::Rectangular => i + j,
            Lattice::Hexagonal => (i - (j - (j & 1)) / 2) - j,
        };
        t.rem_euclid(3) as usize
    }

    /// Focal length of lens type `t`, mm.
    pub fn f_m_of_type_mm(&self, t: usize) -> f64 {
        match self.f_m_types_mm {
            Some(types) => types[t.min(2)],
            None => self.f_m_mm,
        }
    }

    /// Focal length of microlens (i, j), mm.
    #[inline]
    pub fn f_m_at_mm(&self, i: u32, j: u32) -> f64 {
        match self.f_m_types_mm {
            None => self.f_m_mm,
            Some(types) => types[self.lens_type(i, j)],
        }
    }

    /// The shortest focal length of the array's lens types, mm.
    pub fn shortest_f_m_mm(&self) -> f64 {
        self.f_m_types_mm.map_or(self.f_m_mm, |t| {
            t.iter().copied().fold(f64::INFINITY, f64::min)
        })
    }

    /// Radius of the spherical front surface, R = f_m · (n − 1), mm (positive: centre toward the sensor).
    pub fn front_radius_mm(&self) -> f64 {
        self.f_m_mm * (self.n - 1.0)
    }

    /// Sag of the front surface at radial distance `r_mm` from a microlens axis.
    pub fn front_sag_mm(&self, r_mm: f64) -> f64 {
        let r = self.front_radius_mm();
        r - (r * r - r_mm * r_mm).max(0.0).sqrt()
    }

    /// Back focal distance: from the flat back face to the focus of a collimated beam, mm
    /// (`f_m − t / n` for the thick model, `f_m` for the thin one).
    pub fn back_focal_distance_mm(&self) -> f64 {
        match self.model {
            MicrolensModel::Thick => self.f_m_mm - self.thickness_mm / self.n,
            MicrolensModel::Thin => self.f_m_mm,
        }
    }

    /// True when the array is tilted out of the sensor-parallel plane.
    pub fn is_tilted(&self) -> bool {
        !is_untilted(&self.tilt_rad)
    }

    /// Rotation taking MLA-local directions (array normal = +z) to lens-frame directions:
    /// R = R_y(tilt_y) · R_x(tilt_x).
    pub fn tilt_matrix(&self) -> glam::DMat3 {
        glam::DMat3::from_rotation_y(self.tilt_rad[1])
            * glam::DMat3::from_rotation_x(self.tilt_rad[0])
    }

    /// Half-extent of the lattice from its centre to the farthest microlens rim, mm (the lattice's
    /// bounding radius, used to bound how far a tilted array's rim moves along the axis).
    pub fn bounding_radius_mm(&self) -> f64 {
        let (lx, ly) = self.lattice_mm(0.0, 0.0);
        lx.hypot(ly) + self.d_ml_mm
    }

    /// Number of microlenses.
    pub fn len(&self) -> usize {
        self.count_x as usize * self.count_y as usize
    }

    /// True when the array has no microlens.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Centre (x, y) in mm of microlens (i, j) in the MLA frame; i along x (0 = leftmost), j along
    /// rows (0 = top row, matching sensor rows).
    pub fn centre_mm(&self, i: u32, j: u32) -> (f64, f64) {
        let (lx, ly) = self.lattice_mm(f64::from(i), f64::from(j));
        self.rotate_and_offset(lx, ly)
    }

    /// Lattice coordinates before rotation and offset.
    fn lattice_mm(&self, i: f64, j: f64) -> (f64, f64) {
        let cx = 0.5 * (f64::from(self.count_x) - 1.0);
        let cy = 0.5 * (f64::from(self.count_y) - 1.0);
        match self.lattice {
            Lattice::Rectangular => ((i - cx) * self.d_ml_mm, (cy - j) * self.d_ml_mm),
            Lattice::Hexagonal => {
                let shift = if (j as u64) % 2 == 1 { 0.5 } else { 0.0 };
                (
                    (i - cx + shift) * self.d_ml_mm,
                    (cy - j) * self.d_ml_mm * 3f64.sqrt() / 2.0,
                )
            }
        }
    }

    /// (sin, cos) of the lattice rotation (no trigonometry for the common unrotated array).
    #[inline]
    fn sin_cos(&self) -> (f64, f64) {
        if self.rotation_rad == 0.0 {
            (0.0, 1.0)
        } else {
            self.rotation_rad.sin_cos()
        }
    }

    fn rotate_and_offset(&self, lx: f64, ly: f64) -> (f64, f64) {
        let (s, c) = self.sin_cos();
        (
            c * lx - s * ly + self.offset_mm[0],
            s * lx + c * ly + self.offset_mm[1],
        )
    }

    /// Index (i, j) of the microlens whose cell contains the MLA-frame point (x, y), if any.
    pub fn nearest(&self, x_mm: f64, y_mm: f64) -> Option<(u32, u32)> {
        // Undo offset and rotation.
        let (s, c) = self.sin_cos();
        let (dx, dy) = (x_mm - self.offset_mm[0], y_mm - self.offset_mm[1]);
        let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
        let cx = 0.5 * (f64::from(self.count_x) - 1.0);
        let cy = 0.5 * (f64::from(self.count_y) - 1.0);
        let candidate = |i: f64, j: f64| -> Option<(u32, u32)> {
            (i >= 0.0 && j >= 0.0 && i < f64::from(self.count_x) && j < f64::from(self.count_y))
                .then_some((i as u32, j as u32))
        };
        match self.lattice {
            // by the reciprocal of the pitch: the vectorised ray generation repeats this
            // bit for bit and a divide per lane costs it more than the rest of the lookup
            Lattice::Rectangular => {
                let inv_pitch = 1.0 / self.d_ml_mm;
                candidate((lx * inv_pitch + cx).round(), (cy - ly * inv_pitch).round())
            }
            Lattice::Hexagonal => {
                let row_h = self.d_ml_mm * 3f64.sqrt() / 2.0;
                let j0 = (cy - ly / row_h).floor();
                let mut best: Option<((u32, u32), f64)> = None;
                for j in [j0 - 1.0, j0, j0 + 1.0, j0 + 2.0] {
                    if j < 0.0 || j >= f64::from(self.count_y) {
                        continue;
                    }
                    let shift = if (j as u64) % 2 == 1 { 0.5 } else { 0.0 };
                    let i = (lx / self.d_ml_mm + cx - shift).round();
                    if let Some(ij) = candidate(i, j) {
                        let (px, py) = self.lattice_mm(i, j);
                        let d2 = (px - lx).powi(2) + (py - ly).powi(2);
                        if best.is_none_or(|(_, b)| d2 < b) {
                            best = Some((ij, d2));
                        }
                    }
                }
                best.map(|(ij, _)| ij)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mla(lattice: Lattice) -> Mla {
        Mla {
            lattice,
            count_x: 5,
            count_y: 4,
            d_ml_mm: 0.18,
            diameter_mm: 0.18,
            f_m_mm: 1.3,
            thickness_mm: 0.1,
            n: 1.5,
            offset_mm: [0.01, -0.02],
            rotation_rad: 0.3,
            tilt_rad: [0.0; 2],
            model: MicrolensModel::Thick,
            f_m_types_mm: None,
        }
    }

    #[test]
    fn three_types_differ_from_every_edge_neighbour() {
        for lattice in [Lattice::Rectangular, Lattice::Hexagonal] {
            let mut m = mla(lattice);
            m.rotation_rad = 0.0;
            m.count_x = 9;
            m.count_y = 9;
            m.f_m_types_mm = Some([1.3, 1.4, 1.5]);
            m.validate().unwrap();
            let mut seen = [0usize; 3];
            for j in 0..m.count_y {
                for i in 0..m.count_x {
                    let t = m.lens_type(i, j);
                    seen[t] += 1;
                    let (x, y) = m.centre_mm(i, j);
                    for jj in 0..m.count_y {
                        for ii in 0..m.count_x {
                            let (x2, y2) = m.centre_mm(ii, jj);
                            let dist = (x2 - x).hypot(y2 - y);
                            if (dist - m.d_ml_mm).abs() < 1e-9 {
                                assert_ne!(
                                    m.lens_type(ii, jj),
                                    t,
                                    "{lattice:?} ({i},{j})-({ii},{jj})"
                                );
                            }
                        }
                    }
                }
            }
            assert!(seen.iter().all(|&n| n >= 25), "{lattice:?} {seen:?}");
        }
    }

    #[test]
    fn nearest_inverts_centre() {
        for lattice in [Lattice::Rectangular, Lattice::Hexagonal] {
            let m = mla(lattice);
            m.validate().unwrap();
            for j in 0..m.count_y {
                for i in 0..m.count_x {
                    let (x, y) = m.centre_mm(i, j);
                    assert_eq!(
                        m.nearest(x + 0.03, y - 0.02),
                        Some((i, j)),
                        "{lattice:?} {i} {j}"
                    );
                }
            }
            assert_eq!(m.nearest(10.0, 0.0), None);
        }
    }

    #[test]
    fn rectangular_grid_is_centred_on_offset() {
        let mut m = mla(Lattice::Rectangular);
        m.count_x = 3;
        m.count_y = 3;
        let (x, y) = m.centre_mm(1, 1);
        assert!((x - 0.01).abs() < 1e-15 && (y + 0.02).abs() < 1e-15);
        // Neighbour distance equals the pitch whatever the rotation.
        let (x2, y2) = m.centre_mm(2, 1);
        assert!(((x2 - x).hypot(y2 - y) - 0.18).abs() < 1e-15);
    }

    #[test]
    fn rejects_impossible_arrays() {
        let mut m = mla(Lattice::Rectangular);
        m.thickness_mm = 0.001;
        assert!(m.validate().unwrap_err().to_string().contains("thickness"));
        let mut m = mla(Lattice::Rectangular);
        m.n = 1.0;
        assert!(m.validate().is_err());
    }
}
