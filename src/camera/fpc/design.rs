//! FPC design assistant: Keplerian or Galilean focused plenoptic camera for a lens and an object
//! range (after the design constraints of Michels & Koch 2021 and Perwass & Wietzke 2012).
//!
//! Given the main lens (focused at `focus`, default the dioptric middle 2·near·far / (near + far)),
//! the sensor, the microlens count and the object range [near, far] (mm from H_scene):
//! 1. The micro-image centre (MIC) pitch is p whole pixels, p = ⌊sensor width / microlenses⌋.
//! 2. Visibility: the nearest virtual depth of the range is v_lo, the larger of the smallest v at
//!    which every point is seen by two micro-images and the total covering plane (every point seen
//!    by a lens of each type), from the lattice ([`super::covering_virtual_depths`]; 2 for a
//!    hexagonal lattice with 1 or 3 types).
//! 3. The MLA goes where the end of the range closest to it has v = v_lo: behind the image of
//!    `near` (Keplerian) or in front of the image of `far` (Galilean), by v_lo · B. "Image" is
//!    the **real-ray focus** of the object point (least mean squared ray height of the bundle over
//!    the whole pupil, as `camera truth`'s `virtual_depth_exact`) unless the request asks for the
//!    paraxial one (`--paraxial`): at f/2.8 the Batis's spherical aberration moves the focus of
//!    400 mm 0.24 mm toward the lens, 0.14 B, so a paraxial table's v = 2 is 2.14 for real rays.
//!    Every virtual depth and object distance of the table then refers to those images; the
//!    table also gives both kinds of v at near and far.
//! 4. B from the f-number match against the **exit pupil**: the chief-ray cone from the exit pupil
//!    (radius r_xp, a_xp in front of the MLA) through a microlens centre fills exactly one MIC cell,
//!    2 r_xp · B / a_xp = p · s_px, so B = p · s_px · a_xp / (2 r_xp); the pitch follows from
//!    d_ML · (1 + B / a_xp) = p · s_px. Steps 3–4 are iterated (a_xp depends on B).
//! 5. The other end of the range then has v_hi; the sensor allows at most v_max = p / δ_min (the
//!    neighbour disparity ≈ p / v pixels must stay ≥ δ_min, 1 px): a longer range is refused.
//! 6. Lens types split [1 / v_hi, 1 / v_lo] into equal parts (blur is linear in 1 / v); type t
//!    is sharp at the centre w_t of its part: f_t = B / (1 + w_t) (Keplerian) or B / (1 − w_t)
//!    (Galilean). Type 0 covers the smallest virtual depths.
//! 7. The sensor sits B behind the microlenses' rear principal plane (MLA back face → sensor
//!    = B − t / n).
use std::fmt;

use serde::Serialize;

use super::covering_virtual_depths;
use super::truth::real_ray_focus_of;
use crate::camera::config::{CameraFile, FocusSetting, LensSetting, MlaSetting, SensorSetting};
use crate::camera::design::DesignBase;
use crate::camera::kind::CameraKind;
use crate::camera::mla::{Lattice, MicrolensModel, Mla};
use crate::camera::sensor::Sensor;
use crate::camera::CameraError;
use crate::optics::paraxial::paraxial_image_z;
use crate::optics::trace::trace;
use crate::optics::{Direction, FirstOrder, Lens, LensState, Ray, TraceOutcome};
use glam::DVec3;

/// Wavelength of the Airy radius in the design table, mm (550 nm).
pub const AIRY_WAVELENGTH_MM: f64 = 550e-6;

/// Inputs of the FPC design assistant: the common ones ([`DesignBase`], reached through `Deref`)
/// and the FPC's own.
#[derive(Debug, Clone)]
pub struct FpcDesignRequest {
    /// Lens, stop, sensor and array.
    pub base: DesignBase,
    /// Keplerian or Galilean.
    pub kind: CameraKind,
    /// Main-lens focus distance from H_scene (mm); `None`: 2·near·far / (near + far).
    pub focus_mm: Option<f64>,
    /// Nearest object distance from H_scene, mm.
    pub near_mm: f64,
    /// Farthest object distance from H_scene, mm.
    pub far_mm: f64,
    /// Lens types: 1 or 3.
    pub lens_types: u32,
    /// Lattice (hexagonal by default).
    pub lattice: Lattice,
    /// Smallest neighbour disparity (px) the depth estimation must resolve (sets v_max).
    pub min_disparity_px: f64,
    /// Place the MLA from the paraxial images of the range's ends instead of their real-ray
    /// foci (module docs, step 3).
    pub paraxial: bool,
}

impl FpcDesignRequest {
    /// A request with defaults: hexagonal lattice, 1 lens type, 0.1 mm thick array of n = 1.5,
    /// δ_min = 1 px, real-ray placement.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        lens_file: std::path::PathBuf,
        lens: Lens,
        kind: CameraKind,
        near_mm: f64,
        far_mm: f64,
        sensor: Sensor,
        microlenses: u32,
    ) -> Self {
        Self {
            base: DesignBase::new(lens_file, lens, sensor, microlenses),
            kind,
            focus_mm: None,
            near_mm,
            far_mm,
            lens_types: 1,
            lattice: Lattice::Hexagonal,
            min_disparity_px: 1.0,
            paraxial: false,
        }
    }
}

impl std::ops::Deref for FpcDesignRequest {
    type Target = DesignBase;
    fn deref(&self) -> &DesignBase {
        &self.base
    }
}

impl std::ops::DerefMut for FpcDesignRequest {
    fn deref_mut(&mut self) -> &mut DesignBase {
        &mut self.base
    }
}

/// Where the design puts the main-lens images of object points (module docs, step 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImageModel {
    /// The paraxial image (the lens state's ABCD matrix).
    Paraxial,
    /// The real-ray focus: the plane of least mean squared ray height of the bundle over the
    /// whole pupil ([`super::truth::real_ray_focus`], `camera truth`'s `virtual_depth_exact`).
    RealRay,
}

impl ImageModel {
    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            ImageModel::Paraxial => "paraxial",
            ImageModel::RealRay => "real-ray",
        }
    }
}

/// One lens type's row of the design table.
#[derive(Debug, Clone, Serialize)]
pub struct LensTypeRow {
    /// Type index.
    pub lens_type: usize,
    /// Focal length f_t, mm.
    pub f_m_mm: f64,
    /// Virtual depth at which it is sharp.
    pub v_focus: f64,
    /// Virtual-depth range it covers (near end, far end of its part of [v_lo, v_hi]).
    pub v_range: [f64; 2],
    /// Object distances of that range (mm from H_scene; the order follows `v_range`).
    pub object_range_mm: [f64; 2],
    /// Blur-disc diameter at the ends of its range, px.
    pub blur_at_range_ends_px: f64,
}

/// The designed FPC and its table.
#[derive(Debug, Clone, Serialize)]
pub struct FpcDesign {
    /// The camera file to write.
    pub file: CameraFile,
    /// Kind.
    pub kind: CameraKind,
    /// First-order data of the focused main lens.
    pub first_order: FirstOrder,
    /// Focus distance from H_scene, mm.
    pub focus_mm: f64,
    /// Object range, mm from H_scene.
    pub object_range_mm: [f64; 2],
    /// B: microlens rear principal plane → sensor, mm.
    pub b_mm: f64,
    /// a_xp: exit pupil → microlens front principal plane, mm.
    pub a_xp_mm: f64,
    /// d: H_cam → MLA front principal plane, mm.
    pub d_mm: f64,
    /// MIC pitch in pixels.
    pub pixels_per_microlens: u32,
    /// Microlens pitch, mm.
    pub d_ml_mm: f64,
    /// Virtual depth at `near` and at `far` (of the images of `image_model`).
    pub v_near_far: [f64; 2],
    /// Which images the table's virtual depths and object distances use (`real-ray` unless the
    /// request asked for `paraxial`).
    pub image_model: ImageModel,
    /// Virtual depth of the paraxial images of `near` and `far` with this MLA placement.
    pub v_near_far_paraxial: [f64; 2],
    /// Virtual depth of the real-ray foci of `near` and `far` with this MLA placement (what
    /// `camera truth` reports as `virtual_depth_exact`).
    pub v_near_far_real_ray: [f64; 2],
    /// Largest virtual depth the sensor allows (p / δ_min).
    pub v_max_sensor: f64,
    /// Smallest v at which every point is seen by two micro-images.
    pub v_two_views: f64,
    /// Total covering plane: smallest v at which every point is seen by a lens of every type.
    pub v_total_covering: f64,
    /// Object distance of the total covering plane, mm from H_scene (`None`: beyond infinity).
    pub total_covering_object_mm: Option<f64>,
    /// Per lens type.
    pub lens_type_rows: Vec<LensTypeRow>,
    /// Lateral resolution on the object (mm per sample of a total-focus image) at near, far.
    pub lateral_resolution_mm: [f64; 2],
    /// Lateral resolution on the sensor side: 1 / v at near, far (fraction of the sensor's).
    pub resolution_fraction: [f64; 2],
    /// Microlens image-side f-number B / D.
    pub microlens_f_number: f64,
    /// f-number match error against the exit pupil: (chief-ray micro-image diameter) / (MIC pitch) − 1.
    pub pupil_match_error: f64,
    /// The same error of a design matched against the principal plane H_cam (a = d, r = f_M / 2N)
    /// instead, evaluated with the real exit pupil.
    pub pupil_match_error_principal_plane: f64,
    /// Real rays: tan of the half-angle of the cone the main lens sends to the axial point of the
    /// MLA (front principal plane), from a reverse trace (the paraxial value is r_xp / a_xp).
    pub tan_u_real_ray: f64,
    /// The f-number match error with that real cone: 2 B · tan u / (MIC pitch) − 1 (the white
    /// micro-image's diameter over its pitch, minus one).
    pub pupil_match_error_real_ray: f64,
    /// Airy radius 1.22 λ · B / D at 550 nm, µm.
    pub airy_radius_um: f64,
    /// Pixel size, µm.
    pub pixel_um: f64,
}

fn invalid(field: &str, reason: impl Into<String>) -> CameraError {
    CameraError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// tan of the half-angle of the real cone reaching the axial point at lens-frame `z_mm` through the
/// main lens: the largest slope whose reverse-traced ray passes every aperture (bisection from
/// the paraxial slope `tan_u_paraxial`, averaged over four azimuths).
fn real_cone_tan_u(state: &LensState, z_mm: f64, tan_u_paraxial: f64) -> Result<f64, CameraError> {
    let passes = |t: f64, phi: f64| {
        let dir = DVec3::new(t * phi.cos(), t * phi.sin(), -1.0).normalize();
        matches!(
            trace(
                state,
                Ray::new(DVec3::new(0.0, 0.0, z_mm), dir),
                Direction::Reverse
            ),
            TraceOutcome::Passed(_)
        )
    };
    let mut sum = 0.0;
    for q in 0..4 {
        let phi = std::f64::consts::FRAC_PI_2 * f64::from(q);
        let (mut lo, mut hi) = (0.0, 2.0 * tan_u_paraxial);
        if !passes(lo, phi) || passes(hi, phi) {
            return Err(invalid(
                "depth_range_mm",
                "the real cone at the MLA centre could not be bracketed (axis blocked or no aperture)",
            ));
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if passes(mid, phi) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        sum += 0.5 * (lo + hi);
    }
    Ok(sum / 4.0)
}

/// Runs the FPC design assistant (module docs).
pub fn design_fpc(req: &FpcDesignRequest) -> Result<FpcDesign, CameraError> {
    if !req.kind.is_fpc() {
        return Err(invalid(
            "kind",
            "design_fpc designs fpc-keplerian or fpc-galilean cameras",
        ));
    }
    let (near, far) = (req.near_mm, req.far_mm);
    if !(near.is_finite() && far.is_finite() && near > 0.0 && far > near) {
        return Err(invalid(
            "depth_range_mm",
            format!("need 0 < NEAR < FAR, finite; got {near}:{far}"),
        ));
    }
    if req.lens_types != 1 && req.lens_types != 3 {
        return Err(invalid(
            "lens_types",
            format!("must be 1 or 3, got {}", req.lens_types),
        ));
    }
    let p = req.mic_pitch_px(5, "an FPC")?;
    let focus_mm = req.focus_mm.unwrap_or(2.0 * near * far / (near + far));
    let f_number = req.resolved_f_number();
    let (state, fo) = req.prepare(FocusSetting::Distance(focus_mm))?;
    let f = fo.efl_mm;
    if near <= f {
        return Err(invalid(
            "depth_range_mm",
            format!("NEAR = {near} mm is within the focal length f_M = {f:.3} mm: no real image"),
        ));
    }
    let image_model = if req.paraxial {
        ImageModel::Paraxial
    } else {
        ImageModel::RealRay
    };
    let paraxial_z = |o: f64| -> Result<f64, CameraError> {
        paraxial_image_z(&state, fo.h_scene_z_mm - o)
            .map(|(z, _, _)| z)
            .ok_or_else(|| invalid("depth_range_mm", format!("{o} mm has no paraxial image")))
    };
    let real_z = |o: f64| -> Result<f64, CameraError> {
        real_ray_focus_of(&state, &fo, o)
            .map(|(z, _, _)| z)
            .map_err(|e| invalid("depth_range_mm", format!("real-ray focus: {e}")))
    };
    let image_z = |o: f64| match image_model {
        ImageModel::Paraxial => paraxial_z(o),
        ImageModel::RealRay => real_z(o),
    };
    let (z_near, z_far) = (image_z(near)?, image_z(far)?);
    let paraxial_object = |z: f64| -> Option<f64> {
        let i = z - fo.h_cam_z_mm;
        (i > f).then(|| f * i / (i - f))
    };
    // The object whose image (of `image_model`) lies at z: the paraxial Gaussian inverse, then
    // (real rays) fixed-point steps on the real-minus-paraxial focus shift, which varies slowly
    // with o (spherical aberration), so a few steps reach 1e-9 mm.
    let object_of_image_z = |z: f64| -> Option<f64> {
        let mut o = paraxial_object(z)?;
        if image_model == ImageModel::Paraxial {
            return Some(o);
        }
        for _ in 0..30 {
            let shift = real_z(o).ok()? - paraxial_z(o).ok()?;
            let next = paraxial_object(z - shift)?;
            if (next - o).abs() < 1e-9 * o {
                return Some(next);
            }
            o = next;
        }
        Some(o)
    };
    let s = req.kind.image_side();
    // Lattice coverage (independent of scale).
    let probe = Mla {
        lattice: req.lattice,
        count_x: 13,
        count_y: 14,
        d_ml_mm: 1.0,
        diameter_mm: 1.0,
        f_m_mm: 10.0,
        thickness_mm: 1.0,
        n: req.mla_n,
        offset_mm: [0.0; 2],
        rotation_rad: 0.0,
        tilt_rad: [0.0; 2],
        model: MicrolensModel::Thick,
        f_m_types_mm: (req.lens_types == 3).then_some([10.0, 11.0, 12.0]),
    };
    let (v_two, v_total) = covering_virtual_depths(&probe);
    let v_lo = v_two.max(v_total);
    let d_mli = f64::from(p) * req.sensor.s_px_mm;
    let r_xp = fo.exit_pupil_radius_mm;
    // Steps 3–4, iterated.
    let mut b = 1.0;
    let mut z_front = 0.0;
    let mut a_xp = 0.0;
    for _ in 0..50 {
        z_front = if s > 0.0 {
            z_near + v_lo * b
        } else {
            z_far - v_lo * b
        };
        a_xp = z_front - fo.exit_pupil_z_mm;
        if a_xp <= 0.0 {
            return Err(invalid(
                "depth_range_mm",
                format!("the MLA would lie in front of the exit pupil (a_xp = {a_xp:.3} mm)"),
            ));
        }
        let b_next = d_mli * a_xp / (2.0 * r_xp);
        if (b_next - b).abs() < 1e-12 {
            b = b_next;
            break;
        }
        b = b_next;
    }
    let k = 1.0 + b / a_xp;
    let d_ml = d_mli / k;
    let v_near = s * (z_front - z_near) / b;
    let v_far = s * (z_front - z_far) / b;
    let v_of_z = |z: f64| s * (z_front - z) / b;
    let v_near_far_paraxial = [v_of_z(paraxial_z(near)?), v_of_z(paraxial_z(far)?)];
    let v_near_far_real_ray = [v_of_z(real_z(near)?), v_of_z(real_z(far)?)];
    let v_hi = v_near.max(v_far);
    let v_max = f64::from(p) / req.min_disparity_px;
    if v_hi > v_max {
        return Err(invalid(
            "depth_range_mm",
            format!(
                "range {near}–{far} mm needs virtual depths {v_lo:.2} ≤ |v| ≤ {v_hi:.2} (|v| ≥ {v_lo:.2} so every point is seen by two micro-images; B = {b:.4} mm from the f-number match at f/{f_number}) but {p} px micro-images allow at most |v| = {v_max:.2} (neighbour disparity ≥ {} px): use fewer microlenses (larger micro-images), a larger f-number or a narrower range",
                req.min_disparity_px
            ),
        ));
    }
    let last_z = state.last_vertex_z_mm();
    if z_front <= last_z {
        return Err(invalid(
            "depth_range_mm",
            format!(
                "the MLA would lie inside the main lens ({:.3} mm before its last vertex)",
                last_z - z_front
            ),
        ));
    }
    let t = req.mla_thickness_mm;
    let n = req.mla_n;
    // Lens types (step 6).
    let (w_lo, w_hi) = (1.0 / v_hi, 1.0 / v_lo);
    let types = req.lens_types as usize;
    let dw = (w_hi - w_lo) / types as f64;
    let mut f_types = [0.0; 3];
    let mut rows = Vec::new();
    for (ty, f_t) in f_types.iter_mut().enumerate().take(types) {
        let w_a = w_hi - dw * ty as f64;
        let w_b = w_a - dw;
        let w_t = 0.5 * (w_a + w_b);
        *f_t = if s > 0.0 {
            b / (1.0 + w_t)
        } else {
            b / (1.0 - w_t)
        };
        let obj = |w: f64| {
            let z = z_front - s * b / w;
            object_of_image_z(z).unwrap_or(f64::INFINITY)
        };
        rows.push(LensTypeRow {
            lens_type: ty,
            f_m_mm: *f_t,
            v_focus: 1.0 / w_t,
            v_range: [1.0 / w_a, 1.0 / w_b],
            object_range_mm: [obj(w_a), obj(w_b)],
            blur_at_range_ends_px: d_ml * 0.5 * dw / req.sensor.s_px_mm,
        });
    }
    let b_back = b - t / n;
    if b_back <= 0.0 {
        return Err(invalid(
            "mla.thickness_mm",
            format!("array too thick ({t} mm) for B = {b:.4} mm: the sensor would lie inside it"),
        ));
    }
    let (count_y, row_px) = match req.lattice {
        Lattice::Rectangular => (req.sensor.height_px / p, f64::from(p)),
        Lattice::Hexagonal => {
            let row = f64::from(p) * 3f64.sqrt() / 2.0;
            ((f64::from(req.sensor.height_px) / row).floor() as u32, row)
        }
    };
    if count_y == 0 {
        return Err(invalid(
            "sensor.height_px",
            format!(
                "{} px are fewer than one micro-image row ({row_px:.1} px)",
                req.sensor.height_px
            ),
        ));
    }
    let count_x = match req.lattice {
        // Odd rows are shifted by half a pitch: one lens fewer keeps them on the sensor.
        Lattice::Hexagonal if count_y > 1 => req.microlenses - 1,
        _ => req.microlenses,
    };
    let mla = Mla {
        lattice: req.lattice,
        count_x,
        count_y,
        d_ml_mm: d_ml,
        diameter_mm: d_ml,
        f_m_mm: f_types[0],
        thickness_mm: t,
        n,
        offset_mm: [0.0; 2],
        rotation_rad: 0.0,
        tilt_rad: [0.0; 2],
        model: MicrolensModel::Thick,
        f_m_types_mm: (types == 3).then_some(f_types),
    };
    mla.validate()?;
    let sensor_z = z_front + t + b_back;
    let file = CameraFile {
        name: format!(
            "{} {}, {near}–{far} mm, {} lens type{}",
            req.lens.name,
            req.kind.name(),
            types,
            if types == 1 { "" } else { "s" }
        ),
        kind: req.kind,
        lens: LensSetting {
            file: req.lens_file.clone(),
            f_number,
            focus: FocusSetting::Distance(focus_mm),
            zoom_mm: req.zoom_mm,
        },
        sensor: SensorSetting {
            width_px: req.sensor.width_px,
            height_px: req.sensor.height_px,
            s_px_mm: req.sensor.s_px_mm,
            stop_to_sensor_mm: sensor_z - state.stop_z_mm(),
        },
        mla: Some(MlaSetting {
            mla,
            mla_to_sensor_mm: b_back,
        }),
    };
    // Derived table entries.
    let lateral = |o: f64, v: f64| req.sensor.s_px_mm * v * (o - f) / f;
    let z_tc = z_front - s * v_total * b;
    let pupil_error = |b: f64, d_ml: f64| 2.0 * r_xp * b / (a_xp * d_ml * (1.0 + b / a_xp)) - 1.0;
    // A principal-plane design: a = d (H_cam → MLA), r = f_M / 2N.
    let d = z_front - fo.h_cam_z_mm;
    let b_pp = d_mli * d / (2.0 * f / (2.0 * f_number));
    let d_ml_pp = d_mli / (1.0 + b_pp / d);
    let tan_u = real_cone_tan_u(&state, z_front, r_xp / a_xp)?;
    Ok(FpcDesign {
        tan_u_real_ray: tan_u,
        pupil_match_error_real_ray: 2.0 * b * tan_u / d_mli - 1.0,
        file,
        kind: req.kind,
        first_order: fo,
        focus_mm,
        object_range_mm: [near, far],
        b_mm: b,
        a_xp_mm: a_xp,
        d_mm: d,
        pixels_per_microlens: p,
        d_ml_mm: d_ml,
        v_near_far: [v_near, v_far],
        image_model,
        v_near_far_paraxial,
        v_near_far_real_ray,
        v_max_sensor: v_max,
        v_two_views: v_two,
        v_total_covering: v_total,
        total_covering_object_mm: object_of_image_z(z_tc),
        lens_type_rows: rows,
        lateral_resolution_mm: [lateral(near, v_near), lateral(far, v_far)],
        resolution_fraction: [1.0 / v_near, 1.0 / v_far],
        microlens_f_number: b / d_ml,
        pupil_match_error: pupil_error(b, d_ml),
        pupil_match_error_principal_plane: pupil_error(b_pp, d_ml_pp),
        airy_radius_um: 1.22 * AIRY_WAVELENGTH_MM * b / d_ml * 1e3,
        pixel_um: req.sensor.s_px_mm * 1e3,
    })
}

impl fmt::Display for FpcDesign {
    /// A table in the layout of the SPC design (Tables A10/A11), with the FPC rows.
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fo = &self.first_order;
        let m = self.file.mla.as_ref().expect("a design has an MLA");
        let mut rows: Vec<(String, String)> = vec![
            ("Kind".into(), self.kind.name().into()),
            ("Focal Length f_M (mm)".into(), format!("{:.3}", fo.efl_mm)),
            (
                "Exit Pupil Radius (mm)".into(),
                format!("{:.3}", fo.exit_pupil_radius_mm),
            ),
            ("X (mm)".into(), format!("{:.3}", fo.x_mm)),
            ("f-number".into(), format!("{:.3}", self.file.lens.f_number)),
            (
                "Focus Distance (mm)".into(),
                format!("{:.1}", self.focus_mm),
            ),
            (
                "Object Range (mm)".into(),
                format!(
                    "{:.1}–{:.1}",
                    self.object_range_mm[0], self.object_range_mm[1]
                ),
            ),
            (
                "ML Pitch (µm)".into(),
                format!("{:.3}", m.mla.d_ml_mm * 1e3),
            ),
            (
                "Lattice".into(),
                format!("{:?}", m.mla.lattice).to_lowercase(),
            ),
            (
                "Microlenses".into(),
                format!("{} × {}", m.mla.count_x, m.mla.count_y),
            ),
            (
                "MIC pitch (px)".into(),
                format!("{}", self.pixels_per_microlens),
            ),
            (
                "B: ML rear principal plane → sensor (mm)".into(),
                format!("{:.4}", self.b_mm),
            ),
            (
                "MLA Thickness (mm)".into(),
                format!("{:.3}", m.mla.thickness_mm),
            ),
            (
                "MLA-Sensor Dist (mm)".into(),
                format!("{:.4}", m.mla_to_sensor_mm),
            ),
            (
                "Aperture-Sensor Dist (mm)".into(),
                format!("{:.3}", self.file.sensor.stop_to_sensor_mm),
            ),
            ("d: H_cam → MLA (mm)".into(), format!("{:.3}", self.d_mm)),
            (
                "a_xp: exit pupil → MLA (mm)".into(),
                format!("{:.3}", self.a_xp_mm),
            ),
            ("Image model".into(), self.image_model.name().into()),
            (
                "Virtual depth at near / far".into(),
                format!("{:.3} / {:.3}", self.v_near_far[0], self.v_near_far[1]),
            ),
            (
                "Virtual depth near / far: paraxial, real rays".into(),
                format!(
                    "{:.3} / {:.3}, {:.3} / {:.3}",
                    self.v_near_far_paraxial[0],
                    self.v_near_far_paraxial[1],
                    self.v_near_far_real_ray[0],
                    self.v_near_far_real_ray[1]
                ),
            ),
            (
                "Max virtual depth (sensor)".into(),
                format!("{:.2}", self.v_max_sensor),
            ),
            (
                "v seen by 2 micro-images".into(),
                format!("{:.3}", self.v_two_views),
            ),
            (
                "Total covering plane v (object mm)".into(),
                format!(
                    "{:.3} ({})",
                    self.v_total_covering,
                    self.total_covering_object_mm
                        .map_or("beyond ∞".into(), |o| format!("{o:.1}"))
                ),
            ),
        ];
        for r in &self.lens_type_rows {
            rows.push((
                format!("Type {} f_m (mm) / sharp at v", r.lens_type),
                format!("{:.4} / {:.3}", r.f_m_mm, r.v_focus),
            ));
            rows.push((
                format!("Type {} v range (object mm)", r.lens_type),
                format!(
                    "{:.3}–{:.3} ({:.1}–{:.1})",
                    r.v_range[0], r.v_range[1], r.object_range_mm[0], r.object_range_mm[1]
                ),
            ));
            rows.push((
                format!("Type {} blur at range ends (px)", r.lens_type),
                format!("{:.2}", r.blur_at_range_ends_px),
            ));
        }
        rows.extend([
            (
                "Lateral resolution near / far (mm)".to_string(),
                format!(
                    "{:.4} / {:.4}",
                    self.lateral_resolution_mm[0], self.lateral_resolution_mm[1]
                ),
            ),
            (
                "Microlens f-number B/D".to_string(),
                format!("{:.3}", self.microlens_f_number),
            ),
            (
                "Pupil-match error (exit pupil)".to_string(),
                format!("{:+.4}", self.pupil_match_error),
            ),
            (
                "Pupil-match error (real cone, tan u)".to_string(),
                format!(
                    "{:+.4} ({:.5})",
                    self.pupil_match_error_real_ray, self.tan_u_real_ray
                ),
            ),
            (
                "Pupil-match error if matched at H_cam".to_string(),
                format!("{:+.4}", self.pupil_match_error_principal_plane),
            ),
            (
                "Airy radius / pixel (µm)".to_string(),
                format!("{:.2} / {:.2}", self.airy_radius_um, self.pixel_um),
            ),
        ]);
        writeln!(out, "| Property | {} |", self.file.name)?;
        writeln!(out, "|---|---:|")?;
        for (k, v) in rows {
            writeln!(out, "| {k} | {v} |")?;
        }
        Ok(())
    }
}
