//! Paraxial (first-order) analysis by y–nu traces over the surface list of a [`LensState`].
//!
//! A paraxial ray is `(y, nu)`: height y (mm) and reduced angle `n·u`. Refraction at surface i:
//! `nu' = nu − y·φ_i`, `φ_i = c_i (n_after − n_before)` (the stop and planes have φ = 0; aspheres use
//! their vertex curvature). Transfer over gap i: `y' = y + (t_i / n_i)·nu`. A range of surfaces is one
//! 2×2 matrix [`Abcd`] with determinant 1.
//!
//! Cardinal points follow from the whole-lens matrix M = [[A, B], [C, D]] (first vertex, object
//! side → last vertex, image side), object and image space in air: power φ = −C, EFL = 1/φ,
//! rear focal point at `z_last − A/C`, rear principal plane (H_cam) at `z_last + (1 − A)/C`,
//! front focal point at `D/C`, front principal plane (H_scene) at `(D − 1)/C` (lens frame).
//! The exit pupil is the image of the stop by the surfaces after it, the entrance pupil its image by
//! the surfaces before it (seen from object space).
use std::fmt;
use std::ops::Range;

use serde::Serialize;

use super::error::OpticsError;
use super::lens::{LensState, SurfaceKind};

/// A paraxial system matrix acting on `(y, nu)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Abcd {
    /// ∂y_out/∂y_in.
    pub a: f64,
    /// ∂y_out/∂nu_in (mm).
    pub b: f64,
    /// ∂nu_out/∂y_in (1/mm, = −power).
    pub c: f64,
    /// ∂nu_out/∂nu_in.
    pub d: f64,
}

impl Abcd {
    const IDENTITY: Abcd = Abcd {
        a: 1.0,
        b: 0.0,
        c: 0.0,
        d: 1.0,
    };
    /// `self` applied after `first` (matrix product self · first).
    fn after(self, first: Abcd) -> Abcd {
        Abcd {
            a: self.a * first.a + self.b * first.c,
            b: self.a * first.b + self.b * first.d,
            c: self.c * first.a + self.d * first.c,
            d: self.c * first.b + self.d * first.d,
        }
    }
    /// Applies the matrix to `(y, nu)`.
    pub fn apply(&self, y: f64, nu: f64) -> (f64, f64) {
        (self.a * y + self.b * nu, self.c * y + self.d * nu)
    }
}

/// Optical power φ_i (1/mm) of surface `i` of a state.
pub fn surface_power(state: &LensState, i: usize) -> f64 {
    let s = &state.surfaces[i];
    if s.kind == SurfaceKind::Stop {
        return 0.0;
    }
    s.profile.curvature_per_mm() * (s.n_after - s.n_before)
}

/// Matrix from just before the first surface of `range` (at its vertex) to just after the last one
/// (at its vertex), including the gaps between them but not the gap after the last.
pub fn range_matrix(state: &LensState, range: Range<usize>) -> Abcd {
    let mut m = Abcd::IDENTITY;
    let last = range.end.saturating_sub(1);
    for i in range {
        let r = Abcd {
            a: 1.0,
            b: 0.0,
            c: -surface_power(state, i),
            d: 1.0,
        };
        m = r.after(m);
        if i != last {
            let s = &state.surfaces[i];
            let t = Abcd {
                a: 1.0,
                b: s.thickness_mm / s.n_after,
                c: 0.0,
                d: 1.0,
            };
            m = t.after(m);
        }
    }
    m
}

/// Where the object is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Conjugate {
    /// Object at infinity.
    Infinity,
    /// Axial object point at this lens-frame z (mm, negative: in front of the first vertex).
    ObjectZ(f64),
}

/// First-order data of one lens state (paper notation; see the module docs of `optics` for frames).
///
/// Positions named `*_mm` without `_z` are measured along the axis **from the aperture stop**:
/// `h_cam_mm`, `exit_pupil_mm`, `entrance_pupil_mm` positive toward the sensor, `h_scene_mm`
/// positive toward the scene (Tables A10/A11). Fields ending in `_z_mm` are lens-frame z.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FirstOrder {
    /// Effective focal length f_M (mm).
    pub efl_mm: f64,
    /// Back focal length: last vertex → rear focal point (mm, + toward the sensor).
    pub bfl_mm: f64,
    /// Front focal length: front focal point → first vertex (mm, + when the point is in front).
    pub ffl_mm: f64,
    /// Camera-side principal plane H_cam from the stop, + toward the sensor.
    pub h_cam_mm: f64,
    /// Scene-side principal plane H_scene from the stop, + toward the scene.
    pub h_scene_mm: f64,
    /// Exit pupil from the stop, + toward the sensor.
    pub exit_pupil_mm: f64,
    /// Exit pupil radius (mm, unsigned).
    pub exit_pupil_radius_mm: f64,
    /// Entrance pupil from the stop, + toward the sensor.
    pub entrance_pupil_mm: f64,
    /// Entrance pupil radius (mm, unsigned).
    pub entrance_pupil_radius_mm: f64,
    /// X: exit pupil − H_cam (paper's X, + when the exit pupil is on the sensor side of H_cam).
    pub x_mm: f64,
    /// f-number at infinity: EFL / (2 · entrance pupil radius).
    pub f_number: f64,
    /// Working f-number at the conjugate: 1 / (2 n' |u'|) of the marginal ray (= `f_number` at ∞).
    pub working_f_number: f64,
    /// Lateral magnification at the conjugate (0 at infinity).
    pub magnification: f64,
    /// Stop radius (mm).
    pub stop_radius_mm: f64,
    /// Stop → image plane (end of the last gap), mm (the paper's "Aperture-Sensor Dist").
    pub stop_to_image_plane_mm: f64,
    /// Paraxial image of the conjugate, lens-frame z (mm); `None` if at infinity.
    pub image_z_mm: Option<f64>,
    /// Image plane (end of the last gap), lens-frame z (mm).
    pub image_plane_z_mm: f64,
    /// Aperture stop, lens-frame z (mm).
    pub stop_z_mm: f64,
    /// H_cam, lens-frame z (mm).
    pub h_cam_z_mm: f64,
    /// H_scene, lens-frame z (mm).
    pub h_scene_z_mm: f64,
    /// Exit pupil, lens-frame z (mm).
    pub exit_pupil_z_mm: f64,
    /// Entrance pupil, lens-frame z (mm).
    pub entrance_pupil_z_mm: f64,
    /// Rear focal point, lens-frame z (mm).
    pub rear_focal_z_mm: f64,
    /// Front focal point, lens-frame z (mm).
    pub front_focal_z_mm: f64,
}

fn fo_err(state: &LensState, reason: &str) -> OpticsError {
    OpticsError::FirstOrder {
        lens: state.lens_name.clone(),
        reason: reason.to_string(),
    }
}

/// Paraxial image of an axial object at lens-frame `object_z_mm`: returns (image z, u_in, u_out) for
/// a ray leaving the object with unit angle.
pub fn paraxial_image_z(state: &LensState, object_z_mm: f64) -> Option<(f64, f64, f64)> {
    let m = range_matrix(state, 0..state.len());
    let u0 = 1.0;
    let y1 = -object_z_mm * u0;
    let (yk, nuk) = m.apply(y1, u0);
    let n_img = state.surfaces.last()?.n_after;
    let uk = nuk / n_img;
    if uk == 0.0 {
        return None;
    }
    Some((state.last_vertex_z_mm() - yk / uk, u0, uk))
}

impl FirstOrder {
    /// First-order data at `conjugate` (object space and image space assumed to be air).
    pub fn compute(state: &LensState, conjugate: Conjugate) -> Result<FirstOrder, OpticsError> {
        let n = state.len();
        let k = state.stop_index;
        let z_last = state.last_vertex_z_mm();
        let z_stop = state.stop_z_mm();
        let m = range_matrix(state, 0..n);
        if m.c.abs() < 1e-15 {
            return Err(fo_err(state, "afocal system (zero power)"));
        }
        let efl = -1.0 / m.c;
        let rear_f = z_last - m.a / m.c;
        let h_cam_z = z_last + (1.0 - m.a) / m.c;
        let front_f = m.d / m.c;
        let h_scene_z = (m.d - 1.0) / m.c;

        // Exit pupil: image of the stop through surfaces k+1..n (from the stop plane).
        let rear = if k + 1 < n {
            // include the gap after the stop
            let t = Abcd {
                a: 1.0,
                b: state.surfaces[k].thickness_mm / state.surfaces[k].n_after,
                c: 0.0,
                d: 1.0,
            };
            range_matrix(state, k + 1..n).after(t)
        } else {
            Abcd::IDENTITY
        };
        if rear.d.abs() < 1e-15 {
            return Err(fo_err(state, "exit pupil at infinity"));
        }
        let n_img = state.surfaces[n - 1].n_after;
        let xp_z = z_stop + (state.surfaces[k].z_mm - z_stop) // = z_stop
            + if k + 1 < n { z_last - z_stop } else { 0.0 }
            - n_img * rear.b / rear.d;
        let r_stop = state.surfaces[k].semi_diameter_mm;
        let xp_r = r_stop / rear.d.abs();

        // Entrance pupil: stop imaged back through surfaces 0..k (from the first vertex, object space).
        let front = if k > 0 {
            let t = Abcd {
                a: 1.0,
                b: state.surfaces[k - 1].thickness_mm / state.surfaces[k - 1].n_after,
                c: 0.0,
                d: 1.0,
            };
            t.after(range_matrix(state, 0..k))
        } else {
            Abcd::IDENTITY
        };
        if front.a.abs() < 1e-15 {
            return Err(fo_err(state, "entrance pupil at infinity"));
        }
        let ep_z = front.b / front.a;
        let ep_r = r_stop / front.a.abs();
        let f_number = efl.abs() / (2.0 * ep_r);

        let (image_z, working, mag) = match conjugate {
            Conjugate::Infinity => (None, f_number, 0.0),
            Conjugate::ObjectZ(zo) => {
                let (zi, u0, uk) = paraxial_image_z(state, zo)
                    .ok_or_else(|| fo_err(state, "object is at the front focal point"))?;
                // marginal ray from the object through the entrance-pupil rim
                let u_m = ep_r / (ep_z - zo);
                let up_m = uk / u0 * u_m;
                (
                    Some(zi),
                    1.0 / (2.0 * n_img * up_m.abs()),
                    u0 / (n_img * uk),
                )
            }
        };
        let h_cam_mm = h_cam_z - z_stop;
        let exit_pupil_mm = xp_z - z_stop;
        Ok(FirstOrder {
            efl_mm: efl,
            bfl_mm: rear_f - z_last,
            ffl_mm: -front_f,
            h_cam_mm,
            h_scene_mm: z_stop - h_scene_z,
            exit_pupil_mm,
            exit_pupil_radius_mm: xp_r,
            entrance_pupil_mm: ep_z - z_stop,
            entrance_pupil_radius_mm: ep_r,
            x_mm: exit_pupil_mm - h_cam_mm,
            f_number,
            working_f_number: working,
            magnification: mag,
            stop_radius_mm: r_stop,
            stop_to_image_plane_mm: state.image_plane_z_mm() - z_stop,
            image_z_mm: image_z,
            image_plane_z_mm: state.image_plane_z_mm(),
            stop_z_mm: z_stop,
            h_cam_z_mm: h_cam_z,
            h_scene_z_mm: h_scene_z,
            exit_pupil_z_mm: xp_z,
            entrance_pupil_z_mm: ep_z,
            rear_focal_z_mm: rear_f,
            front_focal_z_mm: front_f,
        })
    }
}

impl fmt::Display for FirstOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rows: [(&str, f64, &str); 16] = [
            ("EFL f_M", self.efl_mm, "mm"),
            ("BFL (last vertex → F')", self.bfl_mm, "mm"),
            ("FFL (F → first vertex)", self.ffl_mm, "mm"),
            ("H_cam (from stop, + sensor)", self.h_cam_mm, "mm"),
            ("H_scene (from stop, + scene)", self.h_scene_mm, "mm"),
            ("exit pupil (from stop, + sensor)", self.exit_pupil_mm, "mm"),
            ("exit pupil radius", self.exit_pupil_radius_mm, "mm"),
            (
                "entrance pupil (from stop, + sensor)",
                self.entrance_pupil_mm,
                "mm",
            ),
            ("entrance pupil radius", self.entrance_pupil_radius_mm, "mm"),
            ("X = exit pupil − H_cam", self.x_mm, "mm"),
            ("X / f_M", self.x_mm / self.efl_mm, ""),
            ("f-number (∞)", self.f_number, ""),
            ("working f-number", self.working_f_number, ""),
            ("magnification", self.magnification, ""),
            ("stop radius", self.stop_radius_mm, "mm"),
            ("stop → image plane", self.stop_to_image_plane_mm, "mm"),
        ];
        for (name, v, unit) in rows {
            writeln!(f, "{name:<38} {v:>14.6} {unit}")?;
        }
        if let Some(zi) = self.image_z_mm {
            writeln!(
                f,
                "{:<38} {:>14.6} mm",
                "paraxial image − image plane",
                zi - self.image_plane_z_mm
            )?;
        }
        Ok(())
    }
}
