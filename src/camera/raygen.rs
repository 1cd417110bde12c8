//! Ray generation from the sensor: pixel sample → microlens (exact thick or thin) → main-lens rear.
//!
//! Rays are generated backwards (from the sensor toward the scene) in the lens frame. The estimator of
//! pixel irradiance samples a point on the pixel and a point on the exit aperture of the optics right in
//! front of it (the microlens's flat back face, or the rear element for a conventional camera), so each
//! generated ray carries the geometric weight `A · cos θ_sensor · cos θ_aperture / r²` (A: sampled area,
//! both planes ⟂ z). Radiance along the ray times this weight, averaged over samples, is the irradiance.
use glam::{DVec2, DVec3};

use super::config::Camera;
use super::mla::{Lattice, MicrolensModel};
use crate::optics::trace::{refract, trace, Direction, Ray, TraceOutcome};

/// A camera ray that left the main lens toward the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraRay {
    /// The ray after the first lens surface, lens frame.
    pub ray: Ray,
    /// Geometric weight of the sample (see module docs), mm².
    pub weight: f64,
}

/// Why a camera sample carries no light.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleLoss {
    /// The point lies outside every microlens aperture.
    MissedMla,
    /// Total internal reflection inside a microlens.
    MlaTir,
    /// Stopped in the main lens (vignetted, TIR, missed, no convergence).
    MainLens,
}

/// Generates the backward ray for pixel-plane point `pixel_xy_mm` (sensor frame = lens-frame x, y at
/// the sensor plane) with `aperture_uv` ∈ [0, 1)² choosing the point on the aperture in front of it.
pub fn generate(
    camera: &Camera,
    pixel_xy_mm: DVec2,
    aperture_uv: DVec2,
) -> Result<CameraRay, SampleLoss> {
    let p = DVec3::new(pixel_xy_mm.x, pixel_xy_mm.y, camera.sensor_z_mm);
    let (ray, weight) = match &camera.mla {
        None => through_rear_element(camera, p, aperture_uv),
        Some(_) => through_microlens(camera, p, aperture_uv)?,
    };
    match trace(&camera.state, ray, Direction::Reverse) {
        TraceOutcome::Passed(out) => Ok(CameraRay { ray: out, weight }),
        _ => Err(SampleLoss::MainLens),
    }
}

/// Conventional camera: sample the rear element's clear disc.
fn through_rear_element(camera: &Camera, p: DVec3, uv: DVec2) -> (Ray, f64) {
    let last = camera.state.surfaces.last().expect("lens has surfaces");
    let r = last.semi_diameter_mm;
    let q = sample_disc(uv) * r;
    let target = DVec3::new(q.x, q.y, last.z_mm);
    let area = std::f64::consts::PI * r * r;
    let v = target - p;
    let r2 = v.length_squared();
    let w = v / r2.sqrt();
    (
        Ray {
            origin: p,
            direction: w,
        },
        area * w.z * w.z / r2,
    )
}

/// Concentric mapping of the unit square to the unit disc (Shirley–Chiu): area-preserving.
pub fn sample_disc(uv: DVec2) -> DVec2 {
    let a = 2.0 * uv - DVec2::ONE;
    if a == DVec2::ZERO {
        return DVec2::ZERO;
    }
    let (r, phi) = if a.x.abs() > a.y.abs() {
        (a.x, std::f64::consts::FRAC_PI_4 * (a.y / a.x))
    } else {
        (
            a.y,
            std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * (a.x / a.y),
        )
    };
    DVec2::new(r * phi.cos(), r * phi.sin())
}

/// MIC magnification 1 + f_m / (d − X): a microlens centre's image on the sensor (its MIC) is the
/// centre's position times this factor. Uses the actual geometry: exit pupil → front principal plane
/// (thick: the curved vertex; thin: the lens plane) and rear principal plane → sensor.
pub fn mic_magnification(camera: &Camera) -> Option<f64> {
    let m = camera.mla?;
    let rear_principal_z = m.front_z_mm + m.mla.thickness_mm * (1.0 - 1.0 / m.mla.n);
    let front_principal_z = match m.mla.model {
        MicrolensModel::Thick => m.front_z_mm,
        MicrolensModel::Thin => rear_principal_z,
    };
    let gap = front_principal_z - camera.first_order.exit_pupil_z_mm;
    Some(1.0 + (camera.sensor_z_mm - rear_principal_z) / gap)
}

/// SPC: choose the microlens whose image cell contains the pixel point, sample its back face,
/// refract through the flat back and the spherical front (or the thin-lens model).
fn through_microlens(camera: &Camera, p: DVec3, uv: DVec2) -> Result<(Ray, f64), SampleLoss> {
    let placed = camera.mla.expect("checked by caller");
    let mla = placed.mla;
    let k = mic_magnification(camera).unwrap_or(1.0);
    let (i, j) = mla.nearest(p.x / k, p.y / k).ok_or(SampleLoss::MissedMla)?;
    let (cx, cy) = mla.centre_mm(i, j);
    // Aperture: square cell for a rectangular lattice, disc for a hexagonal one.
    let (local, area) = match mla.lattice {
        Lattice::Rectangular => {
            let (s, c) = mla.rotation_rad.sin_cos();
            let a = (uv - DVec2::splat(0.5)) * mla.diameter_mm;
            (
                DVec2::new(c * a.x - s * a.y, s * a.x + c * a.y),
                mla.diameter_mm * mla.diameter_mm,
            )
        }
        Lattice::Hexagonal => {
            let r = 0.5 * mla.diameter_mm;
            (sample_disc(uv) * r, std::f64::consts::PI * r * r)
        }
    };
    let centre = DVec2::new(cx, cy);
    match mla.model {
        MicrolensModel::Thick => {
            let b = DVec3::new(centre.x + local.x, centre.y + local.y, placed.back_z_mm);
            let v = b - p;
            let r2 = v.length_squared();
            let w = v / r2.sqrt();
            let weight = area * w.z * w.z / r2;
            // Flat back face: air → glass.
            let w_in = refract(w, DVec3::Z, 1.0 / mla.n).ok_or(SampleLoss::MlaTir)?;
            // Spherical front: centre at +z of the front vertex by R.
            let radius = mla.front_radius_mm();
            let c3 = DVec3::new(centre.x, centre.y, placed.front_z_mm + radius);
            let oc = b - c3;
            let bq = oc.dot(w_in);
            let disc = bq * bq - (oc.length_squared() - radius * radius);
            if disc < 0.0 {
                return Err(SampleLoss::MissedMla);
            }
            // The ray runs toward −z from inside the sphere: the exit point is the far root.
            let t = -bq + disc.sqrt();
            let hit = b + t * w_in;
            let normal = (hit - c3) / radius;
            let w_out = refract(w_in, normal, mla.n).ok_or(SampleLoss::MlaTir)?;
            Ok((
                Ray {
                    origin: hit,
                    direction: w_out,
                },
                weight,
            ))
        }
        MicrolensModel::Thin => {
            // Ideal lens at the rear principal plane of the thick lens, so the sensor stays in focus.
            let z_lens = placed.front_z_mm + mla.thickness_mm * (1.0 - 1.0 / mla.n);
            let q = DVec3::new(centre.x + local.x, centre.y + local.y, z_lens);
            let v = q - p;
            let r2 = v.length_squared();
            let w = v / r2.sqrt();
            let weight = area * w.z * w.z / r2;
            // Slopes per unit of travel toward −z.
            let s_in = DVec2::new(w.x, w.y) / -w.z;
            let s_out = s_in - local / mla.f_m_mm;
            let dir = DVec3::new(s_out.x, s_out.y, -1.0).normalize();
            Ok((
                Ray {
                    origin: q,
                    direction: dir,
                },
                weight,
            ))
        }
    }
}
