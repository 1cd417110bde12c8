//! `--tolerance-px T`: the cheapest render settings whose sub-aperture shift S stays within T px
//! of the most exact model (thick microlenses, f64 main-lens trace, dispersion on, the housing
//! as given, sampling noise → 0), decided before any pixel is rendered.
//!
//! # What is estimated, and how
//! Every term is the largest over the scene's object distances (see
//! [`object_distances_mm`]), in px of S (the paper's sub-aperture shift, [`crate::camera::truth`]).
//! - **Microlens model** (thin instead of thick): |S_exact(thin) − S_exact(thick)| from the
//!   exact-ray truth ([`exact_shift_px`]) of the camera with each model, same ray grid.
//! - **Dispersion** (off instead of on): with it off every channel is traced at the lens's index
//!   line; with it on red and blue are traced at the long and short lines (C and F for d-line
//!   data). Its effect is max(|S_exact(long) − S_exact(line)|, |S_exact(short) − S_exact(line)|),
//!   the truth of the camera whose lens state is resolved at each wavelength
//!   ([`crate::optics::dispersion::state_at_wavelength`]). A lens without Abbe numbers cannot be
//!   dispersed: then the most exact model has dispersion off, and so has the plan.
//! - **Trace precision** (f32 instead of f64): the renderer's own camera rays (a pixel grid, four
//!   samples each) traced backwards through the main lens in both precisions; the largest
//!   lateral deviation at the object planes, in sub-aperture px (object-plane mm × d/o / d_ML),
//!   bounds how far any view's centroid, and so S, can move.
//! - **Housing**: the same rays, leaving the lens into the scene, against the housing occluders
//!   (Embree occlusion, as the renderer tests them). If none is blocked, the housing changes
//!   nothing the grid can see and is dropped; if some are, it vignettes, its effect on S is not
//!   estimated cheaply, and it is kept (the output says so).
//! - **Sampling noise** (spp): the mean |S(spp) − S(reference spp)| of the speed-against-accuracy
//!   study ([`crate::experiments::tradeoff`]) scales as [`SPP_NOISE_K`] / √(spp · M), M the number
//!   of microlenses on the sensor. Calibration (Sironar-N SPC, f/5.6, focus 500 mm, Siemens star
//!   filling the field, `reproduce` harness; README *Speed against accuracy* and
//!   [`crate::experiments::measure::MeasureConfig::full`]): 43 × 43 microlenses, 1 spp: 0.0066 px
//!   (K = 0.0066 · √(1 · 43²) = 0.284), 4 spp: 0.0020 px (0.172); 129 × 129 microlenses, 4 spp:
//!   9·10⁻⁴ px (0.232), 16 spp: 3·10⁻⁴ px (0.155). K is the largest, rounded up: 0.29. A scene
//!   with less texture than the star measures S less precisely; the term is the study's, not a
//!   bound for every scene. spp is rounded up to a power of two (the Sobol' sampler's strata).
//!
//! # The decision
//! The approximations' terms add (|·|, a bound by the triangle inequality) and the sampling
//! noise takes the rest of T. Every combination of {thin, dispersion off, f32} is tried with the
//! smallest spp ≤ `max_spp` that fits; the cheapest by [`cost_per_sample`] × spp wins (ties: the
//! fewer approximations). Settings the user gave explicitly are fixed (the plan says so). The
//! plan is refused when nothing fits: T below the resolution of the exact-ray truth it decides
//! with (the change of its terms between two pupil grids, [`Plan::truth_resolution_px`]), or the
//! sampling noise at `max_spp` (or at the user's spp) above what T leaves.
//!
//! # Cost model
//! Per sample, relative to a thick-MLA f64 render without dispersion (= 1): the stages of
//! `render --stats` on the star render of BENCHMARKS.md (MLA 23 %, main lens 43 %, scene 32 %,
//! accumulation 2 %); dispersion traces the lens and queries the scene three times (README
//! *Dispersion*); f32 runs the lens trace at 4.6/2.8 = 1.64× the f64 throughput (README *Speed
//! against accuracy*, trace alone); thin microlenses rendered the study's stars in 4.0 s against
//! 4.1 s (0.976). The housing's occlusion queries are not in the model.
use std::fmt;

use glam::DVec3;
use serde::Serialize;

use super::grid_rays::grid_camera_rays;
use super::scene::scene_from_lens;
use crate::camera::mla::MicrolensModel;
use crate::camera::truth::{exact_shift_px, spc_params, TruthError, TruthOptions};
use crate::camera::Camera;
use crate::optics::batch::{f64x, BlockTracer, Precision, ALIVE, BLOCK};
use crate::optics::dispersion::{state_at_wavelength, IndexLine};
use crate::optics::Direction;
use crate::scene::{Bounds, World};

/// Sampling-noise constant: mean |ΔS| = K / √(spp · M) px (calibration in the module docs).
pub const SPP_NOISE_K: f64 = 0.29;

/// Largest spp the planner considers unless told otherwise.
pub const DEFAULT_MAX_SPP: u32 = 4096;

/// The spp `plenosim render` uses without `--spp` (what the plan's spp saving is counted against).
pub const RENDER_DEFAULT_SPP: u32 = 64;

/// Pupil grids (points across) of the two truths whose terms' difference is the truth's
/// resolution; the first gives the estimates.
pub const TRUTH_RAYS_ACROSS: [u32; 2] = [48, 35];

/// Shares of a render's time per sample (BENCHMARKS.md, `render --stats`, star render).
const SHARE_MLA: f64 = 0.23;
const SHARE_LENS: f64 = 0.43;
const SHARE_SCENE: f64 = 0.32;
const SHARE_ACCUMULATION: f64 = 0.02;
/// f32 / f64 lens-trace throughput (tradeoff study, trace alone: 4.6 vs 2.8 M rays/s).
const F32_LENS_SPEEDUP: f64 = 4.6 / 2.8;
/// Thin / thick render time (tradeoff study: 4.0 s vs 4.1 s).
const THIN_RENDER_RATIO: f64 = 4.0 / 4.1;

/// Pixel stride of the ray grid for the trace-precision and housing checks is chosen so that at
/// most this many pixels are sampled (4 rays each).
const MAX_CHECK_PIXELS: usize = 40_000;

/// Why no plan was made.
#[derive(Debug, thiserror::Error)]
pub enum ToleranceError {
    /// No setting keeps S within T.
    #[error("--tolerance-px {tolerance_px}: refused: {reason}")]
    Refused {
        /// T (px).
        tolerance_px: f64,
        /// Why nothing fits.
        reason: String,
    },
    /// The input cannot be planned for (bad T, no scene distance, no MLA).
    #[error("--tolerance-px: {field}: {reason}")]
    Invalid {
        /// The offending option or field.
        field: String,
        /// Why.
        reason: String,
    },
    /// The exact-ray truth failed.
    #[error(transparent)]
    Truth(#[from] TruthError),
}

fn invalid(field: &str, reason: impl Into<String>) -> ToleranceError {
    ToleranceError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// Settings the user fixed explicitly (they win over the planner).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Fixed {
    /// Who fixed them, as the plan says it (e.g. `an explicit option`, `the harness`); empty:
    /// `an explicit option`.
    pub given_by: &'static str,
    /// `--spp`.
    pub spp: Option<u32>,
    /// `--dispersion` (on).
    pub dispersion: Option<bool>,
    /// `--trace-precision`.
    pub precision: Option<Precision>,
    /// `--microlens`.
    pub microlens: Option<MicrolensModel>,
}

/// What the planner is asked.
#[derive(Debug, Clone, Copy)]
pub struct ToleranceRequest {
    /// T: largest allowed |S − S_most exact| (px).
    pub tolerance_px: f64,
    /// Largest spp considered.
    pub max_spp: u32,
    /// The user's explicit settings.
    pub fixed: Fixed,
    /// The most exact model is undispersed (e.g. the `reproduce` harness, which measures the
    /// index-line channel mean): dispersion is no approximation and stays off.
    pub undispersed: bool,
}

impl ToleranceRequest {
    /// T with the default spp ceiling and nothing fixed.
    pub fn new(tolerance_px: f64) -> Self {
        Self {
            tolerance_px,
            max_spp: DEFAULT_MAX_SPP,
            fixed: Fixed::default(),
            undispersed: false,
        }
    }
}

/// The knob a choice is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Knob {
    /// Thin or thick microlenses.
    Microlens,
    /// Dispersion on or off.
    Dispersion,
    /// f32 or f64 main-lens trace.
    TracePrecision,
    /// Housing occluders used or dropped.
    Housing,
    /// Samples per pixel.
    Spp,
}

impl Knob {
    /// Name in the printed plan.
    pub fn name(self) -> &'static str {
        match self {
            Knob::Microlens => "microlens model",
            Knob::Dispersion => "dispersion",
            Knob::TracePrecision => "trace precision",
            Knob::Housing => "housing",
            Knob::Spp => "spp",
        }
    }
}

/// One line of the plan: what was chosen for one knob, its effect on S and what it saves.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Choice {
    /// The knob.
    pub knob: Knob,
    /// The chosen value (`thin`, `off`, `f32`, `16`, ...).
    pub chosen: String,
    /// Its estimated effect on S against the most exact setting (px); `None`: not estimated.
    pub effect_px: Option<f64>,
    /// Fraction of the render time saved against the most exact setting of this knob (for spp:
    /// against [`RENDER_DEFAULT_SPP`]); negative when it costs more.
    pub cost_saved: f64,
    /// Fixed by an explicit option (the planner's own pick is in `why`).
    pub user_given: bool,
    /// Why, in words, with the numbers.
    pub why: String,
}

/// The plan: the settings to render with and one [`Choice`] per knob.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// T (px).
    pub tolerance_px: f64,
    /// Object distances the terms were evaluated at (mm from H_scene; `None`: infinity).
    pub objects_mm: Vec<Option<f64>>,
    /// Microlenses on the sensor (M of the noise model).
    pub microlenses: f64,
    /// Samples per pixel.
    pub spp: u32,
    /// Microlens model.
    pub microlens: MicrolensModel,
    /// Dispersion.
    pub dispersion: bool,
    /// Main-lens trace precision.
    pub precision: Precision,
    /// Render with the housing (when one was given).
    pub housing: bool,
    /// |S_thin − S_thick| (px).
    pub thin_effect_px: f64,
    /// Dispersion's effect (px); `None`: the lens cannot be dispersed.
    pub dispersion_effect_px: Option<f64>,
    /// f32 trace's bound (px).
    pub f32_effect_px: f64,
    /// Fraction of sampled rays the housing blocks (`None`: no housing).
    pub housing_blocked_fraction: Option<f64>,
    /// Mean |ΔS| from sampling at the chosen spp (px).
    pub spp_noise_px: f64,
    /// Sum of the chosen approximations' effects and the sampling noise (px).
    pub total_px: f64,
    /// Largest change of the truth's terms (thin/thick, dispersion) between the two ray grids
    /// (px): a finer T cannot be decided.
    pub truth_resolution_px: f64,
    /// Render time against the most exact model at [`RENDER_DEFAULT_SPP`] (per-sample cost model).
    pub cost_ratio: f64,
    /// One line per knob.
    pub choices: Vec<Choice>,
}

impl fmt::Display for Plan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let objects: Vec<String> = self
            .objects_mm
            .iter()
            .map(|o| o.map_or("∞".to_string(), |o| format!("{o:.1}")))
            .collect();
        writeln!(
            f,
            "tolerance {} px on S (objects at {} mm, {:.0} microlenses):",
            self.tolerance_px,
            objects.join(", "),
            self.microlenses
        )?;
        for c in &self.choices {
            writeln!(
                f,
                "  {:<16} {:<6} effect {:>9} px, saves {:>4.0} %{} — {}",
                c.knob.name(),
                c.chosen,
                c.effect_px.map_or("?".to_string(), |e| format!("{e:.2e}")),
                100.0 * c.cost_saved,
                if c.user_given { " (fixed)" } else { "" },
                c.why
            )?;
        }
        writeln!(
            f,
            "  total            {:.2e} px ≤ {} px; render time ≈ {:.2} × the most exact model at {} spp",
            self.total_px, self.tolerance_px, self.cost_ratio, RENDER_DEFAULT_SPP
        )
    }
}

/// Object distances (mm from H_scene) spanned by a scene's bounding box (scene frame, z from the
/// sensor): the nearest, the farthest and, between them, their harmonic mean (S is nearly linear
/// in 1/o). Errors when a part of the scene lies closer than f_M (no real image).
pub fn object_distances_mm(camera: &Camera, bounds: &Bounds) -> Result<Vec<f64>, ToleranceError> {
    let to_o = |z: f64| z - camera.sensor_z_mm + camera.first_order.h_scene_z_mm;
    let (near, far) = (to_o(bounds.min.z), to_o(bounds.max.z));
    let f = camera.first_order.efl_mm;
    if !(near.is_finite() && far.is_finite() && near > f) {
        return Err(invalid(
            "scene",
            format!(
                "the scene reaches {near:.1} mm from H_scene, not beyond f_M = {f:.1} mm: its shift is undefined there"
            ),
        ));
    }
    if far - near < 1e-6 * near {
        return Ok(vec![near]);
    }
    Ok(vec![near, 2.0 / (1.0 / near + 1.0 / far), far])
}

/// `camera` with its microlenses (and its file's) set to `model`; a camera without an MLA is
/// returned unchanged. The placement does not depend on the model (the thin lens sits at the
/// thick lens's rear principal plane).
pub fn with_microlens_model(camera: &Camera, model: MicrolensModel) -> Camera {
    let mut c = camera.clone();
    if let Some(m) = c.mla.as_mut() {
        m.mla.model = model;
    }
    if let Some(m) = c.file.mla.as_mut() {
        m.mla.model = model;
    }
    c
}

/// `camera` with its lens state resolved at `lambda_nm` (`None`: the lens gives no dispersion).
fn at_wavelength(camera: &Camera, lambda_nm: f64) -> Option<Camera> {
    let state = state_at_wavelength(&camera.lens, &camera.state, lambda_nm).ok()?;
    Some(Camera {
        state,
        ..camera.clone()
    })
}

/// Render time per sample relative to a thick, f64, non-dispersive render (module docs).
pub fn cost_per_sample(microlens: MicrolensModel, dispersion: bool, precision: Precision) -> f64 {
    let lens = match precision {
        Precision::F64 => SHARE_LENS,
        Precision::F32 => SHARE_LENS / F32_LENS_SPEEDUP,
    };
    let passes = if dispersion { 3.0 } else { 1.0 };
    let c = SHARE_MLA + SHARE_ACCUMULATION + passes * (lens + SHARE_SCENE);
    match microlens {
        MicrolensModel::Thick => c,
        MicrolensModel::Thin => c * THIN_RENDER_RATIO,
    }
}

/// Mean |ΔS| from sampling at `spp` with `microlenses` microlenses (module docs).
pub fn spp_noise_px(spp: u32, microlenses: f64) -> f64 {
    SPP_NOISE_K / (f64::from(spp) * microlenses).sqrt()
}

/// The smallest power-of-two spp whose noise is ≤ `budget_px`, if ≤ `max_spp`.
fn spp_for(budget_px: f64, microlenses: f64, max_spp: u32) -> Option<u32> {
    if budget_px <= 0.0 {
        return None;
    }
    let need = (SPP_NOISE_K / budget_px).powi(2) / microlenses;
    let mut spp = 1u32;
    while f64::from(spp) < need {
        spp = spp.checked_mul(2)?;
    }
    (spp <= max_spp).then_some(spp)
}

/// Microlenses on the sensor: the array's count clipped to what the sensor covers.
fn microlens_count(camera: &Camera) -> Result<f64, ToleranceError> {
    let m = camera
        .mla
        .ok_or_else(|| invalid("camera", "a conventional camera has no sub-aperture shift"))?;
    let across = |count: u32, size_mm: f64| f64::from(count).min(size_mm / m.mla.d_ml_mm);
    Ok(across(m.mla.count_x, camera.sensor.width_mm())
        * across(m.mla.count_y, camera.sensor.height_mm()))
}

/// What the renderer's rays say about the f32 trace and the housing.
struct RayChecks {
    /// Largest f32 − f64 deviation at the object planes, sub-aperture px.
    f32_px: f64,
    /// Fraction of the rays leaving the lens that hit the housing.
    blocked: Option<f64>,
}

/// The camera's rays (a pixel grid, four samples each, as the renderer draws them) traced
/// backwards through the main lens in f64 and f32: deviation at the object planes and housing
/// hits of the f64 rays.
fn ray_checks(
    camera: &Camera,
    objects_mm: &[Option<f64>],
    housing: Option<&World>,
) -> Result<RayChecks, ToleranceError> {
    let p = spc_params(camera)?;
    let (w, h) = (
        camera.sensor.width_px as usize,
        camera.sensor.height_px as usize,
    );
    let stride = ((w * h) as f64 / MAX_CHECK_PIXELS as f64)
        .sqrt()
        .ceil()
        .max(1.0) as usize;
    let rays = grid_camera_rays(camera, stride, 0, 4);
    if rays.is_empty() {
        return Err(invalid("camera", "no camera ray reaches the main lens"));
    }
    let t64 = BlockTracer::new(&camera.state, Precision::F64);
    let t32 = BlockTracer::new(&camera.state, Precision::F32);
    // Object planes in the lens frame and their scale to sub-aperture px (d/o / d_ML); a plane
    // at infinity compares directions (angle × d / d_ML).
    let planes: Vec<(Option<f64>, f64)> = objects_mm
        .iter()
        .map(|o| match o {
            Some(o) => (
                Some(camera.first_order.h_scene_z_mm - o),
                p.d_mm / o / p.d_ml_mm,
            ),
            None => (None, p.d_mm / p.d_ml_mm),
        })
        .collect();
    let (mut max_dev, mut passed, mut blocked) = (0.0f64, 0usize, 0usize);
    for chunk in rays.chunks(BLOCK) {
        let mut a = f64x::Block::from_rays(chunk);
        let mut b = a.clone();
        t64.trace(&mut a, Direction::Reverse);
        t32.trace(&mut b, Direction::Reverse);
        for l in 0..chunk.len() {
            if a.status[l] != ALIVE {
                continue;
            }
            passed += 1;
            let (oa, da) = (
                DVec3::new(a.ox[l], a.oy[l], a.oz[l]),
                DVec3::new(a.dx[l], a.dy[l], a.dz[l]),
            );
            if let Some(world) = housing {
                let (o, d) = scene_from_lens(camera.sensor_z_mm, oa, da);
                if world.scene.occluded(&crate::scene::Ray::new(o, d)) {
                    blocked += 1;
                }
            }
            if b.status[l] != ALIVE {
                continue;
            }
            let (ob, db) = (
                DVec3::new(b.ox[l], b.oy[l], b.oz[l]),
                DVec3::new(b.dx[l], b.dy[l], b.dz[l]),
            );
            for &(z, scale) in &planes {
                let dev = match z {
                    Some(z) => {
                        let pa = oa + da * ((z - oa.z) / da.z);
                        let pb = ob + db * ((z - ob.z) / db.z);
                        (pa - pb).truncate().length()
                    }
                    None => da.normalize().angle_between(db.normalize()),
                };
                max_dev = max_dev.max(dev * scale);
            }
        }
    }
    if passed == 0 {
        return Err(invalid(
            "camera",
            "no sampled camera ray passes the main lens",
        ));
    }
    Ok(RayChecks {
        f32_px: max_dev,
        blocked: housing.map(|_| blocked as f64 / passed as f64),
    })
}

/// The terms of the plan at the object distances.
struct Terms {
    thin_px: f64,
    dispersion_px: Option<f64>,
    resolution_px: f64,
}

fn truth_terms(camera: &Camera, objects_mm: &[Option<f64>]) -> Result<Terms, ToleranceError> {
    let opts = |n: u32| TruthOptions {
        rays_across: n,
        views: None,
    };
    let thin = with_microlens_model(camera, MicrolensModel::Thin);
    let thick = with_microlens_model(camera, MicrolensModel::Thick);
    let line = IndexLine::named(&camera.lens.index_line);
    let dispersed = line.and_then(|l| {
        Some((
            at_wavelength(&thick, l.long_nm)?,
            at_wavelength(&thick, l.short_nm)?,
        ))
    });
    let (mut thin_px, mut disp_px, mut resolution_px) = (0.0f64, 0.0f64, 0.0f64);
    for &o in objects_mm {
        // Each term on both grids: the first gives the estimate, their difference the
        // resolution.
        let term = |n: u32| -> Result<(f64, Option<f64>), ToleranceError> {
            let g = opts(n);
            let s_thick = exact_shift_px(&thick, o, &g)?;
            let d_thin = (exact_shift_px(&thin, o, &g)? - s_thick).abs();
            let d_disp = match &dispersed {
                Some((long, short)) => Some(
                    (exact_shift_px(long, o, &g)? - s_thick)
                        .abs()
                        .max((exact_shift_px(short, o, &g)? - s_thick).abs()),
                ),
                None => None,
            };
            Ok((d_thin, d_disp))
        };
        let (thin_a, disp_a) = term(TRUTH_RAYS_ACROSS[0])?;
        let (thin_b, disp_b) = term(TRUTH_RAYS_ACROSS[1])?;
        thin_px = thin_px.max(thin_a);
        resolution_px = resolution_px.max((thin_a - thin_b).abs());
        if let (Some(a), Some(b)) = (disp_a, disp_b) {
            disp_px = disp_px.max(a);
            resolution_px = resolution_px.max((a - b).abs());
        }
    }
    Ok(Terms {
        thin_px,
        dispersion_px: dispersed.map(|_| disp_px),
        resolution_px,
    })
}

/// One candidate: a combination of approximations and the spp that fits.
#[derive(Clone, Copy)]
struct Candidate {
    microlens: MicrolensModel,
    dispersion: bool,
    precision: Precision,
    spp: u32,
    approx_px: f64,
    cost: f64,
}

/// Plans the cheapest settings for `camera` (its MLA model in the file is ignored: the most
/// exact model is thick) with the scene's `objects_mm` (from H_scene; `None`: infinity) and its
/// `housing`, within `req` (see the module docs).
pub fn plan(
    camera: &Camera,
    objects_mm: &[Option<f64>],
    housing: Option<&World>,
    req: &ToleranceRequest,
) -> Result<Plan, ToleranceError> {
    let t = req.tolerance_px;
    if !(t.is_finite() && t > 0.0) {
        return Err(invalid(
            "tolerance_px",
            format!("must be a positive number of px, got {t}"),
        ));
    }
    if objects_mm.is_empty() {
        return Err(invalid("scene", "no object distance to plan for"));
    }
    if req.max_spp == 0 {
        return Err(invalid("max_spp", "must be ≥ 1"));
    }
    let refuse = |reason: String| ToleranceError::Refused {
        tolerance_px: t,
        reason,
    };
    let m = microlens_count(camera)?;
    let mut terms = truth_terms(camera, objects_mm)?;
    let dispersion_data = terms.dispersion_px.is_some();
    if req.undispersed {
        terms.dispersion_px = None;
    }
    if t <= terms.resolution_px {
        return Err(refuse(format!(
            "T is below the resolution of the exact-ray truth the plan is decided with (its thin/thick and dispersion terms move by {:.2e} px between a {}- and a {}-ray pupil grid): no approximation can be shown to stay within it",
            terms.resolution_px, TRUTH_RAYS_ACROSS[0], TRUTH_RAYS_ACROSS[1]
        )));
    }
    let rays = ray_checks(camera, objects_mm, housing)?;
    let f = req.fixed;
    let can_disperse = terms.dispersion_px.is_some();
    if f.dispersion == Some(true) && !can_disperse {
        return Err(invalid(
            "--dispersion",
            format!(
                "lens {:?} gives no dispersion data (index line {:?}, Abbe numbers)",
                camera.lens.name, camera.lens.index_line
            ),
        ));
    }
    let ctx = Search {
        t,
        m,
        max_spp: req.max_spp,
        thin_px: terms.thin_px,
        dispersion_px: terms.dispersion_px,
        f32_px: rays.f32_px,
    };
    let by = if f.given_by.is_empty() {
        "an explicit option"
    } else {
        f.given_by
    };
    let free = ctx.best(&Fixed::default());
    let Some(c) = ctx.best(&f) else {
        // The least the fixed settings force, before any sampling noise.
        let forced = ctx.forced_px(&f);
        let reason = match f.spp {
            _ if forced >= t => format!(
                "the settings fixed by {by} alone move S by {forced:.2e} px (thin microlenses {:.2e}, dispersion off {:.2e}, f32 {:.2e} px where fixed)",
                terms.thin_px,
                terms.dispersion_px.unwrap_or(0.0),
                rays.f32_px
            ),
            Some(s) => format!(
                "at the spp fixed by {by} ({s}) the sampling noise alone is {:.2e} px (≈ {SPP_NOISE_K}/√(spp·{m:.0}))",
                spp_noise_px(s, m)
            ),
            None => format!(
                "even at the largest spp allowed ({}) the sampling noise alone is {:.2e} px (≈ {SPP_NOISE_K}/√(spp·{m:.0}))",
                req.max_spp,
                spp_noise_px(req.max_spp, m)
            ),
        };
        return Err(refuse(reason));
    };
    let exact_disp = can_disperse;
    let exact_cost = cost_per_sample(MicrolensModel::Thick, exact_disp, Precision::F64);
    let saved = |mic, disp, prec| 1.0 - cost_per_sample(mic, disp, prec) / exact_cost;
    let (tp, dp, fp) = (terms.thin_px, terms.dispersion_px, rays.f32_px);
    // Why an approximation of effect `x` was taken or not; `planner` is the unconstrained pick.
    let verdict = |taken: bool, x: f64, user: Option<&str>, planner: &str| -> String {
        match user {
            Some(flag) => format!(
                "fixed by {} (the planner alone would pick {planner})",
                if f.given_by.is_empty() { flag } else { by }
            ),
            None if taken => format!("{x:.2e} px fits in T with the rest: taken"),
            None if x >= t => format!("{x:.2e} px alone exceeds T: not taken"),
            None => "below T, but the spp it would force costs more than it saves: not taken"
                .to_string(),
        }
    };
    let free_c = free.unwrap_or(c);
    let mut choices = Vec::new();
    let thin = c.microlens == MicrolensModel::Thin;
    choices.push(Choice {
        knob: Knob::Microlens,
        chosen: name_mla(c.microlens).into(),
        effect_px: Some(if thin { tp } else { 0.0 }),
        cost_saved: saved(c.microlens, exact_disp, Precision::F64),
        user_given: f.microlens.is_some(),
        why: format!(
            "|S_exact(thin) − S_exact(thick)| = {tp:.2e} px (exact-ray truth); {}; thin renders in {THIN_RENDER_RATIO:.3} × the thick time",
            verdict(thin, tp, f.microlens.map(|_| "--microlens"), name_mla(free_c.microlens))
        ),
    });
    choices.push(Choice {
        knob: Knob::Dispersion,
        chosen: on_off(c.dispersion).into(),
        effect_px: Some(if c.dispersion { 0.0 } else { dp.unwrap_or(0.0) }),
        cost_saved: saved(MicrolensModel::Thick, c.dispersion, Precision::F64),
        user_given: f.dispersion.is_some(),
        why: match dp {
            Some(d) => format!(
                "max |S_exact(λ) − S_exact(index line)| over the red and blue lines = {d:.2e} px; {}; dispersion traces the lens and queries the scene 3 ×",
                verdict(!c.dispersion, d, f.dispersion.map(|_| "--dispersion"), on_off(free_c.dispersion))
            ),
            None if dispersion_data => {
                "the most exact model asked for is undispersed (index-line channel mean)".into()
            }
            None => format!(
                "lens {:?} has no dispersion data: the most exact model is undispersed",
                camera.lens.name
            ),
        },
    });
    let f32 = c.precision == Precision::F32;
    choices.push(Choice {
        knob: Knob::TracePrecision,
        chosen: name_precision(c.precision).into(),
        effect_px: Some(if f32 { fp } else { 0.0 }),
        cost_saved: saved(MicrolensModel::Thick, exact_disp, c.precision),
        user_given: f.precision.is_some(),
        why: format!(
            "the camera's rays traced in f32 land ≤ {fp:.2e} sub-aperture px from f64 at the object planes; {}; f32 traces the lens {F32_LENS_SPEEDUP:.2} × faster",
            verdict(f32, fp, f.precision.map(|_| "--trace-precision"), name_precision(free_c.precision))
        ),
    });
    let housing_on = rays.blocked.is_some_and(|b| b > 0.0);
    if let Some(b) = rays.blocked {
        choices.push(Choice {
            knob: Knob::Housing,
            chosen: on_off(housing_on).into(),
            effect_px: if housing_on { None } else { Some(0.0) },
            cost_saved: 0.0,
            user_given: false,
            why: if housing_on {
                format!(
                    "blocks {:.2} % of the sampled rays leaving the lens: it vignettes, its effect on S is not estimated cheaply, so it is kept",
                    100.0 * b
                )
            } else {
                "blocks none of the sampled rays leaving the lens: dropped (saves its occlusion queries, not in the cost model)".into()
            },
        });
    }
    let noise = spp_noise_px(c.spp, m);
    let default_noise = spp_noise_px(RENDER_DEFAULT_SPP, m);
    let spp_why = match f.spp {
        Some(_) => format!(
            "fixed by {} (the planner alone would pick {})",
            if f.given_by.is_empty() { "--spp" } else { by },
            free_c.spp
        ),
        None => format!(
            "the smallest power of two within the rest of T after {:.2e} px of approximations",
            c.approx_px
        ),
    };
    choices.push(Choice {
        knob: Knob::Spp,
        chosen: c.spp.to_string(),
        effect_px: Some(noise),
        cost_saved: 1.0 - f64::from(c.spp) / f64::from(RENDER_DEFAULT_SPP),
        user_given: f.spp.is_some(),
        why: format!(
            "sampling noise {SPP_NOISE_K}/√(spp·M) = {noise:.2e} px with M = {m:.0} microlenses ({default_noise:.2e} at {RENDER_DEFAULT_SPP} spp); {spp_why}; saving against {RENDER_DEFAULT_SPP} spp"
        ),
    });
    Ok(Plan {
        tolerance_px: t,
        objects_mm: objects_mm.to_vec(),
        microlenses: m,
        spp: c.spp,
        microlens: c.microlens,
        dispersion: c.dispersion,
        precision: c.precision,
        housing: housing_on,
        thin_effect_px: tp,
        dispersion_effect_px: dp,
        f32_effect_px: fp,
        housing_blocked_fraction: rays.blocked,
        spp_noise_px: noise,
        total_px: c.approx_px + noise,
        truth_resolution_px: terms.resolution_px,
        cost_ratio: c.cost / (f64::from(RENDER_DEFAULT_SPP) * exact_cost),
        choices,
    })
}

/// The candidates' search: every combination of approximations with the smallest spp that fits.
struct Search {
    t: f64,
    m: f64,
    max_spp: u32,
    thin_px: f64,
    dispersion_px: Option<f64>,
    f32_px: f64,
}

impl Search {
    /// The smallest sum of approximations the settings fixed in `f` force.
    fn forced_px(&self, f: &Fixed) -> f64 {
        let mut px = 0.0;
        if f.microlens == Some(MicrolensModel::Thin) {
            px += self.thin_px;
        }
        if f.dispersion == Some(false) {
            px += self.dispersion_px.unwrap_or(0.0);
        }
        if f.precision == Some(Precision::F32) {
            px += self.f32_px;
        }
        px
    }

    /// The cheapest candidate honouring `f` (from the most exact down: a tie keeps the more
    /// exact one).
    fn best(&self, f: &Fixed) -> Option<Candidate> {
        let mut best: Option<Candidate> = None;
        for microlens in [MicrolensModel::Thick, MicrolensModel::Thin] {
            for dispersion in [true, false] {
                for precision in [Precision::F64, Precision::F32] {
                    if f.microlens.is_some_and(|x| x != microlens)
                        || f.dispersion.is_some_and(|x| x != dispersion)
                        || f.precision.is_some_and(|x| x != precision)
                        || (dispersion && self.dispersion_px.is_none())
                    {
                        continue;
                    }
                    let mut approx_px = 0.0;
                    if microlens == MicrolensModel::Thin {
                        approx_px += self.thin_px;
                    }
                    if !dispersion {
                        approx_px += self.dispersion_px.unwrap_or(0.0);
                    }
                    if precision == Precision::F32 {
                        approx_px += self.f32_px;
                    }
                    let spp = match f.spp {
                        Some(s) => (approx_px + spp_noise_px(s, self.m) <= self.t).then_some(s),
                        None => spp_for(self.t - approx_px, self.m, self.max_spp),
                    };
                    let Some(spp) = spp else { continue };
                    let cost = f64::from(spp) * cost_per_sample(microlens, dispersion, precision);
                    if best.is_none_or(|b| cost < b.cost * (1.0 - 1e-9)) {
                        best = Some(Candidate {
                            microlens,
                            dispersion,
                            precision,
                            spp,
                            approx_px,
                            cost,
                        });
                    }
                }
            }
        }
        best
    }
}

fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}

fn name_precision(p: Precision) -> &'static str {
    match p {
        Precision::F64 => "f64",
        Precision::F32 => "f32",
    }
}

fn name_mla(m: MicrolensModel) -> &'static str {
    match m {
        MicrolensModel::Thick => "thick",
        MicrolensModel::Thin => "thin",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cost model's ratios by hand: dispersion on = 0.25 + 3·0.75 = 2.5; f32 saves
    /// 0.43·(1 − 2.8/4.6) of an undispersed sample.
    #[test]
    fn cost_model_by_hand() {
        let c = |m, d, p| cost_per_sample(m, d, p);
        assert!((c(MicrolensModel::Thick, false, Precision::F64) - 1.0).abs() < 1e-12);
        assert!((c(MicrolensModel::Thick, true, Precision::F64) - 2.5).abs() < 1e-12);
        let f32 = 1.0 - 0.43 * (1.0 - 2.8 / 4.6);
        assert!((c(MicrolensModel::Thick, false, Precision::F32) - f32).abs() < 1e-12);
        assert!((c(MicrolensModel::Thin, false, Precision::F64) - 40.0 / 41.0).abs() < 1e-12);
    }

    /// spp_for: the smallest power of two with K/√(spp·M) ≤ budget, by direct search.
    #[test]
    fn spp_is_the_smallest_power_of_two_that_fits() {
        let m = 43.0 * 43.0;
        for budget in [0.02, 0.005, 0.001, 3e-4] {
            let spp = spp_for(budget, m, 1 << 20).unwrap();
            assert!(spp.is_power_of_two());
            assert!(SPP_NOISE_K / (f64::from(spp) * m).sqrt() <= budget);
            if spp > 1 {
                assert!(SPP_NOISE_K / (f64::from(spp / 2) * m).sqrt() > budget);
            }
        }
        assert_eq!(spp_for(1e-6, m, 4096), None);
        assert_eq!(spp_for(-1.0, m, 4096), None);
    }
}
