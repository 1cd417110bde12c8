//! Experiment II–IV measurements by rendering (paper Sec. 5.2): a white image and Siemens-star
//! images at a range of distances are rendered through a setup, decoded, and
//! - **S for known o** (Exp. II, III, V): for every distance, the sharpest shift by line search
//!   ([`search_shift`], variance of the Laplacian by default);
//! - **o for preset S** (Exp. II, Eq. 7): every light field of the distance stack is refocused at
//!   the preset shift ([`sharpest_of_stack`](crate::lightfield::sharpest_of_stack)); each image's score is divided by its own best score
//!   from the forward search, the best normalised score and its neighbours give a parabola-refined
//!   stack index, turned into a distance by linear interpolation of 1/o between neighbouring stack
//!   distances (S is close to linear in 1/o);
//! - **o(S̃) for known o** (Exp. IV): as before, at the X = 0 shift S̃(o) of Eq. 9.
//!
//! ## Sign
//! [`crate::lightfield`] samples view `(k, l)` at `+S·(k − kc, l − lc)`; the paper's S (and
//! [`crate::model`]) is positive for objects nearer than o_f. Under a microlens the pixel at +x sees
//! the −x side of the exit pupil (the microlens images the pupil inverted), so the two conventions
//! differ in sign: `S_paper = PAPER_FROM_LIGHTFIELD · S_lightfield` with
//! [`PAPER_FROM_LIGHTFIELD`] = −1. This was verified by rendering (a star nearer than o_f is sharp
//! at a negative light-field shift; see `tests/experiments_quick.rs`).
//!
//! ## Choice of distances
//! The ground-truth distances are chosen so the expected shifts are spread evenly over
//! `[−max_abs_shift_px, +max_abs_shift_px]` (finite focus; limited to beyond-infinity shifts) or
//! `(0, max_abs_shift_px]` (infinite focus): o_q = o(S_q) by Eq. 7, with the far end capped at
//! [`FAR_CAP_FINITE_OF`]·o_f or [`FAR_CAP_INFINITE_F`]·f_M. The model only picks where
//! the targets stand; every measured value comes from the images.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::exp4::TildeMeasurement;
use super::image_cache::ImageCache;
use super::setups::{invalid, BuiltSetup, HarnessError};
use crate::camera::Camera;
use crate::lightfield::{
    search_shift, sharpest_of_stack_prefiltered, DecodeOptions, Decoder, FocusMeasure, LightField,
    PlanarImage, RefocusMethod, SearchOptions, ShiftRange,
};
use crate::model::pertuz::ShiftDistance;
use crate::model::{refocus, SpcParams};
use crate::optics::batch::Precision;
use crate::render::{Image, Job, RenderSettings, SceneRadiance, UniformEmitter};
use crate::scene::{SceneFile, World};

/// `S_paper = PAPER_FROM_LIGHTFIELD · S_lightfield` (see the module docs).
pub const PAPER_FROM_LIGHTFIELD: f64 = -1.0;

/// Farthest target at infinity focus, in units of f_M.
pub const FAR_CAP_INFINITE_F: f64 = 40.0;
/// Farthest target at finite focus, in units of o_f.
pub const FAR_CAP_FINITE_OF: f64 = 4.0;

/// Measurement settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasureConfig {
    /// Samples per pixel of the star images.
    pub spp: u32,
    /// Samples per pixel of the white image.
    pub white_spp: u32,
    /// Number of target distances.
    pub n_distances: usize,
    /// Number of preset shifts for the o(S) search.
    pub n_preset_shifts: usize,
    /// Largest |S| (px, paper sign) the distances are chosen for.
    pub max_abs_shift_px: f64,
    /// Render seed.
    pub seed: u64,
    /// Refocusing method.
    pub method: RefocusMethod,
    /// Focus measure.
    pub measure: FocusMeasure,
    /// Views per axis decoded (odd); `None`: all pixels under a microlens. Fewer views drop the
    /// partially lit pixels at the rim of the microlens images, whose effective pupil position lies
    /// inside the nominal one (a baseline bias).
    pub views: Option<usize>,
    /// Focus-measure pre-filter σ (px) of the shift and stack searches
    /// ([`SearchOptions::prefilter_sigma_px`]); `None`: the paper's unfiltered measure.
    #[serde(default)]
    pub prefilter_sigma_px: Option<f64>,
}

/// Default focus-measure pre-filter σ (px) of Experiment II–IV: on the star's aliased views the
/// paper's unfiltered measure is biased by up to ±0.035 px (synthetic light field of the star,
/// `tests/lightfield_shift_bias.rs`: mean |error| 0.0087 px over |S| ≤ 0.8); σ = 2 px leaves
/// 0.0017 px.
pub const DEFAULT_PREFILTER_SIGMA_PX: f64 = 2.0;

impl MeasureConfig {
    /// Quick settings: 7 distances, 16 spp, white at 32 spp.
    pub fn quick() -> Self {
        Self {
            spp: 16,
            white_spp: 32,
            n_distances: 7,
            n_preset_shifts: 5,
            max_abs_shift_px: 0.6,
            seed: 1,
            method: RefocusMethod::PhaseShift,
            measure: FocusMeasure::default(),
            views: Some(5),
            prefilter_sigma_px: Some(DEFAULT_PREFILTER_SIGMA_PX),
        }
    }

    /// Paper-scale settings: 15 distances, 16 spp, white at 32 spp. At paper scale 16 spp measures
    /// S within 3·10⁻⁴ px of 64 spp (Sironar at 500 mm, three distances: 1.9, 2.2 and 2.8·10⁻⁴
    /// px; 4 spp: up to 8.8·10⁻⁴), ten times below the smallest effect the experiments resolve;
    /// the speed-against-accuracy study re-measures this on every full run.
    pub fn full() -> Self {
        Self {
            spp: 16,
            white_spp: 32,
            n_distances: 15,
            n_preset_shifts: 11,
            max_abs_shift_px: 0.8,
            ..Self::quick()
        }
    }
}

/// One setup's measurements (all shifts in the paper's sign).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetupMeasurement {
    /// Setup name.
    pub name: String,
    /// The camera's model parameters.
    pub params: SpcParams,
    /// The settings used.
    pub config: MeasureConfig,
    /// Ground-truth distances, ascending (mm from H_scene).
    pub distances_mm: Vec<f64>,
    /// Measured shift for each distance (Exp. II/III/V input).
    pub measured_shifts: Vec<ShiftDistance>,
    /// Searches whose optimum lay at the edge of the searched range (unreliable), by distance index.
    pub shift_at_range_edge: Vec<bool>,
    /// Measured distance for each preset shift (Exp. II, Eq. 7).
    pub measured_distances: Vec<ShiftDistance>,
    /// Preset shifts whose sharpest light field was an end of the stack (no distance measured).
    pub preset_shifts_excluded: Vec<f64>,
    /// Exp. IV: distance found sharpest at S̃(o), for each o with an interior pick.
    pub tilde: Vec<TildeMeasurement>,
    /// Exp. IV distances whose pick was an end of the stack (excluded).
    pub tilde_excluded_mm: Vec<f64>,
    /// Wall time spent rendering (s).
    pub render_s: f64,
    /// Wall time spent decoding and searching (s).
    pub search_s: f64,
}

/// Mono planar image of a rendered RGB image (channel mean).
pub fn to_planar_mono(img: &Image) -> PlanarImage {
    PlanarImage {
        width: img.width,
        height: img.height,
        channels: 1,
        data: img.mono(),
    }
}

/// Scene-frame z (from the sensor, +z toward the scene) of an object `o_mm` in front of H_scene.
pub fn scene_z_mm(setup: &BuiltSetup, o_mm: f64) -> f64 {
    let c = &setup.camera;
    c.sensor_z_mm - (c.first_order.h_scene_z_mm - o_mm)
}

/// A Siemens star (4 spokes) at `o_mm`, large enough for its disc to cover the field of view.
pub fn star_world(setup: &BuiltSetup, o_mm: f64) -> Result<World, HarnessError> {
    let p = &setup.params;
    if !(o_mm.is_finite() && o_mm > p.f_main_mm) {
        return Err(invalid(
            format!("{}: star at {o_mm} mm", setup.spec.name),
            "no real image (o ≤ f_M)",
        ));
    }
    // Same apparent size at every distance (projection through H onto the MLA at scale d/o), so
    // the focus scores of different images are comparable.
    let field_mm = setup.camera.sensor.width_mm() * o_mm / p.d_mm;
    let size = 1.2 * field_mm * std::f64::consts::SQRT_2;
    let z = scene_z_mm(setup, o_mm);
    let text = format!(
        "[[object]]\ntarget = \"siemens-star\"\nspokes = 4\nsize_mm = {size}\ntranslate = [0.0, 0.0, {z}]\n"
    );
    let path = std::path::Path::new("<experiment star>");
    Ok(SceneFile::parse(&text, path)?.build(std::path::Path::new("."), path)?)
}

/// Renders `scene` through the setup's camera at `spp` samples per pixel (tiles of 32 px) and
/// returns the channel-mean image.
pub fn render_mono(
    setup: &BuiltSetup,
    scene: &dyn SceneRadiance,
    spp: u32,
    seed: u64,
) -> Result<PlanarImage, HarnessError> {
    render_mono_with(&setup.camera, scene, spp, seed, Precision::F64)
}

/// [`render_mono`] for any camera, with the main-lens trace in `precision`.
pub fn render_mono_with(
    camera: &Camera,
    scene: &dyn SceneRadiance,
    spp: u32,
    seed: u64,
    precision: Precision,
) -> Result<PlanarImage, HarnessError> {
    let settings = RenderSettings {
        spp,
        seed,
        tile_px: 32,
        trace_precision: precision,
        ..RenderSettings::default()
    };
    let outcome = Job::in_memory(camera, scene, settings).run(&|_| {}, &AtomicBool::new(false))?;
    Ok(to_planar_mono(&outcome.image))
}

/// The ground-truth distances (ascending) for `setup` (see the module docs).
pub fn target_distances_mm(p: &SpcParams, cfg: &MeasureConfig) -> Result<Vec<f64>, HarnessError> {
    let n = cfg.n_distances;
    if n < 3 {
        return Err(invalid("n_distances", format!("{n}: need at least 3")));
    }
    let smax = cfg.max_abs_shift_px;
    // The far end is capped (40 f_M at infinity focus, 4 o_f otherwise): beyond, o is so sensitive
    // to S that relative distance differences say more about the search than about the model.
    let (s_lo, s_hi) = if p.is_focused_at_infinity() {
        let s_far = refocus::shift_px(p, FAR_CAP_INFINITE_F * p.f_main_mm)?;
        (s_far.min(0.5 * smax), smax)
    } else {
        // Beyond infinity there is no object: keep shifts above 90 % of S(∞).
        let s_inf = refocus::shift_at_infinity_px(p)?;
        let s_far = refocus::shift_px(p, FAR_CAP_FINITE_OF * p.focus_distance_mm()?)?;
        ((-smax).max(0.9 * s_inf).max(s_far), smax)
    };
    let mut o: Vec<f64> = (0..n)
        .map(|q| {
            let s = s_lo + (s_hi - s_lo) * q as f64 / (n - 1) as f64;
            refocus::distance_mm(p, s)
        })
        .collect::<Result<_, _>>()?;
    o.sort_by(f64::total_cmp);
    Ok(o)
}

/// The distance whose image is sharpest at light-field shift `shift_lf`. Each image's score is
/// divided by its own best score (from the forward search), so images whose content scores higher
/// at any focus do not win; the best normalised score and its neighbours give a parabola vertex
/// (sub-index), turned into a distance linearly in 1/o. `None` when the best is an end of the stack.
fn pick_distance(
    stack: &[LightField],
    best_scores: &[f64],
    distances_mm: &[f64],
    shift_lf: f64,
    cfg: &MeasureConfig,
) -> Result<Option<f64>, HarnessError> {
    let pick = sharpest_of_stack_prefiltered(
        stack,
        shift_lf,
        cfg.method,
        cfg.measure,
        cfg.prefilter_sigma_px,
    )?;
    let norm: Vec<f64> = pick
        .scores
        .iter()
        .zip(best_scores)
        .map(|(s, b)| if *b > 0.0 { s / b } else { 0.0 })
        .collect();
    let n = norm.len();
    let index = (0..n)
        .max_by(|&a, &b| norm[a].total_cmp(&norm[b]))
        .unwrap_or(0);
    if index == 0 || index + 1 >= n {
        return Ok(None);
    }
    let (fm, f0, fp) = (norm[index - 1], norm[index], norm[index + 1]);
    let den = fm - 2.0 * f0 + fp;
    let refined = if den < 0.0 {
        index as f64 + (0.5 * (fm - fp) / den).clamp(-0.5, 0.5)
    } else {
        index as f64
    };
    Ok(distance_of_index(distances_mm, refined))
}

/// Distance of a fractional stack index (linear in 1/o between neighbours).
fn distance_of_index(distances_mm: &[f64], refined: f64) -> Option<f64> {
    let n = distances_mm.len();
    if n < 2 {
        return None;
    }
    let lo = refined.floor().clamp(0.0, (n - 2) as f64) as usize;
    let t = refined - lo as f64;
    let inv = (1.0 - t) / distances_mm[lo] + t / distances_mm[lo + 1];
    Some(1.0 / inv)
}

/// Search options of the forward shift search for targets at `distances_mm`: one range (light-field
/// sign) for all distances, the model shifts S(o) (Eq. 6) padded by 0.25 px + 10 % of their span
/// on both sides, so the range depends only on where the targets stand, never on the images.
pub fn shift_search_options(
    p: &SpcParams,
    distances_mm: &[f64],
    method: RefocusMethod,
    measure: FocusMeasure,
) -> Result<SearchOptions, HarnessError> {
    let s_model: Vec<f64> = distances_mm
        .iter()
        .map(|&o| refocus::shift_px(p, o))
        .collect::<Result<_, _>>()?;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &s_model {
        lo = lo.min(*s);
        hi = hi.max(*s);
    }
    let margin = 0.25 + 0.1 * (hi - lo);
    let (a, b) = (
        PAPER_FROM_LIGHTFIELD * (lo - margin),
        PAPER_FROM_LIGHTFIELD * (hi + margin),
    );
    let range = ShiftRange::new(a.min(b), a.max(b))?;
    Ok(SearchOptions {
        method,
        measure,
        ..SearchOptions::new(range)
    })
}

/// Image `k` of a setup's measurement (see [`super::image_cache`]): `k = 0` the white image at
/// `white_spp`, `k = q + 1` the star at the q-th target distance at `spp`, seed `seed + 1 + q`.
pub fn measurement_image(
    setup: &BuiltSetup,
    cfg: &MeasureConfig,
    k: usize,
) -> Result<PlanarImage, HarnessError> {
    if k == 0 {
        return render_mono(setup, &UniformEmitter([1.0; 3]), cfg.white_spp, cfg.seed);
    }
    let distances_mm = target_distances_mm(&setup.params, cfg)?;
    let q = k - 1;
    let Some(&o) = distances_mm.get(q) else {
        return Err(invalid(
            format!("{}: image {k}", setup.spec.name),
            format!(
                "the measurement has images 0 (white) to {} (stars)",
                distances_mm.len()
            ),
        ));
    };
    let world = star_world(setup, o)?;
    render_mono(setup, &world, cfg.spp, cfg.seed + 1 + q as u64)
}

/// Image `k` from `images` if it is there, else rendered ([`measurement_image`]).
fn image_or_render(
    setup: &BuiltSetup,
    cfg: &MeasureConfig,
    images: Option<&ImageCache>,
    k: usize,
) -> Result<PlanarImage, HarnessError> {
    if let Some(img) = images.map(|c| c.load(k)).transpose()?.flatten() {
        return Ok(img);
    }
    measurement_image(setup, cfg, k)
}

/// Renders, decodes and measures one setup. `progress` receives short status lines.
pub fn measure_setup(
    setup: &BuiltSetup,
    cfg: &MeasureConfig,
    progress: &dyn Fn(&str),
) -> Result<SetupMeasurement, HarnessError> {
    measure_setup_with(setup, cfg, None, progress)
}

/// [`measure_setup`], taking every image found in `images` (rendered earlier, e.g. by Slurm array
/// tasks) instead of rendering it; the results are the same, the images being deterministic.
pub fn measure_setup_with(
    setup: &BuiltSetup,
    cfg: &MeasureConfig,
    images: Option<&ImageCache>,
    progress: &dyn Fn(&str),
) -> Result<SetupMeasurement, HarnessError> {
    let p = setup.params;
    let name = setup.spec.name;
    let distances_mm = target_distances_mm(&p, cfg)?;
    let t0 = Instant::now();
    progress(&format!("{name}: white image ({} spp)", cfg.white_spp));
    let white = image_or_render(setup, cfg, images, 0)?;
    let opts = DecodeOptions {
        pitch_hint_px: Some(f64::from(setup.design.pixels_per_microlens)),
        views: cfg.views,
        ..DecodeOptions::default()
    };
    let decoder = Decoder::from_white(&white, &opts)?;
    let mut render_s = t0.elapsed().as_secs_f64();
    let mut search_s = 0.0;

    let search = SearchOptions {
        prefilter_sigma_px: cfg.prefilter_sigma_px,
        ..shift_search_options(&p, &distances_mm, cfg.method, cfg.measure)?
    };

    let mut stack: Vec<LightField> = Vec::with_capacity(distances_mm.len());
    let mut measured_shifts = Vec::new();
    let mut shift_at_range_edge = Vec::new();
    let mut best_scores = Vec::new();
    for (q, &o) in distances_mm.iter().enumerate() {
        progress(&format!(
            "{name}: star {}/{} at {o:.1} mm ({} spp)",
            q + 1,
            distances_mm.len(),
            cfg.spp
        ));
        let t = Instant::now();
        let raw = image_or_render(setup, cfg, images, q + 1)?;
        render_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let lf = decoder.decode(&raw)?.luminance();
        let est = search_shift(&lf, &search)?;
        search_s += t.elapsed().as_secs_f64();
        measured_shifts.push(ShiftDistance {
            s_px: PAPER_FROM_LIGHTFIELD * est.shift_px,
            o_mm: o,
        });
        shift_at_range_edge.push(est.at_range_edge);
        best_scores.push(est.score);
        stack.push(lf);
    }

    let t = Instant::now();
    progress(&format!("{name}: inverse search (o for preset S, Exp. IV)"));
    // Preset shifts: evenly inside the second-smallest … second-largest measured shift.
    let mut ms: Vec<f64> = measured_shifts.iter().map(|m| m.s_px).collect();
    ms.sort_by(f64::total_cmp);
    let (p_lo, p_hi) = (ms[1], ms[ms.len() - 2]);
    let np = cfg.n_preset_shifts.max(2);
    let mut measured_distances = Vec::new();
    let mut preset_shifts_excluded = Vec::new();
    for q in 0..np {
        let s = p_lo + (p_hi - p_lo) * q as f64 / (np - 1) as f64;
        match pick_distance(
            &stack,
            &best_scores,
            &distances_mm,
            PAPER_FROM_LIGHTFIELD * s,
            cfg,
        )? {
            Some(o) => measured_distances.push(ShiftDistance { s_px: s, o_mm: o }),
            None => preset_shifts_excluded.push(s),
        }
    }
    let mut tilde = Vec::new();
    let mut tilde_excluded_mm = Vec::new();
    for &o in &distances_mm {
        let s_t = refocus::shift_x0_px(&p, o)?;
        match pick_distance(
            &stack,
            &best_scores,
            &distances_mm,
            PAPER_FROM_LIGHTFIELD * s_t,
            cfg,
        )? {
            Some(om) => tilde.push(TildeMeasurement {
                o_true_mm: o,
                o_measured_mm: om,
            }),
            None => tilde_excluded_mm.push(o),
        }
    }
    search_s += t.elapsed().as_secs_f64();
    Ok(SetupMeasurement {
        name: name.to_string(),
        params: p,
        config: *cfg,
        distances_mm,
        measured_shifts,
        shift_at_range_edge,
        measured_distances,
        preset_shifts_excluded,
        tilde,
        tilde_excluded_mm,
        render_s,
        search_s,
    })
}
