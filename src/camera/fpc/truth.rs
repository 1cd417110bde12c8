//! Truth values of an FPC: the virtual depth of an axial object point, from the paraxial model and
//! from real rays.
//!
//! - [`virtual_depth_model`]: the paraxial image of the object (the lens state's ABCD matrix) turned
//!   into a virtual depth with the geometry of [`FpcGeometry`] (B from the microlenses' rear
//!   principal plane, MICs projected from the exit pupil).
//! - [`virtual_depth_exact`]: real rays from the object point over the whole entrance pupil (a
//!   polar grid, traced exactly through the main lens); where the bundle focuses is the plane of
//!   least mean squared ray height (closed form for straight rays after the last surface), and the
//!   virtual depth is its distance from the MLA over B.
use serde::Serialize;

use glam::DVec3;

use super::FpcGeometry;
use crate::camera::config::Camera;
use crate::camera::CameraError;
use crate::optics::paraxial::paraxial_image_z;
use crate::optics::trace::{trace, Direction, Ray, TraceOutcome};
use crate::optics::{FirstOrder, LensState};

/// The FPC fields of `plenosim camera truth CAM --object-mm O`.
#[derive(Debug, Clone, Serialize)]
pub struct FpcTruth {
    /// Camera kind (`fpc-keplerian` / `fpc-galilean`).
    pub kind: &'static str,
    /// Object distance from H_scene, mm.
    pub object_mm: f64,
    /// Paraxial virtual depth (see the module docs).
    pub virtual_depth_model: f64,
    /// Virtual depth of the real-ray focus.
    pub virtual_depth_exact: f64,
    /// Lens-frame z of the paraxial image, mm.
    pub image_z_model_mm: f64,
    /// Lens-frame z of the real-ray (least-squares) focus, mm.
    pub image_z_exact_mm: f64,
    /// RMS ray height at the real-ray focus, mm (the bundle's waist).
    pub focus_rms_radius_mm: f64,
    /// Rays of the bundle that passed the lens.
    pub rays: usize,
    /// B: microlens rear principal plane → sensor, mm.
    pub b_mm: f64,
    /// a_xp: exit pupil → microlens front principal plane, mm.
    pub a_xp_mm: f64,
    /// Virtual depth at which each lens type is sharp.
    pub in_focus_virtual_depth: Vec<f64>,
    /// Type index of the lens type sharpest at `virtual_depth_exact`.
    pub sharpest_type: usize,
}

fn bad_object(o: f64, why: &str) -> CameraError {
    CameraError::Invalid {
        field: "object_mm".into(),
        reason: format!("{o} mm: {why}"),
    }
}

/// Lens-frame z of an axial object point `o_mm` in front of H_scene.
fn object_z(fo: &FirstOrder, o_mm: f64) -> Result<f64, CameraError> {
    if !(o_mm.is_finite() && o_mm > 0.0) {
        return Err(bad_object(o_mm, "must be a positive, finite distance"));
    }
    let z = fo.h_scene_z_mm - o_mm;
    if z >= 0.0 {
        return Err(bad_object(
            o_mm,
            "the point is not in front of the lens's first vertex",
        ));
    }
    Ok(z)
}

/// Paraxial virtual depth of the axial object `o_mm` in front of H_scene, with the paraxial image z.
pub fn virtual_depth_model(camera: &Camera, o_mm: f64) -> Result<(f64, f64), CameraError> {
    let g = FpcGeometry::of(camera)?;
    let z = object_z(&camera.first_order, o_mm)?;
    let (img, _, _) = paraxial_image_z(&camera.state, z)
        .ok_or_else(|| bad_object(o_mm, "no paraxial image (afocal)"))?;
    Ok((g.virtual_depth_of_image_z(img), img))
}

/// The real-ray focus of the axial object `o_mm`: (lens-frame z, RMS radius there, rays used).
pub fn real_ray_focus(camera: &Camera, o_mm: f64) -> Result<(f64, f64, usize), CameraError> {
    real_ray_focus_of(&camera.state, &camera.first_order, o_mm)
}

/// [`real_ray_focus`] of a lens state and its first-order data (the design assistant's step
/// before a camera exists).
pub fn real_ray_focus_of(
    state: &LensState,
    fo: &FirstOrder,
    o_mm: f64,
) -> Result<(f64, f64, usize), CameraError> {
    let z_obj = object_z(fo, o_mm)?;
    let p = DVec3::new(0.0, 0.0, z_obj);
    // Aim over a disc slightly larger than the entrance pupil: the stop trims the bundle.
    let r_ep = 1.05 * fo.entrance_pupil_radius_mm;
    let z_ep = fo.entrance_pupil_z_mm;
    let (rings, spokes) = (40, 48);
    let (mut sum_at, mut sum_tt) = (0.0, 0.0);
    let mut rays = Vec::new();
    for ring in 0..rings {
        // Rings at equal-area radii.
        let rho = r_ep * ((f64::from(ring) + 0.5) / f64::from(rings)).sqrt();
        for s in 0..spokes {
            let phi = std::f64::consts::TAU * (f64::from(s) + 0.25 * f64::from(ring % 4))
                / f64::from(spokes);
            let target = DVec3::new(rho * phi.cos(), rho * phi.sin(), z_ep);
            let ray = Ray::new(p, (target - p).normalize());
            if let TraceOutcome::Passed(out) = trace(state, ray, Direction::Forward) {
                if out.direction.z <= 0.0 {
                    continue;
                }
                // x(z) = a + t z for each transverse coordinate.
                let t = (
                    out.direction.x / out.direction.z,
                    out.direction.y / out.direction.z,
                );
                let a = (
                    out.origin.x - t.0 * out.origin.z,
                    out.origin.y - t.1 * out.origin.z,
                );
                sum_at += a.0 * t.0 + a.1 * t.1;
                sum_tt += t.0 * t.0 + t.1 * t.1;
                rays.push((a, t));
            }
        }
    }
    if rays.len() < 16 || sum_tt == 0.0 {
        return Err(bad_object(
            o_mm,
            "almost no real ray from the point passes the lens",
        ));
    }
    let z = -sum_at / sum_tt;
    let ms = rays
        .iter()
        .map(|(a, t)| (a.0 + t.0 * z).powi(2) + (a.1 + t.1 * z).powi(2))
        .sum::<f64>()
        / rays.len() as f64;
    Ok((z, ms.sqrt(), rays.len()))
}

/// Virtual depth of the real-ray focus of the axial object `o_mm` (module docs).
pub fn virtual_depth_exact(camera: &Camera, o_mm: f64) -> Result<f64, CameraError> {
    let g = FpcGeometry::of(camera)?;
    let (z, _, _) = real_ray_focus(camera, o_mm)?;
    Ok(g.virtual_depth_of_image_z(z))
}

impl FpcTruth {
    /// Every FPC truth field for the object at `o_mm` in front of H_scene.
    pub fn compute(camera: &Camera, o_mm: f64) -> Result<FpcTruth, CameraError> {
        let g = FpcGeometry::of(camera)?;
        let (v_model, z_model) = virtual_depth_model(camera, o_mm)?;
        let (z_exact, rms, rays) = real_ray_focus(camera, o_mm)?;
        let v_exact = g.virtual_depth_of_image_z(z_exact);
        let in_focus: Vec<f64> = (0..g.lens_types)
            .map(|t| g.in_focus_virtual_depth(t))
            .collect();
        let sharpest_type = (0..g.lens_types)
            .min_by(|&a, &b| {
                g.blur_diameter_mm(v_exact, a)
                    .total_cmp(&g.blur_diameter_mm(v_exact, b))
            })
            .unwrap_or(0);
        Ok(FpcTruth {
            kind: camera.kind.name(),
            object_mm: o_mm,
            virtual_depth_model: v_model,
            virtual_depth_exact: v_exact,
            image_z_model_mm: z_model,
            image_z_exact_mm: z_exact,
            focus_rms_radius_mm: rms,
            rays,
            b_mm: g.b_mm,
            a_xp_mm: g.a_xp_mm,
            in_focus_virtual_depth: in_focus,
            sharpest_type,
        })
    }
}
