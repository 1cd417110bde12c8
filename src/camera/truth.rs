//! Exact-ray ground truth of the sub-aperture shift S of a standard plenoptic camera.
//!
//! The paper's Eq. 6 gives S(o) from paraxial optics. [`camera_truth`] measures the same quantity
//! with real rays and no image processing, so a measured shift can be split into optics
//! (S_exact − S_model) and image processing (S_measured − S_exact).
//!
//! # Definition of S_exact
//! 1. A point source at object distance o (mm from H_scene; or at infinity) at object height h
//!    (along +x) emits rays isotropically. It is in fact [`Sampling::sub_points`] points whose
//!    paraxial images spread evenly over one microlens cell around h (offsets e from a 4-D
//!    Kronecker sequence, in antithetic pairs ±e; see `sub_point_offsets`): one point sits at one
//!    position relative to the lattice, and because a view's rays are sorted into whole
//!    microlenses its centroids then carry a staircase bias of up to a few per cent of S (which
//!    an extended scene averages out). Each sub-point's rays are aimed at a regular grid of
//!    `rays_across` × `rays_across` points over a disc of radius [`PUPIL_MARGIN`] × the paraxial
//!    entrance pupil radius in the entrance-pupil plane, the grid shifted by a sub-point's own
//!    fraction of a cell (the same sequence), so the sub-points also average the grid's aliasing;
//!    each ray carries the solid angle of its grid cell (dA·cos θ / r², or dA at infinity) as flux.
//! 2. Each ray is traced exactly through the main lens ([`crate::optics::trace`]; vignetting, TIR
//!    and missed surfaces drop it), then through the microlens it meets: the thick model refracts
//!    at the spherical front and the flat back, the thin model deflects at the ideal lens in the
//!    rear principal plane (as [`super::raygen`] does backwards), then it runs to the sensor.
//! 3. A ray counts only where the renderer would count it: on the sensor, and in the MIC cell of
//!    the microlens it went through (the renderer samples one microlens per pixel, so light that
//!    crosses into a neighbour's cell is not rendered).
//! 4. Its view is the decoder's ([`crate::lightfield::decode`]): the pixel it lands on, relative to
//!    its microlens's MIC ([`super::raygen::mic_position_mm`], the chief ray through the exit-pupil
//!    centre), t = (pixel centre − MIC)/s_px per axis. View k samples the pixel grid at MIC + k px:
//!    the ray goes to view k with the bilinear weight max(0, 1 − |t − k|) (an exact copy, weight 1,
//!    when the MIC is within 0.01 px of a pixel centre, as the decoder does). Views
//!    k, l ∈ {−(N−1)/2 … (N−1)/2}, N = `views` (default: the largest odd integer ≤ the MIC pitch).
//! 5. Its position in the view, in lattice units (microlens pitches), by one of three
//!    [`Estimator`]s: **sample** (the default) — the centre of the microlens it is recorded in,
//!    minus its sub-point's chief-ray crossing: the view's point-spread function as the
//!    sub-aperture image samples it, one sample per microlens, which is what refocusing sees;
//!    **displacement** — where the ray crosses the microlenses' front principal plane minus its
//!    sub-point's chief-ray crossing (the ray bundles' geometric displacement, the optics alone);
//!    **crossing** — the crossing itself (the definition before the estimators were split).
//!    sample = displacement − (position inside the microlens), so the two differ by the
//!    **microlens-sampling term**: where the pupil rim cuts a view, the position inside the
//!    microlens (which moves the ray's pixel by f_m·d_ML/(F·s_px) px per pitch) correlates with
//!    the view. The sample centroid converges slowly (the quantisation to whole microlenses is
//!    noise), the displacement fast; so S_sample is computed as the displacement at the main
//!    sampling plus the term (sample − displacement) from a second run with few pupil rays and
//!    many sub-points ([`SAMPLING_TERM`]).
//! 6. Per view, the flux-weighted centroid (c_x, c_y). Each view weighs in the fit as the decoder's
//!    white normalisation weighs it: ω = min(1, F/(white_floor · F_max)) (F: the view's flux,
//!    white_floor 0.05 as in [`crate::lightfield::DecodeOptions`]).
//! 7. Least squares c_x = a + S_x^lf·k and c_y = b + S_y^lf·l over the views; the light-field
//!    shift in the paper's sign (see [`crate::experiments::measure`]: a pixel at +x sees the −x side
//!    of the pupil) is S_x = −S_x^lf, S_y = −S_y^lf, and S_exact = (S_x + S_y)/2.
//!
//! At the focus distance of an aberration-free lens S_exact = 0 = Eq. 6; spherical aberration
//! moves the image of each pupil zone along the axis, so the outer views see the point displaced
//! and S_exact ≠ 0.
//!
//! The field map puts the point where its paraxial image height on the MLA is a fraction of the
//! sensor's half-width (0 = on axis). The inverse, o_exact(S), is the object distance whose on-axis
//! S_exact equals S, found by Newton steps in 1/o with Eq. 6's slope ([`distance_exact_mm`]).
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use super::config::Camera;
use super::mla::{Lattice, MicrolensModel};
use super::raygen::{mic_magnification, mic_position_mm, principal_planes_z};
use super::CameraError;
use crate::model::{refocus, ModelError, SpcParams};
use crate::optics::trace::{refract, trace, Direction, Ray, TraceOutcome};

/// The entrance-pupil disc sampled, in units of the paraxial entrance-pupil radius (rays outside
/// the real pupil are stopped by the lens; the margin catches pupil aberration).
pub const PUPIL_MARGIN: f64 = 1.25;

/// The decoder's default white floor (relative): a view lit less than this fraction of the
/// brightest weighs proportionally less after white normalisation.
pub const WHITE_FLOOR: f64 = 0.05;

/// MIC-to-pixel-centre distance (px) below which the decoder copies samples exactly.
pub const SNAP_TOLERANCE_PX: f64 = 0.01;

/// Default sub-points per object point, spread over one microlens cell (see the module docs).
pub const SUB_POINTS: usize = 128;

/// Default sampling of the microlens-sampling term (sample − displacement): grid points across
/// the pupil and sub-points. The term comes from the quantisation of each ray to its microlens
/// centre, so it needs many sub-points but few pupil rays (it converges to ±2·10⁻⁴ px here,
/// see `tests/camera_truth.rs`).
pub const SAMPLING_TERM: (u32, usize) = (24, 4096);

/// What a view's centroid averages (see the module docs, step 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Estimator {
    /// Where the ray crosses the microlenses' front principal plane (the definition up to
    /// this version; its centroids carry the sub-points' spread over the cell as sampling noise).
    Crossing,
    /// The crossing minus the sub-point's own chief-ray crossing: the same light, the spread of
    /// the sub-points over the cell removed (the default; the lowest sampling noise).
    Displacement,
    /// The centre of the microlens the ray is recorded in minus the sub-point's chief-ray
    /// crossing: the centroid of the view's point-spread function as the sub-aperture image
    /// samples it (one sample per microlens).
    Sample,
}

/// How finely the object point is spread over the cell and which centroid is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sampling {
    /// Sub-points (rounded up to even: antithetic pairs ±e with mirrored pupil grids).
    pub sub_points: usize,
    /// The centroid fitted for `s_exact_px`.
    pub estimator: Estimator,
    /// With [`Estimator::Sample`]: compute it as the displacement (at `rays_across`,
    /// `sub_points`) plus the microlens-sampling term (sample − displacement) from a second run
    /// at (rays across, sub-points) = this; `None`: the sample centroid of the first run as is.
    pub sampling_term: Option<(u32, usize)>,
}

impl Default for Sampling {
    fn default() -> Self {
        Self {
            sub_points: SUB_POINTS,
            estimator: Estimator::Sample,
            sampling_term: Some(SAMPLING_TERM),
        }
    }
}

/// Default field fractions of the field map (paraxial image height / sensor half-width).
pub const FIELD_FRACTIONS: [f64; 4] = [0.0, 0.25, 0.5, 0.75];

/// Errors of the ground truth.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    /// The camera cannot be used (no MLA, unsupported array, impossible option).
    #[error("camera truth: {field}: {reason}")]
    Invalid {
        /// The offending field or option.
        field: String,
        /// Why.
        reason: String,
    },
    /// A model equation failed (e.g. a pole of Eq. 6 or 7).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The camera is invalid.
    #[error(transparent)]
    Camera(#[from] CameraError),
}

fn invalid(field: &str, reason: impl Into<String>) -> TruthError {
    TruthError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// How finely the truth is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TruthOptions {
    /// Grid points across the sampled pupil disc (≈ 0.785 · n² rays per object point).
    pub rays_across: u32,
    /// Views per axis (odd); `None`: the largest odd integer ≤ the MIC pitch in pixels.
    pub views: Option<usize>,
}

impl Default for TruthOptions {
    fn default() -> Self {
        Self {
            rays_across: 200,
            views: None,
        }
    }
}

/// One view's centroid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ViewCentroid {
    /// View offset along x (px from the MIC, sensor frame).
    pub k: i32,
    /// View offset along y (px from the MIC, sensor frame, + up).
    pub l: i32,
    /// Flux (sum of ray weights, sr).
    pub flux: f64,
    /// Fit weight ω (see the module docs).
    pub weight: f64,
    /// Centroid x on the MLA, microlens pitches from the lattice centre.
    pub x_ml: f64,
    /// Centroid y on the MLA, microlens pitches.
    pub y_ml: f64,
}

/// The exact shift at one object point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointTruth {
    /// Field fraction: paraxial image height on the MLA / sensor half-width (0 = on axis).
    pub field_fraction: f64,
    /// Object height (mm, + x) or, at infinity, field angle (rad) in `field_angle_rad`.
    pub object_height_mm: Option<f64>,
    /// Field angle (rad) for an object at infinity.
    pub field_angle_rad: Option<f64>,
    /// S_exact = (S_x + S_y)/2, px, paper sign.
    pub s_exact_px: f64,
    /// Shift from the x views (tangential direction for a point on +x), px, paper sign.
    pub s_x_px: f64,
    /// Shift from the y views (sagittal), px, paper sign.
    pub s_y_px: f64,
    /// (S_x + S_y)/2 of each estimator: crossing, displacement, sample (px, paper sign).
    pub s_crossing_px: f64,
    /// See `s_crossing_px`.
    pub s_displacement_px: f64,
    /// See `s_crossing_px` (with [`Sampling::sampling_term`]: displacement + that term).
    pub s_sample_px: f64,
    /// Microlens-sampling term s_sample − s_displacement (px): the views record each ray at
    /// its microlens centre, and where a view is cut by the pupil rim the position inside the
    /// microlens correlates with the view.
    pub sampling_term_px: f64,
    /// Rays traced.
    pub rays_traced: u64,
    /// Rays that reached a view.
    pub rays_used: u64,
    /// Views with light.
    pub views_lit: usize,
    /// Per-view centroids (only with [`camera_truth_detailed`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub views: Vec<ViewCentroid>,
}

/// `plenosim camera truth`: the model and exact shift for one object distance, with a field map.
/// A library struct so that further fields (e.g. virtual depths of a focused plenoptic camera) can
/// be added beside these.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraTruth {
    /// Camera name.
    pub camera: String,
    /// Object distance from H_scene, mm (`None`: infinity).
    pub object_mm: Option<f64>,
    /// Microlens model traced.
    pub microlens_model: MicrolensModel,
    /// The paraxial parameters Eq. 6 takes.
    pub params: SpcParams,
    /// Views per axis used.
    pub views: usize,
    /// Grid points across the pupil.
    pub rays_across: u32,
    /// Sub-points and the estimator of `s_exact_px`.
    pub sampling: Sampling,
    /// S(o) by Eq. 6, px.
    pub s_model_px: f64,
    /// S̃(o) by Eq. 9 (X = 0), px.
    pub s_model_x0_px: f64,
    /// On-axis S_exact, px.
    pub s_exact_px: f64,
    /// S_exact − S_model on axis, px.
    pub optics_error_px: f64,
    /// o(S_exact) by Eq. 7: the distance the paraxial model assigns to the exact shift, mm
    /// (`None` at a pole or beyond infinity).
    pub o_model_of_s_exact_mm: Option<f64>,
    /// Field map (on axis first).
    pub field: Vec<PointTruth>,
}

/// The paper's parameters of a resolved SPC (f_M, X, d from the focused lens's first-order data;
/// f_m, d_ML from the MLA; s_px from the sensor).
pub fn spc_params(camera: &Camera) -> Result<SpcParams, TruthError> {
    let m = camera
        .mla
        .ok_or_else(|| invalid("mla", "a conventional camera has no sub-aperture shift"))?;
    let p = SpcParams {
        f_main_mm: camera.first_order.efl_mm,
        x_mm: camera.first_order.x_mm,
        d_mm: camera.d_mm().unwrap_or(f64::NAN),
        f_m_mm: m.mla.f_m_mm,
        d_ml_mm: m.mla.d_ml_mm,
        s_px_mm: camera.sensor.s_px_mm,
    };
    // Infinity focus: d = f_M up to the design's rounding; make it exact so the models see it.
    let p = if camera.focus.distance_mm().is_none() && (p.d_mm - p.f_main_mm).abs() < 1e-6 {
        SpcParams {
            d_mm: p.f_main_mm,
            ..p
        }
    } else {
        p
    };
    p.validate()?;
    Ok(p)
}

/// Views per axis for `opts` (odd, ≥ 1).
fn view_count(camera: &Camera, opts: &TruthOptions) -> Result<usize, TruthError> {
    let pitch_px = camera
        .mla
        .map(|m| m.mla.d_ml_mm * mic_magnification(camera).unwrap_or(1.0) / camera.sensor.s_px_mm)
        .unwrap_or(1.0);
    let n = match opts.views {
        Some(n) => n,
        None => {
            let n = (pitch_px + 1e-6).floor().max(1.0) as usize;
            if n % 2 == 0 {
                n - 1
            } else {
                n
            }
        }
    };
    if n % 2 == 0 || n == 0 || n as f64 > pitch_px.ceil() {
        return Err(invalid(
            "views",
            format!("must be odd and at most the MIC pitch ({pitch_px:.2} px), got {n}"),
        ));
    }
    Ok(n)
}

/// Moments accumulated per view: flux, then Σw·x and Σw·y of each [`Estimator`] in order.
const MOMENTS: usize = 7;

/// Accumulated flux and first moments per view.
#[derive(Clone)]
struct Acc {
    n: usize,
    mom: Vec<[f64; MOMENTS]>,
    used: u64,
    traced: u64,
}

impl Acc {
    fn new(n: usize) -> Self {
        Self {
            n,
            mom: vec![[0.0; MOMENTS]; n * n],
            used: 0,
            traced: 0,
        }
    }
    fn merge(mut self, o: Acc) -> Acc {
        for (a, b) in self.mom.iter_mut().zip(&o.mom) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self.used += o.used;
        self.traced += o.traced;
        self
    }
}

/// Where a ray ends: its view offset (px, sensor frame, from the MIC), MLA position and the
/// centre of its microlens (both in pitches from the lattice centre, lattice frame).
struct Landing {
    t: DVec2,
    pos_ml: DVec2,
    centre_ml: DVec2,
}

/// The sub-points of an object point, with its object height (mm) or field angle (rad).
type Sources = (Vec<SubPoint>, Option<f64>, Option<f64>);

/// The shifts of one object point: (S_x, S_y) of each estimator, rays traced, used, views.
struct PointFit {
    s: [(f64, f64); 3],
    traced: u64,
    used: u64,
    views: Vec<ViewCentroid>,
}

/// The object point: a finite point (lens frame) or a direction at infinity.
#[derive(Clone, Copy)]
enum Source {
    Point(DVec3),
    Direction(DVec3),
}

/// One sub-point: its source and the shift of its pupil grid (fractions of a grid cell).
#[derive(Clone, Copy)]
struct SubPoint {
    source: Source,
    grid_shift: DVec2,
}

/// Everything a ray's journey needs.
struct Tracer<'a> {
    camera: &'a Camera,
    inv_k: f64,
    z_front_principal: f64,
    rot: (f64, f64),
}

impl Tracer<'_> {
    /// A point on the MLA plane in lattice units (pitches from the lattice centre).
    fn to_lattice(&self, x: f64, y: f64) -> DVec2 {
        let mla = self.camera.mla.expect("checked by point_truth").mla;
        let (s, c) = self.rot;
        let (dx, dy) = (x - mla.offset_mm[0], y - mla.offset_mm[1]);
        DVec2::new(c * dx + s * dy, -s * dx + c * dy) / mla.d_ml_mm
    }

    /// Where the chief ray of a source (through the entrance-pupil centre) crosses the
    /// microlenses' front principal plane, pitches.
    fn chief_crossing(&self, source: Source, z_ep: f64, first_z: f64) -> Option<DVec2> {
        let q = DVec3::new(0.0, 0.0, z_ep);
        let ray = match source {
            Source::Point(p) => Ray::new(p, q - p),
            Source::Direction(d) => Ray::new(q - d * ((z_ep - first_z) / d.z), d),
        };
        let out = match trace(&self.camera.state, ray, Direction::Forward) {
            TraceOutcome::Passed(r) => r,
            _ => return None,
        };
        let fp = out.at(out.t_at_z(self.z_front_principal)?);
        Some(self.to_lattice(fp.x, fp.y))
    }

    /// Traces one ray from the source through the main lens and its microlens to the sensor.
    fn land(&self, ray: Ray) -> Option<Landing> {
        let cam = self.camera;
        let placed = cam.mla?;
        let mla = placed.mla;
        let out = match trace(&cam.state, ray, Direction::Forward) {
            TraceOutcome::Passed(r) => r,
            _ => return None,
        };
        // Continuous position: crossing of the microlenses' front principal plane.
        let fp = out.at(out.t_at_z(self.z_front_principal)?);
        let pos_ml = self.to_lattice(fp.x, fp.y);
        let (s, c) = self.rot;
        // The microlens it meets: lattice cell at the front vertex plane.
        let v = out.at(out.t_at_z(placed.front_z_mm)?);
        let (i, j) = mla.nearest(v.x, v.y)?;
        let (cx, cy) = mla.centre_mm(i, j);
        let in_cell = |p: DVec3| {
            let (lx, ly) = (p.x - cx, p.y - cy);
            let (ux, uy) = (c * lx + s * ly, -s * lx + c * ly);
            let h = 0.5 * mla.diameter_mm;
            ux.abs() <= h && uy.abs() <= h
        };
        let (p_back, w_back) = match mla.model {
            MicrolensModel::Thick => {
                let radius = mla.front_radius_mm();
                let c3 = DVec3::new(cx, cy, placed.front_z_mm + radius);
                let oc = out.origin - c3;
                let b = oc.dot(out.direction);
                let disc = b * b - (oc.length_squared() - radius * radius);
                if disc < 0.0 {
                    return None;
                }
                // Entering the sphere from the scene side: the near root.
                let hit = out.at(-b - disc.sqrt());
                if !in_cell(hit) {
                    return None;
                }
                let normal = (hit - c3) / radius;
                let w_in = refract(out.direction, normal, 1.0 / mla.n)?;
                let r_in = Ray {
                    origin: hit,
                    direction: w_in,
                };
                let back = r_in.at(r_in.t_at_z(placed.back_z_mm)?);
                let w_out = refract(w_in, DVec3::Z, mla.n)?;
                (back, w_out)
            }
            MicrolensModel::Thin => {
                let (_, z_lens) = principal_planes_z(&placed);
                let q = out.at(out.t_at_z(z_lens)?);
                if !in_cell(q) {
                    return None;
                }
                let slope = DVec2::new(out.direction.x, out.direction.y) / out.direction.z;
                let local = DVec2::new(q.x - cx, q.y - cy);
                let s_out = slope - local / mla.f_m_mm;
                (q, DVec3::new(s_out.x, s_out.y, 1.0).normalize())
            }
        };
        if w_back.z <= 0.0 {
            return None;
        }
        let hit = p_back + w_back * ((cam.sensor_z_mm - p_back.z) / w_back.z);
        // Counted only in its own microlens's cell (the renderer's one microlens per pixel).
        if mla.nearest(hit.x * self.inv_k, hit.y * self.inv_k) != Some((i, j)) {
            return None;
        }
        let sp = cam.sensor.s_px_mm;
        let (w, h) = (
            f64::from(cam.sensor.width_px),
            f64::from(cam.sensor.height_px),
        );
        let col = (hit.x / sp + 0.5 * w).floor();
        let row = (0.5 * h - hit.y / sp).floor();
        if col < 0.0 || row < 0.0 || col >= w || row >= h {
            return None;
        }
        let centre = DVec2::new((col + 0.5 - 0.5 * w) * sp, (0.5 * h - row - 0.5) * sp);
        let mic = mic_position_mm(cam, i, j)?;
        Some(Landing {
            t: (centre - mic) / sp,
            pos_ml,
            centre_ml: self.to_lattice(cx, cy),
        })
    }
}

/// Bilinear view weights of offset `t` along one axis: (view index offset, weight) pairs.
fn axis_weights(t: f64) -> [(i64, f64); 2] {
    let r = t.round();
    if (t - r).abs() < SNAP_TOLERANCE_PX {
        return [(r as i64, 1.0), (0, 0.0)];
    }
    let f = t.floor();
    [(f as i64, 1.0 - (t - f)), (f as i64 + 1, t - f)]
}

/// Weighted least-squares slope of (k, c) pairs with weights ω.
fn ls_slope(pts: impl Iterator<Item = (f64, f64, f64)>) -> Option<f64> {
    let (mut sw, mut sk, mut sc, mut skk, mut skc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (w, k, c) in pts {
        sw += w;
        sk += w * k;
        sc += w * c;
        skk += w * k * k;
        skc += w * k * c;
    }
    let den = sw * skk - sk * sk;
    (den > 1e-12 * sw * sw).then(|| (sw * skc - sk * sc) / den)
}

/// The exact shift of one source point.
fn point_truth(
    camera: &Camera,
    sources: &[SubPoint],
    n_views: usize,
    rays_across: u32,
) -> Result<PointFit, TruthError> {
    let placed = camera
        .mla
        .ok_or_else(|| invalid("mla", "a conventional camera has no sub-aperture shift"))?;
    if placed.mla.is_tilted() {
        return Err(invalid(
            "mla.tilt_rad",
            "tilted arrays are not supported yet",
        ));
    }
    if placed.mla.lattice != Lattice::Rectangular {
        return Err(invalid(
            "mla.lattice",
            "the decoder (and so the truth) handles square grids only",
        ));
    }
    if rays_across < 8 {
        return Err(invalid(
            "rays_across",
            format!("at least 8, got {rays_across}"),
        ));
    }
    let rot = if placed.mla.rotation_rad == 0.0 {
        (0.0, 1.0)
    } else {
        placed.mla.rotation_rad.sin_cos()
    };
    let tracer = Tracer {
        camera,
        inv_k: 1.0 / mic_magnification(camera).unwrap_or(1.0),
        z_front_principal: principal_planes_z(&placed).0,
        rot,
    };
    let fo = &camera.first_order;
    let z_ep = fo.entrance_pupil_z_mm;
    let r_disc = PUPIL_MARGIN * fo.entrance_pupil_radius_mm;
    let n = rays_across as usize;
    let cell = 2.0 * r_disc / n as f64;
    let first_z = camera.state.surfaces.first().map_or(0.0, |s| s.z_mm) - 10.0;
    let half = (n_views / 2) as i64;
    let chief: Vec<DVec2> = sources
        .iter()
        .map(|sp| {
            tracer
                .chief_crossing(sp.source, z_ep, first_z)
                .ok_or_else(|| invalid("object", "the chief ray of the object point is lost"))
        })
        .collect::<Result<_, _>>()?;
    let acc = (0..n * sources.len())
        .into_par_iter()
        .fold(
            || Acc::new(n_views),
            |mut acc, job| {
                let (sub, a) = (job / n, job % n);
                let (sp, e) = (sources[sub], chief[sub]);
                let qx = -r_disc + (a as f64 + 0.5 + sp.grid_shift.x) * cell;
                for b in 0..n {
                    let qy = -r_disc + (b as f64 + 0.5 + sp.grid_shift.y) * cell;
                    if qx * qx + qy * qy > r_disc * r_disc {
                        continue;
                    }
                    let q = DVec3::new(qx, qy, z_ep);
                    let (ray, weight) = match sp.source {
                        Source::Point(p) => {
                            let v = q - p;
                            let r2 = v.length_squared();
                            let r = r2.sqrt();
                            (Ray::new(p, v), cell * cell * (v.z.abs() / r) / r2)
                        }
                        Source::Direction(d) => {
                            let origin = q - d * ((z_ep - first_z) / d.z);
                            (Ray::new(origin, d), cell * cell)
                        }
                    };
                    acc.traced += 1;
                    let Some(land) = tracer.land(ray) else {
                        continue;
                    };
                    let disp = land.pos_ml - e;
                    let samp = land.centre_ml - e;
                    let mut used = false;
                    for (kx, wx) in axis_weights(land.t.x) {
                        for (ky, wy) in axis_weights(land.t.y) {
                            let w = weight * wx * wy;
                            if w == 0.0 || kx.abs() > half || ky.abs() > half {
                                continue;
                            }
                            let idx = (ky + half) as usize * acc.n + (kx + half) as usize;
                            let m = &mut acc.mom[idx];
                            m[0] += w;
                            m[1] += w * land.pos_ml.x;
                            m[2] += w * land.pos_ml.y;
                            m[3] += w * disp.x;
                            m[4] += w * disp.y;
                            m[5] += w * samp.x;
                            m[6] += w * samp.y;
                            used = true;
                        }
                    }
                    if used {
                        acc.used += 1;
                    }
                }
                acc
            },
        )
        .reduce(|| Acc::new(n_views), Acc::merge);
    let f_max = acc.mom.iter().map(|m| m[0]).fold(0.0, f64::max);
    if f_max <= 0.0 {
        return Err(invalid(
            "object",
            "no ray from the object point reaches a view (outside the field or vignetted)",
        ));
    }
    let mut views = Vec::new();
    let mut lit = Vec::new();
    for (q, m) in acc.mom.iter().enumerate() {
        if m[0] <= 0.0 {
            continue;
        }
        let k = (q % n_views) as i32 - half as i32;
        let l = (q / n_views) as i32 - half as i32;
        let weight = (m[0] / (WHITE_FLOOR * f_max)).min(1.0);
        views.push(ViewCentroid {
            k,
            l,
            flux: m[0],
            weight,
            x_ml: m[1] / m[0],
            y_ml: m[2] / m[0],
        });
        lit.push((k, l, weight, *m));
    }
    let mut s = [(0.0, 0.0); 3];
    for (est, out) in s.iter_mut().enumerate() {
        let sx = ls_slope(
            lit.iter()
                .map(|(k, _, w, m)| (*w, f64::from(*k), m[1 + 2 * est] / m[0])),
        );
        let sy = ls_slope(
            lit.iter()
                .map(|(_, l, w, m)| (*w, f64::from(*l), m[2 + 2 * est] / m[0])),
        );
        let (Some(sx), Some(sy)) = (sx, sy) else {
            return Err(invalid(
                "views",
                "fewer than two views along an axis are lit: no shift can be fitted",
            ));
        };
        // Paper sign (crate::experiments::measure::PAPER_FROM_LIGHTFIELD = −1).
        *out = (-sx, -sy);
    }
    Ok(PointFit {
        s,
        traced: acc.traced,
        used: acc.used,
        views,
    })
}

/// The fractional part in [0, 1).
fn frac(x: f64) -> f64 {
    x - x.floor()
}

/// The sub-point offsets over one cell (pitches, centred) and pupil-grid shifts (cells, centred):
/// a four-dimensional Kronecker sequence (Roberts' R₄: frequencies 1/φ₄^k, φ₄⁵ = φ₄ + 1), which
/// fills the cell and the grid offsets evenly for every count (doubling the count refines it),
/// in antithetic pairs (e, g) and (−e, −g), so that an on-axis point's pairs mirror each other.
fn sub_point_offsets(sub_points: usize) -> Vec<(DVec2, DVec2)> {
    const PHI4: f64 = 1.167_303_978_261_418_7;
    let a = [
        1.0 / PHI4,
        1.0 / PHI4.powi(2),
        1.0 / PHI4.powi(3),
        1.0 / PHI4.powi(4),
    ];
    let pairs = sub_points.div_ceil(2).max(1);
    let mut out = Vec::with_capacity(2 * pairs);
    for m in 0..pairs {
        let x = |d: usize| frac(0.5 + a[d] * m as f64) - 0.5;
        let (e, g) = (DVec2::new(x(0), x(1)), DVec2::new(x(2), x(3)));
        out.push((e, g));
        out.push((-e, -g));
    }
    out
}

/// The source at `field_fraction` for an object at `object_mm` (`None`: infinity): the paraxial
/// image height on the MLA is `field_fraction` × the sensor half-width, along +x.
fn source_at(
    camera: &Camera,
    params: &SpcParams,
    object_mm: Option<f64>,
    field_fraction: f64,
    sampling: &Sampling,
) -> Result<Sources, TruthError> {
    if sampling.sub_points == 0 || sampling.sub_points > 1 << 16 {
        return Err(invalid(
            "sub_points",
            format!("must be in 1..=65536, got {}", sampling.sub_points),
        ));
    }
    let image_h = field_fraction * 0.5 * camera.sensor.width_mm();
    let f = params.f_main_mm;
    let d_ml = params.d_ml_mm;
    // Sub-points spread over one microlens cell in image space: a single point sits at one
    // position relative to the lattice, where the views' quantisation into whole microlenses
    // biases its centroids; an extended scene averages it.
    let offsets = sub_point_offsets(sampling.sub_points);
    match object_mm {
        Some(o) => {
            if !(o.is_finite() && o > f) {
                return Err(invalid(
                    "object_mm",
                    format!("must be finite and beyond f_M = {f:.3} mm (a real image), got {o}"),
                ));
            }
            // Lateral magnification m = −f/(o − f) at the image; the MLA is near the image.
            let scale = (o - f) / f;
            let z = camera.first_order.h_scene_z_mm - o;
            let sources = offsets
                .iter()
                .map(|(e, g)| SubPoint {
                    source: Source::Point(DVec3::new(
                        -(image_h + e.x * d_ml) * scale,
                        -e.y * d_ml * scale,
                        z,
                    )),
                    grid_shift: *g,
                })
                .collect();
            Ok((sources, Some(-image_h * scale), None))
        }
        None => {
            let angle = (image_h / f).atan();
            let sources = offsets
                .iter()
                .map(|(e, g)| SubPoint {
                    source: Source::Direction(
                        DVec3::new((image_h + e.x * d_ml) / f, e.y * d_ml / f, 1.0).normalize(),
                    ),
                    grid_shift: *g,
                })
                .collect();
            Ok((sources, None, Some(angle)))
        }
    }
}

/// The exact on-axis shift at `object_mm` (`None`: infinity), px, paper sign (default
/// [`Sampling`]).
pub fn exact_shift_px(
    camera: &Camera,
    object_mm: Option<f64>,
    opts: &TruthOptions,
) -> Result<f64, TruthError> {
    exact_shift_sampled(camera, object_mm, opts, &Sampling::default())
}

/// [`exact_shift_px`] with an explicit [`Sampling`].
pub fn exact_shift_sampled(
    camera: &Camera,
    object_mm: Option<f64>,
    opts: &TruthOptions,
    sampling: &Sampling,
) -> Result<f64, TruthError> {
    let params = spc_params(camera)?;
    let n_views = view_count(camera, opts)?;
    let (s, _) = shifts_at(camera, &params, object_mm, 0.0, n_views, opts, sampling)?;
    Ok(s[estimator_index(sampling.estimator)])
}

/// (S_x, S_y) and the mean of every estimator at one field point (the sample estimator with its
/// sampling term applied), with the main run's fit.
type FieldShifts = ([f64; 3], ([(f64, f64); 3], PointFit));

/// The shifts of one field point: means of crossing, displacement, sample; and the per-axis
/// shifts with the sample's sampling term applied.
fn shifts_at(
    camera: &Camera,
    params: &SpcParams,
    object_mm: Option<f64>,
    frac: f64,
    n_views: usize,
    opts: &TruthOptions,
    sampling: &Sampling,
) -> Result<FieldShifts, TruthError> {
    let (sources, _, _) = source_at(camera, params, object_mm, frac, sampling)?;
    let fit = point_truth(camera, &sources, n_views, opts.rays_across)?;
    let mut axes = fit.s;
    if let Some((ra, sp)) = sampling.sampling_term {
        let aux = Sampling {
            sub_points: sp,
            ..*sampling
        };
        let (sources, _, _) = source_at(camera, params, object_mm, frac, &aux)?;
        let term = point_truth(camera, &sources, n_views, ra)?;
        axes[2] = (
            fit.s[1].0 + term.s[2].0 - term.s[1].0,
            fit.s[1].1 + term.s[2].1 - term.s[1].1,
        );
    }
    let mean = |q: usize| 0.5 * (axes[q].0 + axes[q].1);
    Ok(([mean(0), mean(1), mean(2)], (axes, fit)))
}

fn estimator_index(e: Estimator) -> usize {
    match e {
        Estimator::Crossing => 0,
        Estimator::Displacement => 1,
        Estimator::Sample => 2,
    }
}

/// Model and exact shift at `object_mm` (`None`: infinity) with a field map at `fractions`.
pub fn camera_truth(
    camera: &Camera,
    object_mm: Option<f64>,
    fractions: &[f64],
    opts: &TruthOptions,
) -> Result<CameraTruth, TruthError> {
    truth_impl(
        camera,
        object_mm,
        fractions,
        opts,
        &Sampling::default(),
        false,
    )
}

/// [`camera_truth`] with an explicit [`Sampling`].
pub fn camera_truth_sampled(
    camera: &Camera,
    object_mm: Option<f64>,
    fractions: &[f64],
    opts: &TruthOptions,
    sampling: &Sampling,
) -> Result<CameraTruth, TruthError> {
    truth_impl(camera, object_mm, fractions, opts, sampling, false)
}

/// [`camera_truth`] with every view's centroid in the field points.
pub fn camera_truth_detailed(
    camera: &Camera,
    object_mm: Option<f64>,
    fractions: &[f64],
    opts: &TruthOptions,
) -> Result<CameraTruth, TruthError> {
    truth_impl(
        camera,
        object_mm,
        fractions,
        opts,
        &Sampling::default(),
        true,
    )
}

fn truth_impl(
    camera: &Camera,
    object_mm: Option<f64>,
    fractions: &[f64],
    opts: &TruthOptions,
    sampling: &Sampling,
    detailed: bool,
) -> Result<CameraTruth, TruthError> {
    let params = spc_params(camera)?;
    let n_views = view_count(camera, opts)?;
    let o = object_mm.unwrap_or(f64::INFINITY);
    let s_model_px = refocus::shift_px(&params, o)?;
    let s_model_x0_px = refocus::shift_x0_px(&params, o)?;
    let mut all = vec![0.0];
    all.extend(fractions.iter().copied().filter(|f| *f != 0.0));
    let mut field = Vec::new();
    let chosen = estimator_index(sampling.estimator);
    for &frac in &all {
        if !(frac.is_finite() && (0.0..1.0).contains(&frac)) {
            return Err(invalid(
                "field",
                format!("fractions must lie in [0, 1), got {frac}"),
            ));
        }
        let (_, h, angle) = source_at(camera, &params, object_mm, frac, sampling)?;
        let (means, (axes, fit)) =
            shifts_at(camera, &params, object_mm, frac, n_views, opts, sampling)?;
        let (sx, sy) = axes[chosen];
        field.push(PointTruth {
            field_fraction: frac,
            object_height_mm: h,
            field_angle_rad: angle,
            s_exact_px: 0.5 * (sx + sy),
            s_x_px: sx,
            s_y_px: sy,
            s_crossing_px: means[0],
            s_displacement_px: means[1],
            s_sample_px: means[2],
            sampling_term_px: means[2] - means[1],
            rays_traced: fit.traced,
            rays_used: fit.used,
            views_lit: fit.views.len(),
            views: if detailed { fit.views } else { Vec::new() },
        });
    }
    let s_exact_px = field[0].s_exact_px;
    let o_model_of_s_exact_mm = match refocus::distance_mm(&params, s_exact_px) {
        Ok(v) => Some(v),
        Err(ModelError::Pole { .. } | ModelError::OutOfDomain { .. }) => None,
        Err(e) => return Err(e.into()),
    };
    Ok(CameraTruth {
        camera: camera.name.clone(),
        object_mm,
        microlens_model: camera.mla.map_or(MicrolensModel::Thick, |m| m.mla.model),
        params,
        views: n_views,
        rays_across: opts.rays_across,
        sampling: *sampling,
        s_model_px,
        s_model_x0_px,
        s_exact_px,
        optics_error_px: s_exact_px - s_model_px,
        o_model_of_s_exact_mm,
        field,
    })
}

/// o_exact(S): the object distance (mm from H_scene) whose on-axis S_exact equals `s_px`.
///
/// Newton steps in u = 1/o with Eq. 6's slope dS/du (S_exact differs from Eq. 6 by a slowly
/// varying aberration term, so the model's slope converges in a few steps), starting at Eq. 7's
/// o(S); stops when |S_exact − S| < `tol_px`. Errors when Eq. 7 has no distance for `s_px`, or
/// the iteration leaves the real objects (o ≤ f_M).
pub fn distance_exact_mm(
    camera: &Camera,
    s_px: f64,
    tol_px: f64,
    opts: &TruthOptions,
) -> Result<f64, TruthError> {
    let params = spc_params(camera)?;
    let mut o = refocus::distance_mm(&params, s_px)?;
    for _ in 0..12 {
        let s = exact_shift_px(camera, Some(o), opts)?;
        let r = s - s_px;
        if r.abs() < tol_px {
            return Ok(o);
        }
        // dS/du of Eq. 6 by a central difference in u = 1/o.
        let u = 1.0 / o;
        let du = 1e-4 * u;
        let ds = refocus::shift_px(&params, 1.0 / (u + du))?
            - refocus::shift_px(&params, 1.0 / (u - du))?;
        let slope = ds / (2.0 * du);
        let u_new = u - r / slope;
        if !(u_new > 0.0 && 1.0 / u_new > params.f_main_mm) {
            return Err(invalid(
                "shift_px",
                format!("no real object has an exact shift of {s_px} px"),
            ));
        }
        o = 1.0 / u_new;
    }
    Err(invalid(
        "shift_px",
        format!("o_exact({s_px} px) did not converge to {tol_px} px in 12 steps"),
    ))
}
