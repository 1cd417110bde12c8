//! `plenosim reproduce`: the paper's Experiments I–V and Fig. 5 end to end.
//!
//! 1. Build the setups ([`super::setups`]) and write their tables (`setups.md`).
//! 2. Experiment I per setup ([`super::exp1`], ray tracing).
//! 3. Render + decode + search per setup ([`super::measure`]).
//! 4. Evaluate Experiments II–V ([`super::exp2`] … [`super::exp5`]) and Fig. 5 ([`super::fig5`]) on
//!    the measurements.
//! 5. Speed against accuracy ([`super::tradeoff`]) and what diffraction changes
//!    ([`super::diffraction`]) on their setup when that setup is selected.
//! 6. Figure 6 over the lens collection ([`super::figure6`]) when a library is given (`--full`
//!    includes it), and write `REPORT.md` ([`super::summary`]).
//!
//! **Restart.** The expensive results (Experiment I per setup, the measurement per setup, the
//! speed-against-accuracy study, timings included) are cached
//! as JSON under `DIR/cache/`, keyed by a SHA-256 of everything they depend on (setup, sensor,
//! microlens count, settings, a format version): a restarted run loads them instead of
//! recomputing; the evaluation of II–V and the report take well under a second and are rewritten.
//! A measurement's images can be rendered one per process beforehand ([`render_measurement_image`],
//! `reproduce --image SETUP:K`, the Slurm array tasks) into `DIR/cache/images-SETUP-KEY/` (same
//! key as the measurement's entry); the measurement then decodes those instead of rendering them
//! and removes them once it is cached ([`super::image_cache`]).
//! A setup that cannot be built or measured is reported and skipped; the others still run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use sha2::{Digest, Sha256};

use super::budget::{self, BudgetConfig, SetupBudget};
use super::diffraction::{self, DiffractionConfig, DiffractionResult};
use super::exp1::{self, Exp1Report, Exp1Setup};
use super::exp2::{self, Exp2Report, Exp2Setup};
use super::exp3::{self, ErrReport, Exp3Setup};
use super::exp4::{self, Exp4Setup};
use super::exp5::{self, Exp5Report, Exp5Setup};
use super::fig5::{self, Fig5Report};
use super::figure6::{self, Figure6Report};
use super::fpc::{self, FpcConfig, FpcReport};
use super::image_cache::ImageCache;
use super::measure::{measure_setup_with, measurement_image, MeasureConfig, SetupMeasurement};
use super::report::{self, fmt_opt, fmt_sig, Table};
use super::setups::{build_setup, find_setup, invalid, setup_table_md, HarnessError, SETUPS};
use super::stability;
use super::summary::{write_report_md, ReproduceSummary};
use super::tradeoff::{self, TradeoffConfig, TradeoffResult};
use crate::camera::Sensor;
use crate::model::pertuz::FitOptions;
use crate::model::refocus;

/// Version of the cached formats; bump when a cached result's meaning changes.
const CACHE_VERSION: u32 = 4;

/// Run scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Scale {
    /// `paper-small` sensor (43 microlenses), low spp, two setups (Sironar and Batis, finite).
    Quick,
    /// Paper scale: `paper` sensor (129 microlenses), all setups.
    Full,
}

/// What to run.
#[derive(Debug, Clone, Serialize)]
pub struct ReproduceOptions {
    /// Scale (defaults below).
    pub scale: Scale,
    /// Setup names; empty: the scale's default set.
    pub setups: Vec<String>,
    /// Output directory.
    pub out_dir: PathBuf,
    /// Directory of the lens files.
    pub lenses_dir: PathBuf,
    /// Sensor preset name.
    pub sensor: String,
    /// Microlenses across.
    pub microlenses: u32,
    /// Measurement settings.
    pub measure: MeasureConfig,
    /// Experiment I rays per microlens along each axis.
    pub exp1_rays_per_lens: u32,
    /// Lens collection for Figure 6; `None`: Figure 6 is not run.
    pub figure6_library: Option<PathBuf>,
    /// Speed-against-accuracy study; `None`: not run. Runs only when its setup is among `setups`.
    pub tradeoff: Option<TradeoffConfig>,
    /// What diffraction changes; `None`: not run. Runs only when its setup is among `setups`.
    pub diffraction: Option<DiffractionConfig>,
    /// Focused plenoptic cameras ([`super::fpc`]); `None`: not run.
    pub fpc: Option<FpcConfig>,
}

impl ReproduceOptions {
    /// The defaults of `scale`.
    pub fn new(scale: Scale, out_dir: PathBuf, lenses_dir: PathBuf) -> Self {
        match scale {
            Scale::Quick => Self {
                scale,
                setups: vec!["sironar".into(), "batis".into()],
                out_dir,
                lenses_dir,
                sensor: "paper-small".into(),
                microlenses: 43,
                measure: MeasureConfig::quick(),
                exp1_rays_per_lens: 4,
                figure6_library: None,
                tradeoff: Some(TradeoffConfig::quick()),
                diffraction: Some(DiffractionConfig::quick()),
                fpc: Some(FpcConfig::quick()),
            },
            Scale::Full => Self {
                scale,
                setups: SETUPS.iter().map(|s| s.name.to_string()).collect(),
                out_dir,
                lenses_dir,
                sensor: "paper".into(),
                microlenses: 129,
                measure: MeasureConfig::full(),
                exp1_rays_per_lens: 4,
                figure6_library: None,
                tradeoff: Some(TradeoffConfig::full()),
                diffraction: Some(DiffractionConfig::full()),
                fpc: Some(FpcConfig::full()),
            },
        }
    }
}

/// A setup that was skipped, and why.
#[derive(Debug, Clone, Serialize)]
pub struct SkippedSetup {
    /// Setup name.
    pub name: String,
    /// The error.
    pub reason: String,
}

/// What a run produced.
#[derive(Debug, Clone, Serialize)]
pub struct ReproduceResult {
    /// `DIR/REPORT.md`.
    pub report_md: PathBuf,
    /// Measurements per setup (paper sign).
    pub measurements: Vec<SetupMeasurement>,
    /// Experiment I.
    pub exp1: Option<Exp1Report>,
    /// Experiment II.
    pub exp2: Option<Exp2Report>,
    /// Experiment III.
    pub exp3: Option<ErrReport>,
    /// Experiment IV.
    pub exp4: Option<ErrReport>,
    /// Experiment V.
    pub exp5: Option<Exp5Report>,
    /// Fig. 5.
    pub fig5: Option<Fig5Report>,
    /// Figure 6 (when a library was given); its per-lens points are in `figure6/figure6.csv`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub figure6: Option<Figure6Report>,
    /// Speed against accuracy (when run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tradeoff: Option<TradeoffResult>,
    /// What diffraction changes (when run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffraction: Option<DiffractionResult>,
    /// Focused plenoptic cameras (when run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fpc: Option<FpcReport>,
    /// Error budget per setup (measured − exact − model; see [`super::budget`]).
    pub budget: Vec<SetupBudget>,
    /// Setups skipped.
    pub skipped: Vec<SkippedSetup>,
    /// Results loaded from the cache (e.g. `measure:sironar`).
    pub cached: Vec<String>,
    /// Wall time of the run (s).
    pub wall_s: f64,
}

fn hash_key(parts: &impl Serialize) -> Result<String, HarnessError> {
    let json = serde_json::to_string(parts).map_err(|e| invalid("cache key", e.to_string()))?;
    let digest = Sha256::digest(json.as_bytes());
    Ok(digest.iter().take(8).map(|b| format!("{b:02x}")).collect())
}

fn load_cached<T: serde::de::DeserializeOwned>(path: &Path) -> Option<T> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

fn store_cached<T: Serialize>(path: &Path, v: &T) -> Result<(), HarnessError> {
    let json = serde_json::to_vec_pretty(v)
        .map_err(|e| invalid(path.display().to_string(), e.to_string()))?;
    report::write_atomic(path, &json)?;
    Ok(())
}

/// The cache entry of a setup's measurement and the directory of its pre-rendered images
/// ([`super::image_cache`]), both named by the same key.
fn measure_cache(
    opts: &ReproduceOptions,
    b: &super::setups::BuiltSetup,
    sensor: Sensor,
) -> Result<(PathBuf, ImageCache), HarnessError> {
    let key = hash_key(&(
        CACHE_VERSION,
        "measure",
        &b.spec,
        sensor,
        opts.microlenses,
        &opts.measure,
    ))?;
    let cache = opts.out_dir.join("cache");
    Ok((
        cache.join(format!("measure-{}-{key}.json", b.spec.name)),
        ImageCache::new(cache.join(format!("images-{}-{key}", b.spec.name))),
    ))
}

/// The sensor and the built setup `name` of `opts`.
fn one_setup(
    opts: &ReproduceOptions,
    name: &str,
) -> Result<(Sensor, super::setups::BuiltSetup), HarnessError> {
    let sensor = Sensor::preset(&opts.sensor).map_err(|source| HarnessError::Camera {
        setup: "(sensor)".into(),
        source: Box::new(source),
    })?;
    let spec = find_setup(name)?;
    Ok((
        sensor,
        build_setup(spec, &opts.lenses_dir, sensor, opts.microlenses)?,
    ))
}

/// Number of images of a setup's measurement: the white image and one star per distance
/// (image K as in [`super::image_cache`]).
pub fn measurement_images(opts: &ReproduceOptions) -> usize {
    opts.measure.n_distances + 1
}

/// The images of setup `name`'s measurement not yet rendered into the cache (none when the
/// measurement itself is cached): what a split run still has to render.
pub fn pending_images(opts: &ReproduceOptions, name: &str) -> Result<Vec<usize>, HarnessError> {
    let (sensor, b) = one_setup(opts, name)?;
    let (path, images) = measure_cache(opts, &b, sensor)?;
    if load_cached::<SetupMeasurement>(&path).is_some() {
        return Ok(Vec::new());
    }
    Ok((0..measurement_images(opts))
        .filter(|&k| !images.has(k))
        .collect())
}

/// Renders image `k` of setup `name`'s measurement into the cache (one array task of a split
/// run); nothing when the image or the whole measurement is cached already. Returns the image's
/// file and whether it was rendered now.
pub fn render_measurement_image(
    opts: &ReproduceOptions,
    name: &str,
    k: usize,
) -> Result<(PathBuf, bool), HarnessError> {
    let (sensor, b) = one_setup(opts, name)?;
    let (path, images) = measure_cache(opts, &b, sensor)?;
    let file = images.path(k);
    if k >= measurement_images(opts) {
        return Err(invalid(
            format!("{name}: image {k}"),
            format!(
                "the measurement has images 0 (white) to {} (stars)",
                measurement_images(opts) - 1
            ),
        ));
    }
    if images.has(k) || load_cached::<SetupMeasurement>(&path).is_some() {
        return Ok((file, false));
    }
    let img = measurement_image(&b, &opts.measure, k)?;
    images.store(k, &img)?;
    Ok((file, true))
}

/// Runs everything; `progress` receives one line per step.
pub fn reproduce(
    opts: &ReproduceOptions,
    progress: &dyn Fn(&str),
) -> Result<ReproduceResult, HarnessError> {
    let t0 = Instant::now();
    let out = &opts.out_dir;
    let cache = out.join("cache");
    report::ensure_dir(&cache)?;
    let sensor = Sensor::preset(&opts.sensor).map_err(|source| HarnessError::Camera {
        setup: "(sensor)".into(),
        source: Box::new(source),
    })?;
    if opts.setups.is_empty() {
        return Err(invalid("--setup", "no setups selected"));
    }
    let specs = opts
        .setups
        .iter()
        .map(|n| find_setup(n))
        .collect::<Result<Vec<_>, _>>()?;

    // 1. Setups.
    progress("[setups] designing cameras");
    let mut built = Vec::new();
    let mut skipped = Vec::new();
    let mut setups_md = String::from("# Setups\n\nDesigned by the SPC design assistant (layout of the paper's Tables A10/A11).\n\n");
    for spec in &specs {
        match build_setup(spec, &opts.lenses_dir, sensor, opts.microlenses) {
            Ok(b) => {
                setups_md.push_str(&setup_table_md(&b));
                built.push(b);
            }
            Err(e) => {
                progress(&format!("[setups] {}: skipped: {e}", spec.name));
                skipped.push(SkippedSetup {
                    name: spec.name.to_string(),
                    reason: e.to_string(),
                });
            }
        }
    }
    if let (true, Some(first)) = (built.is_empty(), skipped.first()) {
        return Err(invalid(
            format!("setups (lenses from {})", opts.lenses_dir.display()),
            format!(
                "none could be built (run from the repository root or pass --lenses DIR); first failure: {}: {}",
                first.name, first.reason
            ),
        ));
    }
    let setups_md_path = out.join("setups.md");
    report::write_atomic(&setups_md_path, setups_md.as_bytes())?;

    // 2. Experiment I.
    let mut cached = Vec::new();
    let mut e1 = Vec::new();
    for b in &built {
        let key = hash_key(&(
            CACHE_VERSION,
            "exp1",
            &b.spec,
            sensor,
            opts.microlenses,
            opts.exp1_rays_per_lens,
        ))?;
        let path = cache.join(format!("exp1-{}-{key}.json", b.spec.name));
        if let Some(r) = load_cached::<Exp1Setup>(&path) {
            progress(&format!("[exp I] {}: cached", b.spec.name));
            cached.push(format!("exp1:{}", b.spec.name));
            e1.push(r);
            continue;
        }
        progress(&format!("[exp I] {}: tracing", b.spec.name));
        match exp1::analyse(b, opts.exp1_rays_per_lens) {
            Ok(r) => {
                store_cached(&path, &r)?;
                e1.push(r);
            }
            Err(e) => progress(&format!("[exp I] {}: failed: {e}", b.spec.name)),
        }
    }
    let exp1 = if e1.is_empty() {
        None
    } else {
        Some(exp1::run(&out.join("exp1"), &e1)?)
    };

    // 3. Measurements.
    let mut measurements = Vec::new();
    for (q, b) in built.iter().enumerate() {
        let (path, images) = measure_cache(opts, b, sensor)?;
        if let Some(m) = load_cached::<SetupMeasurement>(&path) {
            progress(&format!("[exp II] {}: cached", b.spec.name));
            cached.push(format!("measure:{}", b.spec.name));
            measurements.push(m);
            continue;
        }
        let tag = format!("[exp II {}/{}]", q + 1, built.len());
        let t = Instant::now();
        let line = |line: &str| progress(&format!("{tag} {line}"));
        match measure_setup_with(b, &opts.measure, Some(&images), &line) {
            Ok(m) => {
                progress(&format!(
                    "{tag} {}: done in {:.1} s",
                    b.spec.name,
                    t.elapsed().as_secs_f64()
                ));
                store_cached(&path, &m)?;
                images.remove();
                measurements.push(m);
            }
            Err(e) => {
                progress(&format!("{tag} {}: failed: {e}", b.spec.name));
                skipped.push(SkippedSetup {
                    name: b.spec.name.to_string(),
                    reason: format!("measurement: {e}"),
                });
            }
        }
    }

    // Speed against accuracy, on its setup when that setup is selected.
    let mut tradeoff_result = None;
    if let Some(tc) = &opts.tradeoff {
        if let Some(b) = built.iter().find(|b| b.spec.name == tc.setup) {
            let key = hash_key(&(
                CACHE_VERSION,
                "tradeoff",
                &b.spec,
                sensor,
                opts.microlenses,
                tc,
            ))?;
            let path = cache.join(format!("tradeoff-{}-{key}.json", b.spec.name));
            if let Some(r) = load_cached::<TradeoffResult>(&path) {
                progress(&format!("[tradeoff] {}: cached", b.spec.name));
                cached.push(format!("tradeoff:{}", b.spec.name));
                tradeoff_result = Some(r);
            } else {
                let line = |l: &str| progress(&format!("[tradeoff] {l}"));
                match tradeoff::run_study(b, &opts.lenses_dir, tc, &line) {
                    Ok(r) => {
                        progress(&format!("[tradeoff] done in {:.1} s", r.wall_s));
                        store_cached(&path, &r)?;
                        tradeoff_result = Some(r);
                    }
                    Err(e) => progress(&format!("[tradeoff] {}: failed: {e}", b.spec.name)),
                }
            }
        }
    }

    // What diffraction changes, on its setup when that setup is selected.
    let mut diffraction_result = None;
    if let Some(dc) = &opts.diffraction {
        if let Some(b) = built.iter().find(|b| b.spec.name == dc.setup) {
            let key = hash_key(&(
                CACHE_VERSION,
                "diffraction",
                &b.spec,
                sensor,
                opts.microlenses,
                dc,
            ))?;
            let path = cache.join(format!("diffraction-{}-{key}.json", b.spec.name));
            if let Some(r) = load_cached::<DiffractionResult>(&path) {
                progress(&format!("[diffraction] {}: cached", b.spec.name));
                cached.push(format!("diffraction:{}", b.spec.name));
                diffraction_result = Some(r);
            } else {
                let line = |l: &str| progress(&format!("[diffraction] {l}"));
                match diffraction::run(b, &opts.lenses_dir, dc, &line) {
                    Ok(r) => {
                        progress(&format!("[diffraction] done in {:.1} s", r.wall_s));
                        store_cached(&path, &r)?;
                        diffraction_result = Some(r);
                    }
                    Err(e) => progress(&format!("[diffraction] {}: failed: {e}", b.spec.name)),
                }
            }
        }
    }
    // Focused plenoptic cameras (own designs, cached per design).
    let fpc_result = match &opts.fpc {
        Some(c) => Some(fpc::run(
            c,
            &opts.lenses_dir,
            &cache,
            &out.join("fpc"),
            progress,
            &mut cached,
        )?),
        None => None,
    };

    // 4. Evaluation.
    progress("[exp II–V, Fig. 5] evaluating and writing the report");
    let fig5 = Some(fig5::run(&out.join("fig5"))?);
    let (mut exp2, mut exp3, mut exp4, mut exp5) = (None, None, None, None);
    if !measurements.is_empty() {
        let s2: Vec<Exp2Setup> = measurements
            .iter()
            .map(|m| Exp2Setup {
                name: m.name.clone(),
                camera: m.params,
                measured_shifts: m.measured_shifts.clone(),
                measured_distances: m.measured_distances.clone(),
            })
            .collect();
        exp2 = Some(exp2::run(&out.join("exp2"), &s2)?);
        let s3: Vec<Exp3Setup> = measurements
            .iter()
            .map(|m| Exp3Setup {
                name: m.name.clone(),
                camera: m.params,
                measured_shifts: m.measured_shifts.clone(),
            })
            .collect();
        exp3 = Some(exp3::run(&out.join("exp3"), &s3)?);
        let s4: Vec<Exp4Setup> = measurements
            .iter()
            .map(|m| Exp4Setup {
                name: m.name.clone(),
                camera: m.params,
                measurements: m.tilde.clone(),
            })
            .collect();
        exp4 = Some(exp4::run(&out.join("exp4"), &s4)?);
        let s5: Vec<Exp5Setup> = measurements
            .iter()
            .map(|m| Exp5Setup {
                name: m.name.clone(),
                camera: m.params,
                data: m.measured_shifts.clone(),
            })
            .collect();
        exp5 = Some(exp5::run(&out.join("exp5"), &s5, &FitOptions::default())?);
    }

    // Error budget: exact-ray shifts at every measured distance.
    let budget_cfg = match opts.scale {
        Scale::Quick => BudgetConfig::quick(),
        Scale::Full => BudgetConfig::full(),
    };
    let mut budget_rows = Vec::new();
    for m in &measurements {
        let Some(b) = built.iter().find(|b| b.spec.name == m.name) else {
            continue;
        };
        progress(&format!("[budget] {}: exact-ray shifts", m.name));
        match budget::setup_budget(b, m, &budget_cfg) {
            Ok(r) => budget_rows.push(r),
            Err(e) => progress(&format!("[budget] {}: failed: {e}", m.name)),
        }
    }

    // Stability map: model limits of every setup (cheap: design only; the selected setups are
    // already designed).
    let mut stability_rows = Vec::new();
    for spec in SETUPS {
        let designed;
        let b = match built.iter().find(|b| b.spec.name == spec.name) {
            Some(b) => b,
            None => match build_setup(spec, &opts.lenses_dir, sensor, opts.microlenses) {
                Ok(b) => {
                    designed = b;
                    &designed
                }
                Err(_) => continue,
            },
        };
        match stability::limits(spec.name, &b.params) {
            Ok(mut r) => {
                if let Some(bud) = budget_rows.iter().find(|x| x.name == spec.name) {
                    stability::with_truth(&mut r, bud);
                }
                stability_rows.push(r)
            }
            Err(e) => progress(&format!("[stability] {}: {e}", spec.name)),
        }
    }
    let stability_table = stability::table(&stability_rows)?;
    let stability_csv = out.join("stability.csv");
    stability_table.write_csv(&stability_csv)?;

    let figure6 = match &opts.figure6_library {
        Some(dir) => {
            progress(&format!("[figure 6] lens collection {}", dir.display()));
            Some(figure6::run(dir, &out.join("figure6"))?)
        }
        None => None,
    };

    let mut extra = Vec::new();
    extra.push((
        "Setups".to_string(),
        format!(
            "[Camera tables]({}) (sensor `{}`, {} microlenses across).{}",
            report::rel_link(&setups_md_path, out),
            opts.sensor,
            opts.microlenses,
            if skipped.is_empty() {
                String::new()
            } else {
                format!(
                    "\n\nSkipped: {}",
                    skipped
                        .iter()
                        .map(|s| format!("`{}` ({})", s.name, s.reason))
                        .collect::<Vec<_>>()
                        .join("; ")
                )
            }
        ),
    ));
    if let Some(r) = &exp1 {
        extra.push((
            "Experiment I: MICs and the exit pupil".to_string(),
            exp1_section(r, out)?,
        ));
    }
    if !measurements.is_empty() {
        extra.push((
            "Measurement details".to_string(),
            measurement_section(&measurements, opts)?,
        ));
    }
    if !budget_rows.is_empty() {
        let files = budget::write_outputs(&budget_rows, &out.join("budget"))?;
        extra.push((
            "Error budget: image processing and optics".to_string(),
            budget::section_md(&budget_rows, &files, out)?,
        ));
    }
    if let Some(r) = &tradeoff_result {
        let files = tradeoff::write_outputs(r, &out.join("tradeoff"))?;
        extra.push((
            "Speed against accuracy".to_string(),
            tradeoff::section_md(r, &files, out)?,
        ));
    }
    if let Some(r) = &diffraction_result {
        let files = diffraction::write_outputs(r, &out.join("diffraction"))?;
        extra.push((
            "Diffraction: what it changes".to_string(),
            diffraction::section_md(r, &files, out)?,
        ));
    }
    if let (Some(r), Some(c)) = (&fpc_result, &opts.fpc) {
        extra.push((
            "Focused plenoptic cameras: virtual depth and the exit pupil".to_string(),
            fpc::section_md(r, c, out)?,
        ));
    }
    extra.push((
        "Where the models stop being trustworthy".to_string(),
        format!(
            "Model limits per setup ([data]({})): the far distance beyond which a shift error of \
             {} px moves o by more than 1 % / 5 % (Eq. 7's sensitivity |do/dS|), the close-range λ = o/o_f \
             below which the X = 0 distance model is off by more than 10 %, the poles of Eqs. 14 and 16 \
             and S(∞). Closer than o = f_M nothing images (α's pole, Eq. 3); the models return errors \
             there, not numbers. Two columns set Eq. 6 and Eq. 7 against the exact-ray truth \
             (setups with an error budget): the largest |S_exact − S(o)| over the measured distances and \
             the largest relative distance error of o(S) against o_exact(S); the last column is the \
             microlens f-number against N* = s_px/(1.22 λ) at 550 nm, beyond which its Airy radius \
             exceeds one pixel.\n\n{}\n\
             Measured: the Sironar-N at f/5.6 focuses 0.23–0.25 mm in front of its paraxial image \
             (spherical aberration; exact trace), so every measured S is ≈ 0.03–0.05 px below Eq. 6 \
             and ERR_õ differs from Eq. 13 by ≈ 0.013; the paraxial models hold only as far as the lens \
             is aberration-free at the aperture used.{}\n",
            report::rel_link(&stability_csv, out),
            stability::SHIFT_ERROR_PX,
            stability_table.to_markdown(),
            if tradeoff_result.is_some() {
                " What each model and setting costs and buys where it does hold: *Speed against \
                 accuracy* above ([tradeoff/tradeoff.csv](tradeoff/tradeoff.csv))."
            } else {
                ""
            }
        ),
    ));
    if let Some(r) = &figure6 {
        extra.push((
            "Figure 6: X against f_M over the lens collection".to_string(),
            figure6_section(r, out),
        ));
    }
    let wall_s = t0.elapsed().as_secs_f64();
    extra.push((
        "Run".to_string(),
        format!(
            "Wall time {wall_s:.1} s; loaded from cache: {}.",
            if cached.is_empty() {
                "nothing".to_string()
            } else {
                cached.join(", ")
            }
        ),
    ));
    let summary = ReproduceSummary {
        title: format!(
            "plenosim reproduce --{}",
            match opts.scale {
                Scale::Quick => "quick",
                Scale::Full => "full",
            }
        ),
        fig5: fig5.as_ref(),
        exp2: exp2.as_ref(),
        exp3: exp3.as_ref(),
        exp4: exp4.as_ref(),
        exp5: exp5.as_ref(),
        extra_sections: extra,
    };
    let report_md = write_report_md(out, &summary)?;
    Ok(ReproduceResult {
        report_md,
        measurements,
        exp1,
        exp2,
        exp3,
        exp4,
        exp5,
        fig5,
        figure6,
        tradeoff: tradeoff_result,
        diffraction: diffraction_result,
        fpc: fpc_result,
        budget: budget_rows,
        skipped,
        cached,
        wall_s,
    })
}

fn figure6_section(r: &Figure6Report, out: &Path) -> String {
    use figure6::paper as p;
    let links = report::file_links(&r.files, out);
    let png = r
        .files
        .iter()
        .find(|f| f.extension().is_some_and(|e| e == "png"))
        .map(|f| format!("\n\n![Figure 6]({})", report::rel_link(f, out)))
        .unwrap_or_default();
    let row = |label: &str, s: &figure6::Figure6Stats| {
        format!(
            "| {label} | {} | {:.4} | {:.2} | {:.4} | {:.4} | {} | {} | {} |\n",
            s.fit.n,
            s.fit.slope,
            s.fit.intercept,
            s.fit.pearson_r,
            s.fit.r_squared,
            s.counts.below_5_percent,
            s.counts.above_25_percent,
            s.counts.above_50_percent
        )
    };
    format!(
        "Library `{}`: {} designs, {} usable ({} unusable, each with its reason in the summary). \
         {}\n\n\
         | | points | slope | intercept (mm) | r | R² | \\|X\\| < 5 % f_M | > 25 % | > 50 % |\n\
         |---|---|---|---|---|---|---|---|---|\n\
         | paper (866 lenses) | {} | {} | {} | {} | {} | {} | {} | {} |\n{}{}{png}",
        r.library_dir.display(),
        r.library.total,
        r.library.usable,
        r.library.total - r.library.usable,
        links.join(" · "),
        p::LENSES,
        p::SLOPE,
        p::INTERCEPT_MM,
        p::PEARSON_R,
        p::R_SQUARED,
        p::BELOW_5_PERCENT,
        p::ABOVE_25_PERCENT,
        p::ABOVE_50_PERCENT,
        row("ours, one state per lens", &r.design_states),
        row("ours, every zoom position", &r.all_states),
    )
}

fn exp1_section(r: &Exp1Report, out: &Path) -> Result<String, HarnessError> {
    let mut t = Table::new(
        "exp1_summary",
        &[
            "setup",
            "X paraxial (mm)",
            "min blur 25% / 50% / 100% (mm)",
            "mean crossing 100% (mm)",
            "var crossing 100% (mm²)",
        ],
    );
    for s in &r.setups {
        let mb: Vec<String> = s
            .subsets
            .iter()
            .map(|c| fmt_sig(c.min_blur_z_mm, 4))
            .collect();
        let all = s.subsets.last();
        t.push(vec![
            s.name.clone(),
            fmt_sig(s.x_paraxial_mm, 4),
            mb.join(" / "),
            fmt_opt(all.map(|c| c.mean_crossing_z_mm), 4),
            fmt_opt(all.map(|c| c.var_crossing_mm2), 3),
        ])?;
    }
    Ok(format!(
        "Positions from H_cam (+ toward the sensor); H_cam itself is at 0. The paper shows the same \
         quantities in Fig. 11 (no numbers published): the rays converge near the exit pupil, the \
         closer the nearer the microlenses are to the axis.\n\n[summary]({}) · [data]({})\n\n![Exp. I]({})\n\n{}",
        report::rel_link(&r.md_path, out),
        report::rel_link(&r.csv_path, out),
        report::rel_link(&r.png_path, out),
        t.to_markdown()
    ))
}

fn measurement_section(
    ms: &[SetupMeasurement],
    opts: &ReproduceOptions,
) -> Result<String, HarnessError> {
    let mut t = Table::new(
        "measurement",
        &[
            "setup",
            "distances (mm)",
            "max |S_meas − S(o)| (px)",
            "searches at range edge",
            "preset shifts excluded",
            "Exp. IV points excluded",
            "render (s)",
            "search (s)",
        ],
    );
    for m in ms {
        let max_ds = m
            .measured_shifts
            .iter()
            .filter_map(|p| {
                refocus::shift_px(&m.params, p.o_mm)
                    .ok()
                    .map(|s| (p.s_px - s).abs())
            })
            .fold(0.0, f64::max);
        t.push(vec![
            m.name.clone(),
            format!(
                "{:.1} … {:.1} ({})",
                m.distances_mm.first().copied().unwrap_or(f64::NAN),
                m.distances_mm.last().copied().unwrap_or(f64::NAN),
                m.distances_mm.len()
            ),
            fmt_sig(max_ds, 3),
            m.shift_at_range_edge
                .iter()
                .filter(|e| **e)
                .count()
                .to_string(),
            m.preset_shifts_excluded.len().to_string(),
            m.tilde_excluded_mm.len().to_string(),
            format!("{:.1}", m.render_s),
            format!("{:.1}", m.search_s),
        ])?;
    }
    let c = &opts.measure;
    Ok(format!(
        "Star images at {} spp (white image {} spp), {} distances chosen for |S| ≤ {} px, {} preset \
         shifts; refocusing `{}`, focus measure `{}`. Shifts in the paper's sign.\n\n{}",
        c.spp,
        c.white_spp,
        c.n_distances,
        c.max_abs_shift_px,
        c.n_preset_shifts,
        c.method,
        c.measure.name(),
        t.to_markdown()
    ))
}
