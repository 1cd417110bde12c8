//! The study: the knobs one after another on one setup, each variant through [`measure`].
use std::path::Path;
use std::time::Instant;

use super::knob::{Knob, MainLensModel, Setting};
use super::pipeline::{measure, Input, Measured};
use super::result::{mean_abs_diff, rows_against, TradeoffResult, Variant};
use super::settings::TradeoffConfig;
use super::trace::compare_trace_precision;
use crate::camera::mla::MicrolensModel;
use crate::camera::truth::{exact_shift_px, TruthOptions};
use crate::camera::Camera;
use crate::experiments::diffraction::render_mono_diffracted;
use crate::experiments::measure::{
    render_mono, render_mono_with, shift_search_options, star_world, target_distances_mm,
    MeasureConfig,
};
use crate::experiments::setups::{invalid, BuiltSetup, HarnessError};
use crate::lightfield::{
    DecodeOptions, Decoder, FocusMeasure, Interpolation, LightField, PlanarImage, RefocusMethod,
    SearchOptions,
};
use crate::model::{refocus, SpcParams};
use crate::optics::batch::Precision;
use crate::render::tolerance::with_microlens_model;
use crate::render::UniformEmitter;
use crate::scene::World;

/// Pupil grid of the exact-ray truth at the study's distances (as the quick error budget).
const TRUTH_RAYS_ACROSS: u32 = 60;

/// Runs the study on `setup` (built with the thick MLA); `lenses_dir` resolves the thin-MLA twin.
pub fn run_study(
    setup: &BuiltSetup,
    lenses_dir: &Path,
    cfg: &TradeoffConfig,
    progress: &dyn Fn(&str),
) -> Result<TradeoffResult, HarnessError> {
    cfg.check()?;
    let t_all = Instant::now();
    let p = setup.params;
    let mcfg = MeasureConfig {
        n_distances: cfg.n_distances,
        max_abs_shift_px: cfg.max_abs_shift_px,
        ..MeasureConfig::quick()
    };
    let distances_mm = target_distances_mm(&p, &mcfg)?;
    let eq6: Vec<f64> = distances_mm
        .iter()
        .map(|&o| refocus::shift_px(&p, o))
        .collect::<Result<_, _>>()?;
    let search = shift_search_options(
        &p,
        &distances_mm,
        RefocusMethod::PhaseShift,
        FocusMeasure::Laplacian,
    )?;
    let worlds = distances_mm
        .iter()
        .map(|&o| star_world(setup, o))
        .collect::<Result<Vec<_>, _>>()?;
    let name = &setup.spec.name;
    progress(&format!("{name}: white image ({} spp)", cfg.white_spp));
    let white = render_mono(setup, &UniformEmitter([1.0; 3]), cfg.white_spp, cfg.seed)?;
    let study = Study {
        setup,
        cfg,
        worlds,
        decoder: Decoder::from_white(&white, &decode_opts(setup, cfg, Interpolation::Auto))?,
        white,
        search,
        progress,
    };
    let mut rows = Vec::new();
    let mut knob_rows = |knob: Knob, variants: Vec<Variant>| -> Result<(), HarnessError> {
        rows.extend(rows_against(knob, variants, cfg, &eq6)?);
        Ok(())
    };

    let spp = study.spp()?;
    let base = spp.variant(Setting::Spp(cfg.base_spp))?;
    let reference = spp.variant(Setting::Spp(cfg.reference_spp()))?;
    knob_rows(Knob::Spp, spp.variants.clone())?;
    knob_rows(
        Knob::RefocusFocusMeasure,
        study.refocus_focus_measure(&spp.reference_light_fields)?,
    )?;
    knob_rows(
        Knob::DecodeInterpolation,
        study.decode_interpolation(&spp.reference_raws)?,
    )?;
    let thin = study.thin_mla(lenses_dir)?;
    let thin_measured_shift_change_px = thin
        .shifts_px
        .iter()
        .zip(&base.shifts_px)
        .map(|(a, b)| a - b)
        .sum::<f64>()
        / thin.shifts_px.len() as f64;
    let thin_predicted_shift_change_px =
        study.thin_predicted_shift_change_px(&distances_mm, &eq6)?;
    let thick = Variant {
        setting: Setting::Mla(MicrolensModel::Thick),
        label: Setting::Mla(MicrolensModel::Thick).label(),
        ..base
    };
    knob_rows(Knob::MlaModel, vec![thin, thick])?;
    knob_rows(Knob::TracePrecision, study.trace_precision()?)?;
    progress(&format!("{name}: f32 vs f64 on the camera's rays"));
    let trace = compare_trace_precision(setup, &distances_mm, cfg.trace_pixel_stride, cfg.seed)?;
    let exact = Variant {
        setting: Setting::MainLens(MainLensModel::ExactTrace),
        label: Setting::MainLens(MainLensModel::ExactTrace).label(),
        at_range_edge: 0,
        ..reference
    };
    knob_rows(
        Knob::MainLensModel,
        vec![paraxial(&p, &distances_mm, &eq6)?, exact],
    )?;
    knob_rows(Knob::Diffraction, study.diffraction()?)?;

    // The exact-ray truth at the distances (thick and thin camera): the optics' reference.
    progress(&format!("{name}: exact-ray truth at the distances"));
    let truth = TruthOptions {
        rays_across: TRUTH_RAYS_ACROSS,
        views: cfg.views,
    };
    let thin_camera = with_microlens_model(&setup.camera, MicrolensModel::Thin);
    let exact_at = |camera: &Camera| -> Result<Vec<f64>, HarnessError> {
        distances_mm
            .iter()
            .map(|&o| {
                exact_shift_px(camera, Some(o), &truth)
                    .map_err(|e| invalid(format!("{name}: exact shift at {o} mm"), e.to_string()))
            })
            .collect()
    };
    let exact_shifts_px = exact_at(&setup.camera)?;
    let thin_exact = exact_at(&thin_camera)?;
    let thin_exact_shift_change_px = Some(
        thin_exact
            .iter()
            .zip(&exact_shifts_px)
            .map(|(a, b)| a - b)
            .sum::<f64>()
            / exact_shifts_px.len().max(1) as f64,
    );
    for row in &mut rows {
        row.error_vs_exact_px = Some(mean_abs_diff(&row.shifts_px, &exact_shifts_px).0);
    }

    Ok(TradeoffResult {
        setup: name.to_string(),
        params: p,
        config: cfg.clone(),
        distances_mm,
        eq6_shifts_px: eq6,
        rows,
        thin_predicted_shift_change_px,
        thin_measured_shift_change_px,
        exact_shifts_px,
        thin_exact_shift_change_px,
        trace,
        wall_s: t_all.elapsed().as_secs_f64(),
    })
}

/// What the knobs share: the setup, the star scenes, the white image and its decoder, the search.
struct Study<'a> {
    setup: &'a BuiltSetup,
    cfg: &'a TradeoffConfig,
    /// One star scene per distance.
    worlds: Vec<World>,
    /// White image of the thick-MLA camera.
    white: PlanarImage,
    /// Its decoder (automatic interpolation, the harness's).
    decoder: Decoder,
    /// Phase-shift + Laplacian over the distances' shift range.
    search: SearchOptions,
    progress: &'a dyn Fn(&str),
}

/// The spp variants, with the reference spp's images kept for the knobs that reuse them.
struct SppOutcome {
    variants: Vec<Variant>,
    reference_raws: Vec<PlanarImage>,
    reference_light_fields: Vec<LightField>,
}

impl SppOutcome {
    fn variant(&self, setting: Setting) -> Result<Variant, HarnessError> {
        self.variants
            .iter()
            .find(|v| v.setting == setting)
            .cloned()
            .ok_or_else(|| invalid("tradeoff", format!("spp {} not measured", setting.name())))
    }
}

impl Study<'_> {
    fn name(&self) -> &str {
        self.setup.spec.name
    }

    /// The star images of `camera` at `spp` in `precision`, through `decoder`, timed as `knob`.
    fn render_variant(
        &self,
        knob: Knob,
        camera: &Camera,
        spp: u32,
        precision: Precision,
        decoder: &Decoder,
    ) -> Result<Measured, HarnessError> {
        let render = |q: usize| {
            render_mono_with(
                camera,
                &self.worlds[q],
                spp,
                self.cfg.star_seed(q),
                precision,
            )
        };
        let input = Input::Render {
            n: self.worlds.len(),
            render: &render,
        };
        measure(knob.timed(), input, decoder, &self.search)
    }

    /// Knob 1: spp: every spp of the settings, thick MLA, f64.
    fn spp(&self) -> Result<SppOutcome, HarnessError> {
        let mut variants = Vec::new();
        let mut last = None;
        for setting in Knob::Spp.settings(self.cfg) {
            let Setting::Spp(spp) = setting else {
                return Err(foreign(setting));
            };
            (self.progress)(&format!("{}: spp {spp}", self.name()));
            let m = self.render_variant(
                Knob::Spp,
                &self.setup.camera,
                spp,
                Precision::F64,
                &self.decoder,
            )?;
            variants.push(variant(setting, setting.label(), &m));
            last = Some(m);
        }
        let last = last.ok_or_else(|| invalid("tradeoff spp", "no spp to render"))?;
        Ok(SppOutcome {
            variants,
            reference_raws: last.raws,
            reference_light_fields: last.light_fields,
        })
    }

    /// Knob 2: refocus method × focus measure, on the reference light fields.
    fn refocus_focus_measure(&self, lfs: &[LightField]) -> Result<Vec<Variant>, HarnessError> {
        (self.progress)(&format!(
            "{}: refocus methods × focus measures",
            self.name()
        ));
        let knob = Knob::RefocusFocusMeasure;
        let mut variants = Vec::new();
        for setting in knob.settings(self.cfg) {
            let Setting::Refocus { method, measure: m } = setting else {
                return Err(foreign(setting));
            };
            let opts = SearchOptions {
                method,
                measure: m,
                ..self.search
            };
            let r = measure(knob.timed(), Input::LightFields(lfs), &self.decoder, &opts)?;
            variants.push(variant(setting, setting.label(), &r));
        }
        Ok(variants)
    }

    /// Knob 3: decode interpolation, on the reference raw images.
    fn decode_interpolation(&self, raws: &[PlanarImage]) -> Result<Vec<Variant>, HarnessError> {
        (self.progress)(&format!("{}: decode interpolation", self.name()));
        let knob = Knob::DecodeInterpolation;
        let mut variants = Vec::new();
        for setting in knob.settings(self.cfg) {
            let Setting::Decode(interp) = setting else {
                return Err(foreign(setting));
            };
            let dec = Decoder::from_white(&self.white, &decode_opts(self.setup, self.cfg, interp))?;
            let label = format!("{} ({:?})", setting.name(), dec.mode()).to_lowercase();
            let m = measure(knob.timed(), Input::Raw(raws), &dec, &self.search)?;
            variants.push(variant(setting, label, &m));
        }
        Ok(variants)
    }

    /// Knob 4: the thin MLA at the base spp, the camera re-resolved with thin microlenses, its
    /// own white image and decoder, the same seeds.
    fn thin_mla(&self, lenses_dir: &Path) -> Result<Variant, HarnessError> {
        let (name, cfg) = (self.name(), self.cfg);
        (self.progress)(&format!("{name}: thin MLA ({} spp)", cfg.base_spp));
        let thin = self.thin_setup(lenses_dir)?;
        let thin_white = render_mono(&thin, &UniformEmitter([1.0; 3]), cfg.white_spp, cfg.seed)?;
        let thin_decoder = Decoder::from_white(
            &thin_white,
            &decode_opts(self.setup, cfg, Interpolation::Auto),
        )?;
        let m = self.render_variant(
            Knob::MlaModel,
            &thin.camera,
            cfg.base_spp,
            Precision::F64,
            &thin_decoder,
        )?;
        let setting = Setting::Mla(MicrolensModel::Thin);
        Ok(variant(setting, setting.label(), &m))
    }

    /// The setup with its camera's microlenses made thin.
    fn thin_setup(&self, lenses_dir: &Path) -> Result<BuiltSetup, HarnessError> {
        let name = self.name();
        let mut file = self.setup.design.file.clone();
        let mla = file
            .mla
            .as_mut()
            .ok_or_else(|| invalid(name.to_string(), "the design has no MLA"))?;
        mla.mla.model = MicrolensModel::Thin;
        let camera =
            Camera::from_file(file, lenses_dir).map_err(|source| HarnessError::Camera {
                setup: name.to_string(),
                source: Box::new(source),
            })?;
        Ok(BuiltSetup {
            camera,
            ..self.setup.clone()
        })
    }

    /// Mean over the distances of S_Eq.6(o; d + t(1 − 1/n)) − S_Eq.6(o; d): the thin array's
    /// shift change if it only moved the principal plane.
    fn thin_predicted_shift_change_px(
        &self,
        distances_mm: &[f64],
        eq6: &[f64],
    ) -> Result<f64, HarnessError> {
        let p = self.setup.params;
        let mla = self
            .setup
            .design
            .file
            .mla
            .as_ref()
            .ok_or_else(|| invalid(self.name().to_string(), "the design has no MLA"))?;
        let (t_mla, n_mla) = (mla.mla.thickness_mm, mla.mla.n);
        let p_thin = SpcParams {
            d_mm: p.d_mm + t_mla * (1.0 - 1.0 / n_mla),
            ..p
        };
        Ok(distances_mm
            .iter()
            .zip(eq6)
            .map(|(&o, s)| Ok(refocus::shift_px(&p_thin, o)? - s))
            .sum::<Result<f64, HarnessError>>()?
            / eq6.len() as f64)
    }

    /// Knob 5: f32 vs f64 main-lens trace in the renderer's loop, at the base spp.
    fn trace_precision(&self) -> Result<Vec<Variant>, HarnessError> {
        let knob = Knob::TracePrecision;
        let mut variants = Vec::new();
        for setting in knob.settings(self.cfg) {
            let Setting::TracePrecision(precision) = setting else {
                return Err(foreign(setting));
            };
            (self.progress)(&format!(
                "{}: {} main-lens trace ({} spp)",
                self.name(),
                setting.name(),
                self.cfg.base_spp
            ));
            let m = self.render_variant(
                knob,
                &self.setup.camera,
                self.cfg.base_spp,
                precision,
                &self.decoder,
            )?;
            variants.push(variant(setting, setting.label(), &m));
        }
        Ok(variants)
    }
}

impl Study<'_> {
    /// Knob 7: diffraction off / Airy / HURB (stop and microlenses, 550 nm) at the base spp, the
    /// same seeds and the shared (geometric) decoder, so only the star images change.
    fn diffraction(&self) -> Result<Vec<Variant>, HarnessError> {
        let knob = Knob::Diffraction;
        let mut variants = Vec::new();
        for setting in knob.settings(self.cfg) {
            let Setting::Diffraction(mode) = setting else {
                return Err(foreign(setting));
            };
            (self.progress)(&format!(
                "{}: diffraction {} ({} spp)",
                self.name(),
                mode.name(),
                self.cfg.base_spp
            ));
            let render = |q: usize| {
                render_mono_diffracted(
                    &self.setup.camera,
                    &self.worlds[q],
                    self.cfg.base_spp,
                    self.cfg.star_seed(q),
                    mode,
                )
            };
            let input = Input::Render {
                n: self.worlds.len(),
                render: &render,
            };
            let m = measure(knob.timed(), input, &self.decoder, &self.search)?;
            variants.push(variant(setting, setting.label(), &m));
        }
        Ok(variants)
    }
}

/// Knob 6: the paraxial model, S from Eq. 6, timed per evaluation of all distances (mean of
/// 10 000).
fn paraxial(p: &SpcParams, distances_mm: &[f64], eq6: &[f64]) -> Result<Variant, HarnessError> {
    let reps = 10_000u32;
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..reps {
        for &o in distances_mm {
            acc += refocus::shift_px(std::hint::black_box(p), std::hint::black_box(o))?;
        }
    }
    std::hint::black_box(acc);
    let setting = Setting::MainLens(MainLensModel::Paraxial);
    Ok(Variant {
        setting,
        label: setting.label(),
        time_s: t.elapsed().as_secs_f64() / f64::from(reps),
        shifts_px: eq6.to_vec(),
        at_range_edge: 0,
    })
}

/// A setting handed to a knob it does not belong to (the knobs' own settings never are).
fn foreign(setting: Setting) -> HarnessError {
    invalid(
        "tradeoff",
        format!("{} is a setting of {}", setting.name(), setting.knob()),
    )
}

fn variant(setting: Setting, label: String, m: &Measured) -> Variant {
    Variant {
        setting,
        label,
        time_s: m.time_s,
        shifts_px: m.shifts_px.clone(),
        at_range_edge: m.at_range_edge,
    }
}

fn decode_opts(setup: &BuiltSetup, cfg: &TradeoffConfig, interp: Interpolation) -> DecodeOptions {
    DecodeOptions {
        pitch_hint_px: Some(f64::from(setup.design.pixels_per_microlens)),
        views: cfg.views,
        interpolation: interp,
        ..DecodeOptions::default()
    }
}
