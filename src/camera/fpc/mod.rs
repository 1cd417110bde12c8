//! Focused plenoptic cameras (FPC): virtual depth, micro-image geometry, the design assistant and
//! the truth values a rendered FPC is measured against.
//!
//! ## Conventions (stated once, used by every FPC tool)
//! - Lens frame as everywhere (+z toward the sensor). Each microlens has a front principal plane
//!   (the curved vertex of the thick plano-convex lens, the lens plane of the thin model) and a rear
//!   one (t · (1 − 1/n) behind the vertex); the chief ray through its centre leaves the rear
//!   principal point parallel to how it entered the front one.
//! - **B**: rear principal plane → sensor, mm (for a thick array, `mla_to_sensor_mm + t / n`).
//! - **a**: distance from the front principal plane to the main-lens image of an object point, on
//!   the kind's side: in front of the MLA for Keplerian, behind it for Galilean.
//! - **virtual depth** v = a / B, signed: positive on the kind's side, negative on the other.
//! - a_xp: exit pupil → front principal plane; micro-image centres (MICs) lie at the microlens
//!   centres times k = 1 + B / a_xp (the projection from the exit-pupil centre, as for the SPC).
//! - Image-side sign s = +1 (Keplerian) or −1 (Galilean). A point at virtual depth v appears in two
//!   microlenses whose centres are c apart at sensor positions c · (1 + s / v) apart (pinhole through
//!   the principal points); as a fraction of their MIC spacing c · k that is
//!   t = (1 + s / v) / k, so v = s / (k · t − 1) ([`FpcGeometry::virtual_depth_from_ratio`]).
//! - A type-t microlens of focal length f_t is sharp at 1 / v_t = B / f_t − 1 (Keplerian) or
//!   1 − B / f_t (Galilean); a point at v is blurred on the sensor into a disc of diameter
//!   D · |1 / v − 1 / v_t| (D: the microlens diameter), linear in 1 / v.
pub mod design;
pub mod truth;

pub use design::{design_fpc, FpcDesign, FpcDesignRequest, ImageModel, LensTypeRow};
pub use truth::{
    real_ray_focus, real_ray_focus_of, virtual_depth_exact, virtual_depth_model, FpcTruth,
};

use super::config::Camera;
use super::kind::CameraKind;
use super::mla::{Lattice, Mla};
use super::raygen::principal_planes_z;
use super::CameraError;

/// The first-order geometry of an FPC (see the module conventions).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FpcGeometry {
    /// Kind (Keplerian or Galilean).
    pub kind: CameraKind,
    /// Lens-frame z of the microlenses' front principal plane, mm.
    pub front_principal_z_mm: f64,
    /// Lens-frame z of their rear principal plane, mm.
    pub rear_principal_z_mm: f64,
    /// B: rear principal plane → sensor, mm.
    pub b_mm: f64,
    /// a_xp: exit pupil → front principal plane, mm.
    pub a_xp_mm: f64,
    /// k = 1 + B / a_xp (MIC magnification).
    pub k: f64,
    /// Microlens pitch d_ML, mm.
    pub d_ml_mm: f64,
    /// Microlens clear diameter D, mm.
    pub diameter_mm: f64,
    /// Focal lengths of the lens types, mm (one or three).
    pub f_m_types_mm: [f64; 3],
    /// Number of lens types (1 or 3).
    pub lens_types: usize,
}

fn invalid(field: &str, reason: impl Into<String>) -> CameraError {
    CameraError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

impl FpcGeometry {
    /// The geometry of an FPC camera; refuses SPC and conventional cameras and tilted arrays.
    pub fn of(camera: &Camera) -> Result<FpcGeometry, CameraError> {
        if !camera.kind.is_fpc() {
            return Err(invalid(
                "kind",
                format!(
                    "camera '{}' is an {}, not a focused plenoptic camera (kind = \"fpc-keplerian\" or \"fpc-galilean\")",
                    camera.name,
                    camera.kind.name()
                ),
            ));
        }
        let placed = camera
            .mla
            .ok_or_else(|| invalid("mla", "an FPC needs an [mla] table"))?;
        if placed.mla.is_tilted() {
            return Err(invalid(
                "mla.tilt_rad",
                "the FPC tools assume an untilted array",
            ));
        }
        let (front, rear) = principal_planes_z(&placed);
        let b = camera.sensor_z_mm - rear;
        let a_xp = front - camera.first_order.exit_pupil_z_mm;
        let m = placed.mla;
        Ok(FpcGeometry {
            kind: camera.kind,
            front_principal_z_mm: front,
            rear_principal_z_mm: rear,
            b_mm: b,
            a_xp_mm: a_xp,
            k: 1.0 + b / a_xp,
            d_ml_mm: m.d_ml_mm,
            diameter_mm: m.diameter_mm,
            f_m_types_mm: [0, 1, 2].map(|t| m.f_m_of_type_mm(t)),
            lens_types: m.lens_types(),
        })
    }

    /// Image-side sign s (+1 Keplerian, −1 Galilean).
    pub fn sign(&self) -> f64 {
        self.kind.image_side()
    }

    /// Signed virtual depth of a main-lens image at lens-frame z `image_z_mm`.
    pub fn virtual_depth_of_image_z(&self, image_z_mm: f64) -> f64 {
        self.sign() * (self.front_principal_z_mm - image_z_mm) / self.b_mm
    }

    /// Lens-frame z of the main-lens image at signed virtual depth `v`.
    pub fn image_z_of_virtual_depth(&self, v: f64) -> f64 {
        self.front_principal_z_mm - self.sign() * v * self.b_mm
    }

    /// Virtual depth from t, the sensor distance between a point's two images as a fraction of the
    /// MIC spacing of the two microlenses (module conventions): v = s / (k · t − 1).
    pub fn virtual_depth_from_ratio(&self, t: f64) -> f64 {
        self.sign() / (self.k * t - 1.0)
    }

    /// The inverse of [`Self::virtual_depth_from_ratio`]: t = (1 + s / v) / k.
    pub fn ratio_from_virtual_depth(&self, v: f64) -> f64 {
        (1.0 + self.sign() / v) / self.k
    }

    /// Virtual depth at which lens type `t` is sharp (module conventions); infinite or negative
    /// when that type never focuses on the kind's side.
    pub fn in_focus_virtual_depth(&self, t: usize) -> f64 {
        let ratio = self.b_mm / self.f_m_types_mm[t.min(2)];
        1.0 / (self.sign() * (ratio - 1.0))
    }

    /// Blur-disc diameter on the sensor (mm) of a point at virtual depth `v` through lens type `t`.
    pub fn blur_diameter_mm(&self, v: f64, t: usize) -> f64 {
        self.diameter_mm * (1.0 / v - 1.0 / self.in_focus_virtual_depth(t)).abs()
    }
}

/// Covering virtual depths of a lattice (what part of the MLA sees a point): a point at virtual
/// depth v is seen by every microlens within v · D / 2 of it (its image falls inside that lens's
/// micro-image of diameter ≈ D). Returns (v_two, v_total): the smallest v at which every point is
/// seen by at least two microlenses, and the smallest at which every point is seen by at least one
/// microlens of every lens type (Perwass & Wietzke's total covering plane). Computed numerically
/// over a central patch of the lattice.
pub fn covering_virtual_depths(mla: &Mla) -> (f64, f64) {
    // A 13 × 13 lattice patch (pattern period 3 in both directions, plus a margin).
    let probe = Mla {
        count_x: 13,
        count_y: 14,
        offset_mm: [0.0; 2],
        rotation_rad: 0.0,
        tilt_rad: [0.0; 2],
        ..*mla
    };
    let d = probe.d_ml_mm;
    let types = probe.lens_types();
    let (cx, cy) = probe.centre_mm(6, 6);
    let row = match probe.lattice {
        Lattice::Rectangular => d,
        Lattice::Hexagonal => d * 3f64.sqrt() / 2.0,
    };
    let mut worst_second: f64 = 0.0;
    let mut worst_type: f64 = 0.0;
    let n = 60;
    for a in 0..n {
        for b in 0..n {
            // Points over three pattern periods around lens (6, 6).
            let x = cx + (f64::from(a) / f64::from(n) * 3.0 - 1.5) * d;
            let y = cy + (f64::from(b) / f64::from(n) * 3.0 - 1.5) * 2.0 * row;
            let mut nearest = [f64::INFINITY; 2];
            let mut per_type = [f64::INFINITY; 3];
            for j in 0..probe.count_y {
                for i in 0..probe.count_x {
                    let (px, py) = probe.centre_mm(i, j);
                    let r = (px - x).hypot(py - y);
                    if r < nearest[0] {
                        nearest = [r, nearest[0]];
                    } else if r < nearest[1] {
                        nearest[1] = r;
                    }
                    let t = probe.lens_type(i, j);
                    per_type[t] = per_type[t].min(r);
                }
            }
            worst_second = worst_second.max(nearest[1]);
            let cover = per_type[..types].iter().copied().fold(0.0, f64::max);
            worst_type = worst_type.max(cover);
        }
    }
    (2.0 * worst_second / d, 2.0 * worst_type / d)
}
