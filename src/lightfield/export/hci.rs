//! The HCI 4D light-field benchmark layout (Honauer et al. 2016), as its `file_io.py` reads it:
//!
//! - `parameters.cfg`: `[intrinsics]` image_resolution_x_px, image_resolution_y_px,
//!   focal_length_mm, sensor_size_mm, fstop; `[extrinsics]` num_cams_x, num_cams_y, baseline_mm,
//!   focus_distance_m, center_cam_x_m, center_cam_y_m, center_cam_z_m, center_cam_rx_rad,
//!   center_cam_ry_rad, center_cam_rz_rad; `[meta]` disp_min, disp_max, frustum_disp_min,
//!   frustum_disp_max, depth_map_scale, scene, category, date, version, authors, contact.
//! - `input_Cam000.png` … one 8-bit sRGB PNG per view, row-major (`index = t·num_cams_x + s`,
//!   `s` the view column toward the photographer's right, `t` the view row downward; upright, see
//!   [`super`]).
//! - `gt_disp_lowres.pfm`, `gt_depth_lowres.pfm` of the centre view ([`super::pfm`]): the
//!   disparity in view pixels per view step — the exact-ray shift S_exact(o)
//!   ([`crate::lightfield::exact_disparity`], default) or the paper's Eq. 6 S(o) — and the depth o
//!   in **metres** from H_scene (the unit of `focus_distance_m`: the benchmark toolkit's
//!   `depth2disp` combines the depth map with `focus_distance_m` directly).
//! - **Background** (no object hit; the renderer's background lies at infinity): disparity
//!   S(∞) (S_exact(∞) with the exact model); depth a finite far value Z_far, the distance whose
//!   disparity differs from that of infinity by [`BACKGROUND_DISP_TOL_PX`] by Eq. 6 and by the
//!   toolkit's own depth→disparity formula (the larger of the two). Not +∞: the toolkit's MSE and
//!   Q25 mask non-finite ground truth but its BadPix does not (|algo − ∞| > t counts every
//!   background pixel as bad, NaN counts as good), and the benchmark's own scenes have finite
//!   ground truth everywhere. `mask_objects_lowres.png` (8-bit, 255 = an object, 0 = background)
//!   marks which pixels carry a rendered depth, for evaluations that want to leave the
//!   background out.
//!
//! **Equivalent camera array of an SPC** (derived in the README): every view is a pinhole camera
//! in the main lens's principal plane with image distance d (H_cam → MLA) and one pixel per
//! microlens (pitch d_ML), so `focal_length_mm = d` and `sensor_size_mm = max(n_i, n_j)·d_ML`;
//! neighbouring views are sub-apertures `baseline_mm = s_px·d/f_m` apart. HCI's conversion
//! `disp = baseline·f_px·(1/Z − 1/Z_f)` with `f_px = focal_length_mm·max(res)/sensor_size_mm` then
//! reproduces Eq. 9 (the exit pupil ignored, X = 0); the PFM holds S_exact (or Eq. 6).
use std::path::Path;

use super::{pfm, rgb8, upright, white_point, write_png_rgb8, write_text};
use crate::camera::Camera;
use crate::lightfield::exact_disparity::{
    depth_range_mm, exact_disparity_field, DisparityModel, ExactShiftTable,
};
use crate::lightfield::{depth::disparity_field, LightField, LightFieldError, PlanarImage};
use crate::model::{refocus::shift_px, SpcParams};

/// Disparity difference (px) between the background's finite far depth and infinity: a tenth
/// of the benchmark's finest BadPix threshold (0.01 px).
pub const BACKGROUND_DISP_TOL_PX: f64 = 1e-3;

/// The exact-ray disparity's camera and sampling (see [`crate::lightfield::exact_disparity`]).
#[derive(Debug, Clone)]
pub struct ExactSpec {
    /// The camera traced.
    pub camera: Camera,
    /// Pupil grid of the truth.
    pub rays_across: u32,
    /// Nodes of the table.
    pub nodes: usize,
}

/// What the HCI parameters need of the camera.
#[derive(Debug, Clone)]
pub struct HciCamera {
    /// The paper's model parameters.
    pub params: SpcParams,
    /// f-number of the main lens.
    pub f_number: f64,
    /// Focus distance from H_scene (mm), `None` at infinity.
    pub focus_mm: Option<f64>,
    /// Scene name for `[meta] scene`.
    pub scene: String,
    /// The exact-ray disparity (`None`: Eq. 6).
    pub exact: Option<ExactSpec>,
}

/// The background's finite far depth Z_far (mm, see the module docs) for a light field of
/// `n_i × n_j` views.
pub fn background_depth_mm(p: &SpcParams, n_i: usize, n_j: usize) -> Result<f64, LightFieldError> {
    let s = |o: f64| shift_px(p, o).map_err(|e| LightFieldError::param("camera", e.to_string()));
    // Eq. 6: S(o) − S(∞) → c/o for large o
    let o_ref = 1e9;
    let c_eq6 = (s(o_ref)? - s(f64::INFINITY)?).abs() * o_ref;
    // the toolkit: disp = b·f_px·(1/Z − 1/Z_f), so disp(Z) − disp(∞) = b·f_px/Z
    let (f, sensor, b) = equivalent_array(p, n_i, n_j);
    let c_hci = b * f * n_i.max(n_j) as f64 / sensor;
    Ok(c_eq6.max(c_hci) / BACKGROUND_DISP_TOL_PX)
}

/// The equivalent camera array: (focal_length_mm, sensor_size_mm, baseline_mm).
pub fn equivalent_array(p: &SpcParams, n_i: usize, n_j: usize) -> (f64, f64, f64) {
    (
        p.d_mm,
        n_i.max(n_j) as f64 * p.d_ml_mm,
        p.s_px_mm * p.d_mm / p.f_m_mm,
    )
}

/// The `parameters.cfg` text (see the module docs for the keys).
pub fn parameters_cfg(
    cam: &HciCamera,
    shape: (usize, usize, usize, usize),
    disp_range: (f64, f64),
    date: &str,
) -> String {
    let (n_i, n_j, n_k, n_l) = shape;
    let (f, sensor, b) = equivalent_array(&cam.params, n_i, n_j);
    let focus_m = cam.focus_mm.map_or(f64::INFINITY, |o| o / 1000.0);
    format!(
        "[intrinsics]\n\
         image_resolution_x_px = {n_i}\n\
         image_resolution_y_px = {n_j}\n\
         focal_length_mm = {f}\n\
         sensor_size_mm = {sensor}\n\
         fstop = {}\n\
         \n\
         [extrinsics]\n\
         num_cams_x = {n_k}\n\
         num_cams_y = {n_l}\n\
         baseline_mm = {b}\n\
         focus_distance_m = {focus_m}\n\
         center_cam_x_m = 0.0\n\
         center_cam_y_m = 0.0\n\
         center_cam_z_m = 0.0\n\
         center_cam_rx_rad = 0.0\n\
         center_cam_ry_rad = 0.0\n\
         center_cam_rz_rad = 0.0\n\
         \n\
         [meta]\n\
         disp_min = {}\n\
         disp_max = {}\n\
         frustum_disp_min = {}\n\
         frustum_disp_max = {}\n\
         depth_map_scale = 1.0\n\
         scene = {}\n\
         category = plenosim\n\
         date = {date}\n\
         version = plenosim {}\n\
         authors = plenosim\n\
         contact = none\n",
        cam.f_number,
        disp_range.0,
        disp_range.1,
        disp_range.0,
        disp_range.1,
        cam.scene,
        env!("CARGO_PKG_VERSION"),
    )
}

/// Today's date (UTC) as `YYYY-MM-DD`.
pub fn today() -> String {
    let days = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() / 86_400) as i64;
    // civil from days (Howard Hinnant's algorithm)
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// What [`export`] wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct HciReport {
    /// Views written.
    pub views: usize,
    /// View size (px).
    pub width: usize,
    /// View size (px).
    pub height: usize,
    /// Finite disparity range of the centre view (px).
    pub disp_range: (f64, f64),
    /// Whether ground truth was written (a depth light field was given).
    pub ground_truth: bool,
    /// The disparity written.
    pub disparity: DisparityModel,
    /// The exact-ray table (with its nodes and interpolation error).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exact: Option<ExactShiftTable>,
    /// Depth written for the background (m), when there is background.
    pub background_depth_m: Option<f64>,
    /// Centre-view pixels of background.
    pub background_pixels: usize,
}

/// Writes the HCI layout into `dir` from a light field (and its depth light field, for the ground
/// truth).
pub fn export(
    lf: &LightField,
    depth: Option<&LightField>,
    cam: &HciCamera,
    dir: &Path,
) -> Result<HciReport, LightFieldError> {
    super::ensure_dir(dir)?;
    let up = upright(lf);
    let (ni, nj, nk, nl) = (up.n_i(), up.n_j(), up.n_k(), up.n_l());
    let (kc, lc) = up.centre_view();
    let centre = up.view_image(kc, lc);
    let scale = 1.0 / white_point(&centre.luminance().data);
    let mut disp_range = (f64::NAN, f64::NAN);
    let mut ground_truth = false;
    let mut exact = None;
    let mut background_depth_m = None;
    let mut background_pixels = 0;
    if let Some(depth) = depth {
        if (depth.n_i(), depth.n_j(), depth.n_k(), depth.n_l()) != (ni, nj, nk, nl) {
            return Err(LightFieldError::shape(
                "depth light field",
                format!(
                    "shape {}×{}×{}×{} differs from the light field's {ni}×{nj}×{nk}×{nl}",
                    depth.n_i(),
                    depth.n_j(),
                    depth.n_k(),
                    depth.n_l()
                ),
            ));
        }
        let d_up = upright(depth);
        let o: Vec<f32> = d_up
            .view(0, kc, lc)
            .iter()
            .map(|&z| if z.is_finite() { z } else { f32::INFINITY })
            .collect();
        let depth_view = LightField::new(ni, nj, 1, 1, 1, o.clone())?;
        let disp = match &cam.exact {
            None => disparity_field(&depth_view, &cam.params)?,
            Some(spec) => {
                let range = depth_range_mm(&o).ok_or_else(|| {
                    LightFieldError::param(
                        "depth light field",
                        "the centre view has no finite depth to trace the exact disparity at",
                    )
                })?;
                let table =
                    ExactShiftTable::new(&spec.camera, range, spec.nodes, spec.rays_across, nk)?;
                let d = exact_disparity_field(&depth_view, &table)?;
                exact = Some(table);
                d
            }
        };
        let disp = disp.data().to_vec();
        let finite = disp.iter().filter(|v| v.is_finite()).map(|&v| f64::from(v));
        disp_range = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        background_pixels = o.iter().filter(|z| **z == f32::INFINITY).count();
        let far_mm = background_depth_mm(&cam.params, ni, nj)?;
        if background_pixels > 0 {
            background_depth_m = Some(far_mm / 1000.0);
        }
        let depth_m: Vec<f32> = o
            .iter()
            .map(|&z| {
                if z == f32::INFINITY {
                    (far_mm / 1000.0) as f32
                } else {
                    z / 1000.0
                }
            })
            .collect();
        let mask: Vec<u8> = o
            .iter()
            .map(|&z| if z == f32::INFINITY { 0 } else { 255 })
            .collect();
        pfm::write(&dir.join("gt_disp_lowres.pfm"), ni, nj, &disp)?;
        pfm::write(&dir.join("gt_depth_lowres.pfm"), ni, nj, &depth_m)?;
        let mask_path = dir.join("mask_objects_lowres.png");
        crate::fsutil::write_png(
            &mask_path,
            (ni as u32, nj as u32),
            image::ExtendedColorType::L8,
            &mask,
        )
        .map_err(|e| LightFieldError::file(&mask_path, e))?;
        ground_truth = true;
    }
    for t in 0..nl {
        for s in 0..nk {
            let img: PlanarImage = up.view_image(s, t);
            let path = dir.join(format!("input_Cam{:03}.png", t * nk + s));
            write_png_rgb8(&path, (ni, nj), &rgb8(&img, scale))?;
        }
    }
    // the parameters last: their presence means the export is complete
    write_text(
        &dir.join("parameters.cfg"),
        &parameters_cfg(cam, (ni, nj, nk, nl), disp_range, &today()),
    )?;
    Ok(HciReport {
        views: nk * nl,
        width: ni,
        height: nj,
        disp_range,
        ground_truth,
        disparity: if cam.exact.is_some() {
            DisparityModel::Exact
        } else {
            DisparityModel::Model
        },
        exact,
        background_depth_m,
        background_pixels,
    })
}
