//! What diffraction changes (issue 27, item 4): the Siemens-star MTF of refocused images with
//! diffraction off, Airy and HURB, the f-number at which a microlens becomes diffraction-limited
//! at the pixel, and Experiment II repeated on a small-pixel sensor with diffraction on and off.
//!
//! ## Conventions
//! - Every diffracted render here is monochrome at [`WAVELENGTH_NM`] (550 nm), diffraction at the
//!   main lens's stop and at the microlens apertures ([`crate::optics::diffraction`]); the glasses
//!   keep their index-line indices, so only the diffraction angles depend on the wavelength.
//! - **MTF along circles** ([`star_mtf`]): on a circle of radius r (px) about the star's centre a
//!   star of N dark and N bright sectors is a square wave of N periods per turn, spatial frequency
//!   ν = N/(2π r) cycles/px. The image is sampled at 720 points on the circle (bilinear), and the
//!   modulation is the N-th Fourier amplitude over the mean, divided by that of the ideal target
//!   (a 0/1 square wave: 4/π). ν is in cycles per pixel of the image measured: for a refocused image
//!   one pixel is one microlens pitch d_ML.
//! - **Diffraction-limited microlens** ([`airy_limit_f_number`]): the Airy radius 1.22 λ N of the
//!   microlens (N = f_m/d_ML) exceeds one pixel s_px beyond N* = s_px/(1.22 λ).
//! - Shifts are in the paper's sign ([`super::measure::PAPER_FROM_LIGHTFIELD`]).
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::measure::{
    render_mono_with, shift_search_options, star_world, target_distances_mm, to_planar_mono,
    MeasureConfig, PAPER_FROM_LIGHTFIELD,
};
use super::report::{self, fmt_opt, fmt_sig, Curve, Panel, Table};
use super::setups::{build_setup, find_setup, invalid, BuiltSetup, HarnessError};
use super::ExperimentError;
use crate::camera::truth::exact_shift_px;
use crate::camera::{Camera, Sensor, TruthOptions};
use crate::lightfield::{
    search_shift, DecodeOptions, Decoder, FocusMeasure, LightField, PlanarImage, RefocusMethod,
    Refocuser,
};
use crate::model::{refocus, SpcParams};
use crate::optics::batch::Precision;
use crate::optics::diffraction::{DiffractionMode, DiffractionSettings};
use crate::render::{Job, RenderSettings, SceneRadiance, UniformEmitter};
use crate::scene::{SceneFile, World};

/// Wavelength of every diffracted render of the section, and of the stability map's N* (nm).
pub const WAVELENGTH_NM: f64 = 550.0;

/// The modes compared, in table order.
pub const MODES: [DiffractionMode; 3] = [
    DiffractionMode::Off,
    DiffractionMode::Airy,
    DiffractionMode::Hurb,
];

/// N* = s_px / (1.22 λ): the f-number beyond which the Airy radius 1.22 λ N exceeds one pixel.
pub fn airy_limit_f_number(s_px_mm: f64, wavelength_nm: f64) -> f64 {
    s_px_mm / (1.22 * wavelength_nm * 1e-6)
}

/// The microlens f-number f_m / d_ML of a camera's model parameters.
pub fn microlens_f_number(p: &SpcParams) -> f64 {
    p.f_m_mm / p.d_ml_mm
}

/// MTF of a diffraction-limited system with a circular pupil (incoherent light) at ν/ν_c, where
/// ν_c = 1/(λ N): (2/π)(acos x − x √(1 − x²)), 0 beyond the cutoff.
pub fn diffraction_mtf(nu_over_cutoff: f64) -> f64 {
    let x = nu_over_cutoff.abs();
    if x >= 1.0 {
        return 0.0;
    }
    (2.0 / std::f64::consts::PI) * (x.acos() - x * (1.0 - x * x).sqrt())
}

/// The diffraction settings of this section's renders for `mode` (stop and microlenses, 550 nm).
pub fn diffraction_settings(mode: DiffractionMode) -> DiffractionSettings {
    DiffractionSettings {
        mode,
        wavelength_nm: Some(WAVELENGTH_NM),
        ..DiffractionSettings::default()
    }
}

/// Renders `scene` through `camera` at `spp` (tiles of 32 px, f64 trace) with diffraction `mode`
/// and returns the channel-mean image. `Off` is exactly [`render_mono_with`].
pub fn render_mono_diffracted(
    camera: &Camera,
    scene: &dyn SceneRadiance,
    spp: u32,
    seed: u64,
    mode: DiffractionMode,
) -> Result<PlanarImage, HarnessError> {
    if mode == DiffractionMode::Off {
        return render_mono_with(camera, scene, spp, seed, Precision::F64);
    }
    let settings = RenderSettings {
        spp,
        seed,
        tile_px: 32,
        diffraction: diffraction_settings(mode),
        ..RenderSettings::default()
    };
    let outcome = Job::in_memory(camera, scene, settings).run(&|_| {}, &AtomicBool::new(false))?;
    Ok(to_planar_mono(&outcome.image))
}

/// One point of a measured MTF curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MtfPoint {
    /// Circle radius (px of the image measured).
    pub radius_px: f64,
    /// Spatial frequency N/(2π r) (cycles/px).
    pub frequency_cyc_per_px: f64,
    /// Modulation relative to the ideal target.
    pub mtf: f64,
}

fn bilinear(img: &PlanarImage, x: f64, y: f64) -> f64 {
    let (w, h) = (img.width, img.height);
    let xf = x.clamp(0.0, (w - 1) as f64);
    let yf = y.clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (
        (xf.floor() as usize).min(w - 1),
        (yf.floor() as usize).min(h - 1),
    );
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (tx, ty) = (xf - x0 as f64, yf - y0 as f64);
    let at = |x: usize, y: usize| f64::from(img.data[y * w + x]);
    (1.0 - ty) * ((1.0 - tx) * at(x0, y0) + tx * at(x1, y0))
        + ty * ((1.0 - tx) * at(x0, y1) + tx * at(x1, y1))
}

/// Modulation of the `spokes`-th harmonic on the circle of radius `r` about `centre` (px,
/// `(x, y)`, pixel centres at integers), relative to an ideal 0/1 square wave (see module docs).
pub fn circle_modulation(img: &PlanarImage, centre: [f64; 2], spokes: u32, r: f64) -> f64 {
    const SAMPLES: usize = 720;
    let (mut sum, mut re, mut im) = (0.0, 0.0, 0.0);
    for q in 0..SAMPLES {
        let theta = 2.0 * std::f64::consts::PI * q as f64 / SAMPLES as f64;
        let (s, c) = theta.sin_cos();
        let v = bilinear(img, centre[0] + r * c, centre[1] + r * s);
        let (sn, cn) = (f64::from(spokes) * theta).sin_cos();
        sum += v;
        re += v * cn;
        im += v * sn;
    }
    let mean = sum / SAMPLES as f64;
    if mean <= 0.0 {
        return 0.0;
    }
    let amplitude = 2.0 * re.hypot(im) / SAMPLES as f64;
    amplitude / mean * std::f64::consts::PI / 4.0
}

/// The MTF of a Siemens star of `spokes` dark sectors centred at `centre` in channel 0 of `img`,
/// one point per radius (ascending radii give descending frequencies; the result is sorted by
/// ascending frequency).
pub fn star_mtf(img: &PlanarImage, centre: [f64; 2], spokes: u32, radii: &[f64]) -> Vec<MtfPoint> {
    let mut pts: Vec<MtfPoint> = radii
        .iter()
        .map(|&r| MtfPoint {
            radius_px: r,
            frequency_cyc_per_px: f64::from(spokes) / (2.0 * std::f64::consts::PI * r),
            mtf: circle_modulation(img, centre, spokes, r),
        })
        .collect();
    pts.sort_by(|a, b| a.frequency_cyc_per_px.total_cmp(&b.frequency_cyc_per_px));
    pts
}

/// The centre (within ±`reach` px of `guess`, steps of 0.125 px) that maximises the modulation on
/// the circle of radius `r`: the star's centre in the image to a fraction of a pixel.
pub fn find_star_centre(
    img: &PlanarImage,
    guess: [f64; 2],
    spokes: u32,
    r: f64,
    reach: f64,
) -> [f64; 2] {
    let steps = (reach / 0.125).round() as i32;
    let mut best = (f64::NEG_INFINITY, guess);
    for a in -steps..=steps {
        for b in -steps..=steps {
            let c = [
                guess[0] + 0.125 * f64::from(a),
                guess[1] + 0.125 * f64::from(b),
            ];
            let m = circle_modulation(img, c, spokes, r);
            if m > best.0 {
                best = (m, c);
            }
        }
    }
    best.1
}

/// The lowest frequency at which the MTF (sorted by frequency) falls to 0.5, interpolated linearly;
/// `None` when it stays above.
pub fn mtf50(points: &[MtfPoint]) -> Option<f64> {
    points.windows(2).find_map(|w| {
        let (a, b) = (w[0], w[1]);
        (a.mtf >= 0.5 && b.mtf < 0.5).then(|| {
            a.frequency_cyc_per_px
                + (a.mtf - 0.5) / (a.mtf - b.mtf)
                    * (b.frequency_cyc_per_px - a.frequency_cyc_per_px)
        })
    })
}

/// Settings of the section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiffractionConfig {
    /// Setup of the MTF and the small-pixel Experiment II.
    pub setup: String,
    /// Dark sectors of the MTF star.
    pub spokes: u32,
    /// The MTF star stands where Eq. 6 gives this shift (px, paper sign).
    pub star_shift_px: f64,
    /// spp of the star images.
    pub spp: u32,
    /// spp of the white images (one per mode: the decoder sees the camera it calibrates).
    pub white_spp: u32,
    /// Microlenses across (both sensors).
    pub microlenses: u32,
    /// Small-pixel sensor preset ([`Sensor::preset`]); a centred square of
    /// `microlenses` × 9 px of it is used.
    pub small_sensor: String,
    /// Target distances of the small-pixel Experiment II.
    pub n_distances: usize,
    /// Largest |S| (px) they are chosen for.
    pub max_abs_shift_px: f64,
    /// Views per axis decoded.
    pub views: Option<usize>,
    /// Rays across the pupil of S_exact ([`TruthOptions::rays_across`]).
    pub truth_rays_across: u32,
    /// Render seed.
    pub seed: u64,
}

impl DiffractionConfig {
    /// Quick: 43 microlenses, 12 spokes, 16 spp, 5 distances.
    pub fn quick() -> Self {
        Self {
            setup: "sironar".into(),
            spokes: 12,
            star_shift_px: 0.4,
            spp: 16,
            white_spp: 16,
            microlenses: 43,
            small_sensor: "imx264".into(),
            n_distances: 5,
            max_abs_shift_px: 0.6,
            views: Some(5),
            truth_rays_across: 40,
            seed: 1,
        }
    }

    /// Paper scale: 129 microlenses, 24 spokes, 7 distances.
    pub fn full() -> Self {
        Self {
            spokes: 24,
            white_spp: 32,
            microlenses: 129,
            n_distances: 7,
            max_abs_shift_px: 0.8,
            truth_rays_across: 80,
            ..Self::quick()
        }
    }
}

/// One mode's refocused-star MTF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StarMtf {
    /// Diffraction mode.
    pub mode: DiffractionMode,
    /// Sharpest shift found by the search, refocused at (px, paper sign).
    pub shift_px: f64,
    /// MTF points, ascending frequency (cycles per microlens pitch).
    pub points: Vec<MtfPoint>,
    /// MTF50 (cycles per microlens pitch).
    pub mtf50_cyc_per_px: Option<f64>,
    /// Wall time of the white image and star render (s).
    pub render_s: f64,
}

/// One distance of the small-pixel Experiment II.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmallPixelPoint {
    /// Distance (mm from H_scene).
    pub o_mm: f64,
    /// Eq. 6 (px).
    pub s_eq6_px: f64,
    /// Exact on-axis shift (px; `NaN` if the trace failed).
    pub s_exact_px: f64,
    /// Measured S per mode, in [`SmallPixelExp2::modes`] order (px).
    pub s_measured_px: [f64; 2],
}

/// Experiment II on the small-pixel sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SmallPixelExp2 {
    /// The sensor used (a crop of the preset).
    pub sensor: Sensor,
    /// The setup's parameters on it.
    pub params: SpcParams,
    /// Microlens f-number f_m/d_ML.
    pub microlens_f_number: f64,
    /// N* = s_px/(1.22 λ).
    pub airy_limit_f_number: f64,
    /// Airy radius of the microlens, 1.22 λ N (µm).
    pub microlens_airy_radius_um: f64,
    /// The two modes (off, airy).
    pub modes: [DiffractionMode; 2],
    /// Per distance.
    pub points: Vec<SmallPixelPoint>,
    /// Render wall time per mode (s).
    pub render_s: [f64; 2],
}

/// The section's result (cached as JSON by `reproduce`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiffractionResult {
    /// Setup.
    pub setup: String,
    /// Settings.
    pub config: DiffractionConfig,
    /// Distance of the MTF star (mm from H_scene).
    pub star_o_mm: f64,
    /// MTF per mode.
    pub mtf: Vec<StarMtf>,
    /// Small-pixel Experiment II; `None` when the setup cannot be built on that sensor (reason in
    /// `small_pixel_skipped`).
    pub small_pixel: Option<SmallPixelExp2>,
    /// Why the small-pixel run was skipped.
    pub small_pixel_skipped: Option<String>,
    /// Wall time (s).
    pub wall_s: f64,
}

fn decode_opts(setup: &BuiltSetup, views: Option<usize>) -> DecodeOptions {
    DecodeOptions {
        pitch_hint_px: Some(f64::from(setup.design.pixels_per_microlens)),
        views,
        ..DecodeOptions::default()
    }
}

/// The MTF star: `spokes` sectors, its disc 0.9 of the field of view across, at `o_mm`.
fn mtf_star_world(setup: &BuiltSetup, o_mm: f64, spokes: u32) -> Result<World, HarnessError> {
    let field_mm = setup.camera.sensor.width_mm() * o_mm / setup.params.d_mm;
    let z = super::measure::scene_z_mm(setup, o_mm);
    let text = format!(
        "[[object]]\ntarget = \"siemens-star\"\nspokes = {spokes}\nsize_mm = {}\ntranslate = [0.0, 0.0, {z}]\n",
        0.9 * field_mm
    );
    let path = Path::new("<diffraction MTF star>");
    Ok(SceneFile::parse(&text, path)?.build(Path::new("."), path)?)
}

/// The decoder of `setup` from a white image rendered in `mode`.
fn decoder_in(
    setup: &BuiltSetup,
    mode: DiffractionMode,
    spp: u32,
    seed: u64,
    views: Option<usize>,
) -> Result<Decoder, HarnessError> {
    let white = render_mono_diffracted(&setup.camera, &UniformEmitter([1.0; 3]), spp, seed, mode)?;
    Ok(Decoder::from_white(&white, &decode_opts(setup, views))?)
}

/// The refocused-star MTF of every mode of [`MODES`]: the star at the distance where Eq. 6 gives
/// `cfg.star_shift_px`, each mode with its own white image and sharpest shift; returns that
/// distance (mm) and the curves. The star's centre is found once, on the `off` image.
pub fn star_mtfs(
    setup: &BuiltSetup,
    cfg: &DiffractionConfig,
    progress: &dyn Fn(&str),
) -> Result<(f64, Vec<StarMtf>), HarnessError> {
    let p = setup.params;
    let o = refocus::distance_mm(&p, cfg.star_shift_px)?;
    let world = mtf_star_world(setup, o, cfg.spokes)?;
    let search =
        shift_search_options(&p, &[o], RefocusMethod::PhaseShift, FocusMeasure::Laplacian)?;
    let mut out = Vec::new();
    let mut centre = None;
    for mode in MODES {
        progress(&format!(
            "MTF star at {o:.1} mm, diffraction {}",
            mode.name()
        ));
        let t = Instant::now();
        let decoder = decoder_in(setup, mode, cfg.white_spp, cfg.seed, cfg.views)?;
        let raw = render_mono_diffracted(&setup.camera, &world, cfg.spp, cfg.seed + 1, mode)?;
        let render_s = t.elapsed().as_secs_f64();
        let lf: LightField = decoder.decode(&raw)?.luminance();
        let est = search_shift(&lf, &search)?;
        let img = Refocuser::new(&lf, RefocusMethod::PhaseShift).refocus(est.shift_px)?;
        let half = 0.5 * img.width.min(img.height) as f64;
        // The disc is 0.9 of the field across; stay 2 px inside it and inside the refocus border.
        let r_max = 0.9 * half - 2.0;
        let r_min = (f64::from(cfg.spokes) / std::f64::consts::PI).max(2.0);
        if r_max <= r_min {
            return Err(invalid(
                "diffraction MTF",
                format!(
                    "image {}×{} px too small for {} spokes",
                    img.width, img.height, cfg.spokes
                ),
            ));
        }
        let c = *centre.get_or_insert_with(|| {
            let guess = [
                0.5 * (img.width as f64 - 1.0),
                0.5 * (img.height as f64 - 1.0),
            ];
            find_star_centre(&img, guess, cfg.spokes, 0.5 * (r_min + r_max), 1.5)
        });
        let n = ((r_max - r_min) / 0.5).floor() as usize;
        let radii: Vec<f64> = (0..=n).map(|k| r_min + 0.5 * k as f64).collect();
        let points = star_mtf(&img, c, cfg.spokes, &radii);
        out.push(StarMtf {
            mode,
            shift_px: PAPER_FROM_LIGHTFIELD * est.shift_px,
            mtf50_cyc_per_px: mtf50(&points),
            points,
            render_s,
        });
    }
    Ok((o, out))
}

/// The small-pixel sensor: a centred square crop of the preset, `microlenses` × 9 px across.
fn small_sensor(cfg: &DiffractionConfig) -> Result<Sensor, HarnessError> {
    let preset = Sensor::preset(&cfg.small_sensor).map_err(|source| HarnessError::Camera {
        setup: "(small-pixel sensor)".into(),
        source: Box::new(source),
    })?;
    let side = (cfg.microlenses * 9)
        .min(preset.width_px)
        .min(preset.height_px);
    Ok(Sensor {
        width_px: side,
        height_px: side,
        ..preset
    })
}

/// Experiment II (S against o) on the small-pixel sensor, diffraction off and Airy.
fn small_pixel_exp2(
    lenses_dir: &Path,
    cfg: &DiffractionConfig,
    progress: &dyn Fn(&str),
) -> Result<SmallPixelExp2, HarnessError> {
    let sensor = small_sensor(cfg)?;
    let setup = build_setup(find_setup(&cfg.setup)?, lenses_dir, sensor, cfg.microlenses)?;
    let p = setup.params;
    let mcfg = MeasureConfig {
        n_distances: cfg.n_distances,
        max_abs_shift_px: cfg.max_abs_shift_px,
        ..MeasureConfig::quick()
    };
    let distances = target_distances_mm(&p, &mcfg)?;
    let search = shift_search_options(
        &p,
        &distances,
        RefocusMethod::PhaseShift,
        FocusMeasure::Laplacian,
    )?;
    let worlds = distances
        .iter()
        .map(|&o| star_world(&setup, o))
        .collect::<Result<Vec<_>, _>>()?;
    let modes = [DiffractionMode::Off, DiffractionMode::Airy];
    let mut measured = [Vec::new(), Vec::new()];
    let mut render_s = [0.0; 2];
    for (m, &mode) in modes.iter().enumerate() {
        let t = Instant::now();
        let decoder = decoder_in(&setup, mode, cfg.white_spp, cfg.seed, cfg.views)?;
        for (q, w) in worlds.iter().enumerate() {
            progress(&format!(
                "small pixels ({:.2} µm): star {}/{}, diffraction {}",
                sensor.s_px_mm * 1e3,
                q + 1,
                worlds.len(),
                mode.name()
            ));
            let raw =
                render_mono_diffracted(&setup.camera, w, cfg.spp, cfg.seed + 1 + q as u64, mode)?;
            let lf = decoder.decode(&raw)?.luminance();
            measured[m].push(PAPER_FROM_LIGHTFIELD * search_shift(&lf, &search)?.shift_px);
        }
        render_s[m] = t.elapsed().as_secs_f64();
    }
    let truth = TruthOptions {
        rays_across: cfg.truth_rays_across,
        views: cfg.views,
    };
    let mut points = Vec::new();
    for (q, &o) in distances.iter().enumerate() {
        points.push(SmallPixelPoint {
            o_mm: o,
            s_eq6_px: refocus::shift_px(&p, o)?,
            s_exact_px: exact_shift_px(&setup.camera, Some(o), &truth).unwrap_or(f64::NAN),
            s_measured_px: [measured[0][q], measured[1][q]],
        });
    }
    let n_ml = microlens_f_number(&p);
    Ok(SmallPixelExp2 {
        sensor,
        params: p,
        microlens_f_number: n_ml,
        airy_limit_f_number: airy_limit_f_number(sensor.s_px_mm, WAVELENGTH_NM),
        microlens_airy_radius_um: 1.22 * WAVELENGTH_NM * 1e-3 * n_ml,
        modes,
        points,
        render_s,
    })
}

/// Runs the section on `setup` (the MTF; on the setup's own sensor) and the small-pixel
/// Experiment II (the same setup re-designed on [`DiffractionConfig::small_sensor`]).
pub fn run(
    setup: &BuiltSetup,
    lenses_dir: &Path,
    cfg: &DiffractionConfig,
    progress: &dyn Fn(&str),
) -> Result<DiffractionResult, HarnessError> {
    let t = Instant::now();
    let (star_o_mm, mtf) = star_mtfs(setup, cfg, progress)?;
    let (small_pixel, small_pixel_skipped) = match small_pixel_exp2(lenses_dir, cfg, progress) {
        Ok(r) => (Some(r), None),
        Err(e) => {
            progress(&format!("small-pixel Experiment II skipped: {e}"));
            (None, Some(e.to_string()))
        }
    };
    Ok(DiffractionResult {
        setup: setup.spec.name.to_string(),
        config: cfg.clone(),
        star_o_mm,
        mtf,
        small_pixel,
        small_pixel_skipped,
        wall_s: t.elapsed().as_secs_f64(),
    })
}

/// Files written by [`write_outputs`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiffractionFiles {
    /// `mtf.csv`.
    pub mtf_csv: PathBuf,
    /// `mtf.png`.
    pub mtf_png: PathBuf,
    /// `small-pixel-exp2.csv` and `.png` (when measured).
    pub small_pixel: Option<(PathBuf, PathBuf)>,
}

const MODE_COLOURS: [(u8, u8, u8); 3] = [(31, 119, 180), (214, 39, 40), (44, 160, 44)];

/// Writes `dir/mtf.csv`, `dir/mtf.png` and the small-pixel Experiment II's CSV and plot.
pub fn write_outputs(
    r: &DiffractionResult,
    dir: &Path,
) -> Result<DiffractionFiles, ExperimentError> {
    report::ensure_dir(dir)?;
    let mut t = Table::new("mtf", &["mode", "radius_px", "frequency_cyc_per_px", "mtf"]);
    for m in &r.mtf {
        for p in &m.points {
            t.push(vec![
                m.mode.name().to_string(),
                format!("{:.3}", p.radius_px),
                format!("{:.5}", p.frequency_cyc_per_px),
                format!("{:.5}", p.mtf),
            ])?;
        }
    }
    let mtf_csv = dir.join("mtf.csv");
    t.write_csv(&mtf_csv)?;
    let mtf_png = dir.join("mtf.png");
    let curves = r
        .mtf
        .iter()
        .zip(MODE_COLOURS.iter().cycle())
        .map(|(m, &rgb)| Curve {
            label: format!("diffraction {}", m.mode.name()),
            rgb,
            samples: m
                .points
                .iter()
                .map(|p| (p.frequency_cyc_per_px, Some(p.mtf)))
                .collect(),
        })
        .collect();
    report::plot_panels(
        &mtf_png,
        &format!("{}: refocused star, {} spokes", r.setup, r.config.spokes),
        &[Panel {
            title: format!("MTF along circles, {WAVELENGTH_NM} nm"),
            x_label: "cycles per microlens pitch".into(),
            y_label: "MTF".into(),
            curves,
            points: Vec::new(),
        }],
    )?;
    let small_pixel = match &r.small_pixel {
        Some(s) => Some(write_small_pixel(s, dir)?),
        None => None,
    };
    Ok(DiffractionFiles {
        mtf_csv,
        mtf_png,
        small_pixel,
    })
}

fn write_small_pixel(
    s: &SmallPixelExp2,
    dir: &Path,
) -> Result<(PathBuf, PathBuf), ExperimentError> {
    let mut t = Table::new(
        "small_pixel_exp2",
        &[
            "o_mm",
            "s_eq6_px",
            "s_exact_px",
            "s_measured_off_px",
            "s_measured_airy_px",
        ],
    );
    for p in &s.points {
        t.push(vec![
            format!("{:.3}", p.o_mm),
            format!("{:.5}", p.s_eq6_px),
            format!("{:.5}", p.s_exact_px),
            format!("{:.5}", p.s_measured_px[0]),
            format!("{:.5}", p.s_measured_px[1]),
        ])?;
    }
    let csv = dir.join("small-pixel-exp2.csv");
    t.write_csv(&csv)?;
    let png = dir.join("small-pixel-exp2.png");
    let series = |label: &str, rgb, f: &dyn Fn(&SmallPixelPoint) -> f64| Curve {
        label: label.to_string(),
        rgb,
        samples: s.points.iter().map(|p| (p.o_mm, Some(f(p)))).collect(),
    };
    let curves_s = vec![
        series("Eq. 6", (0, 0, 0), &|p| p.s_eq6_px),
        series("S_exact", (148, 103, 189), &|p| p.s_exact_px),
        series("measured, off", MODE_COLOURS[0], &|p| p.s_measured_px[0]),
        series("measured, airy", MODE_COLOURS[1], &|p| p.s_measured_px[1]),
    ];
    let curves_d = vec![
        series("S_exact − Eq. 6", (148, 103, 189), &|p| {
            p.s_exact_px - p.s_eq6_px
        }),
        series("off − Eq. 6", MODE_COLOURS[0], &|p| {
            p.s_measured_px[0] - p.s_eq6_px
        }),
        series("airy − Eq. 6", MODE_COLOURS[1], &|p| {
            p.s_measured_px[1] - p.s_eq6_px
        }),
    ];
    report::plot_panels(
        &png,
        &format!(
            "Experiment II on {:.2} µm pixels (microlens f/{:.2}, N* = {:.2})",
            s.sensor.s_px_mm * 1e3,
            s.microlens_f_number,
            s.airy_limit_f_number
        ),
        &[
            Panel {
                title: "S against o".into(),
                x_label: "o (mm)".into(),
                y_label: "S (px)".into(),
                curves: curves_s,
                points: Vec::new(),
            },
            Panel {
                title: "S − Eq. 6".into(),
                x_label: "o (mm)".into(),
                y_label: "ΔS (px)".into(),
                curves: curves_d,
                points: Vec::new(),
            },
        ],
    )?;
    Ok((csv, png))
}

fn mean_abs(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v.filter(|x| x.is_finite()) {
        s += x.abs();
        n += 1;
    }
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

/// The `REPORT.md` section.
pub fn section_md(
    r: &DiffractionResult,
    files: &DiffractionFiles,
    out: &Path,
) -> Result<String, HarnessError> {
    let mut t = Table::new(
        "diffraction_mtf",
        &[
            "diffraction",
            "refocused at S (px)",
            "MTF50 (cycles / microlens)",
            "MTF at lowest ν",
            "render (s)",
        ],
    );
    for m in &r.mtf {
        t.push(vec![
            m.mode.name().to_string(),
            fmt_sig(m.shift_px, 4),
            fmt_opt(m.mtf50_cyc_per_px, 3),
            m.points.first().map_or("—".into(), |p| {
                format!("{:.3} at {:.3}", p.mtf, p.frequency_cyc_per_px)
            }),
            format!("{:.1}", m.render_s),
        ])?;
    }
    let mut md = format!(
        "`{}`, monochrome at {WAVELENGTH_NM} nm, diffraction at the stop and the microlenses. A Siemens \
         star of {} spokes at {:.1} mm (Eq. 6: S = {} px) is rendered, decoded with a white image of \
         the same mode, refocused at its sharpest shift and its modulation measured along circles \
         (ν = N/(2πr) cycles per microlens pitch) ([data]({}), [plot]({})).\n\n{}\n![MTF]({})\n\n",
        r.setup,
        r.config.spokes,
        r.star_o_mm,
        r.config.star_shift_px,
        report::rel_link(&files.mtf_csv, out),
        report::rel_link(&files.mtf_png, out),
        t.to_markdown(),
        report::rel_link(&files.mtf_png, out),
    );
    match (&r.small_pixel, &files.small_pixel) {
        (Some(s), Some((csv, png))) => {
            let mut t = Table::new(
                "small_pixel_exp2",
                &[
                    "o (mm)",
                    "Eq. 6 (px)",
                    "S_exact (px)",
                    "measured, off (px)",
                    "measured, airy (px)",
                    "airy − off (px)",
                ],
            );
            for p in &s.points {
                t.push(vec![
                    fmt_sig(p.o_mm, 5),
                    format!("{:.4}", p.s_eq6_px),
                    format!("{:.4}", p.s_exact_px),
                    format!("{:.4}", p.s_measured_px[0]),
                    format!("{:.4}", p.s_measured_px[1]),
                    format!("{:+.4}", p.s_measured_px[1] - p.s_measured_px[0]),
                ])?;
            }
            let err = |m: usize| mean_abs(s.points.iter().map(|p| p.s_measured_px[m] - p.s_eq6_px));
            let err_x =
                |m: usize| mean_abs(s.points.iter().map(|p| p.s_measured_px[m] - p.s_exact_px));
            md.push_str(&format!(
                "**Experiment II on small pixels.** `{}` re-designed on a {} × {} px crop of the `{}` \
                 preset ({:.2} µm pixels): microlens f/{:.2}, Airy radius 1.22 λN = {:.2} µm = {:.2} px \
                 (diffraction-limited beyond N* = {:.2}). Mean |S − Eq. 6|: off {:.4} px, airy {:.4} px; \
                 mean |S − S_exact|: off {:.4} px, airy {:.4} px. Renders: off {:.1} s, airy {:.1} s \
                 ([data]({}), [plot]({})).\n\n{}\n![small pixels]({})\n",
                r.config.setup,
                s.sensor.width_px,
                s.sensor.height_px,
                r.config.small_sensor,
                s.sensor.s_px_mm * 1e3,
                s.microlens_f_number,
                s.microlens_airy_radius_um,
                s.microlens_airy_radius_um * 1e-3 / s.sensor.s_px_mm,
                s.airy_limit_f_number,
                err(0),
                err(1),
                err_x(0),
                err_x(1),
                s.render_s[0],
                s.render_s[1],
                report::rel_link(csv, out),
                report::rel_link(png, out),
                t.to_markdown(),
                report::rel_link(png, out),
            ));
        }
        _ => md.push_str(&format!(
            "Experiment II on small pixels: skipped ({}).\n",
            r.small_pixel_skipped.as_deref().unwrap_or("not run")
        )),
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form at its landmarks: 1 at 0, 0 at the cutoff, and π/4-free mid value
    /// (2/π)(π/3 − √3/4) ≈ 0.3910 at ν_c/2.
    #[test]
    fn diffraction_mtf_landmarks() {
        assert!((diffraction_mtf(0.0) - 1.0).abs() < 1e-12);
        assert_eq!(diffraction_mtf(1.0), 0.0);
        let mid = (2.0 / std::f64::consts::PI) * (std::f64::consts::FRAC_PI_3 - 3f64.sqrt() / 4.0);
        assert!((diffraction_mtf(0.5) - mid).abs() < 1e-12);
        assert!((mid - 0.3910).abs() < 1e-4);
    }

    /// An ideal, unfiltered 0/1 star sampled point-wise has modulation 1 on every circle well
    /// inside the image (the estimator's normalisation).
    #[test]
    fn ideal_star_has_unit_modulation() {
        let (w, spokes) = (401usize, 8u32);
        let c = 200.0;
        let mut data = vec![0f32; w * w];
        for y in 0..w {
            for x in 0..w {
                let th = (y as f64 - c)
                    .atan2(x as f64 - c)
                    .rem_euclid(2.0 * std::f64::consts::PI);
                let sector = std::f64::consts::PI / f64::from(spokes);
                data[y * w + x] = ((th / sector).floor() as i64 % 2) as f32;
            }
        }
        let img = PlanarImage::new(w, w, 1, data).unwrap();
        for r in [60.0, 120.0, 180.0] {
            let m = circle_modulation(&img, [c, c], spokes, r);
            assert!((m - 1.0).abs() < 0.02, "r {r}: {m}");
        }
        let found = find_star_centre(&img, [c + 0.5, c - 0.5], spokes, 40.0, 1.0);
        assert!(
            (found[0] - c).abs() <= 0.25 && (found[1] - c).abs() <= 0.25,
            "{found:?}"
        );
    }

    #[test]
    fn airy_limit_is_pixel_over_1_22_lambda() {
        // 20 µm at 550 nm: 29.8; 3.45 µm: 5.14.
        assert!((airy_limit_f_number(0.020, 550.0) - 29.806).abs() < 1e-3);
        assert!((airy_limit_f_number(0.00345, 550.0) - 5.1416).abs() < 1e-3);
    }
}
