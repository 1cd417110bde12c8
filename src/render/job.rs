//! [`Job`]: one render as a library user runs it — from files and settings to an image written
//! whole, or kept in memory.
//!
//! [`Job::load`] reads the camera file, the scene file (or sets up the uniform emitter of a white
//! image) and the housing occluders, hashes every input (SHA-256 of the camera, lens, scene and
//! housing files and of the settings that change pixels), and, when an output is set, checks
//! before any pixel is rendered that every file the job will write (EXR, PNG preview, JSON
//! sidecar, checkpoint) can be written, and that no unfinished render's checkpoint would be
//! overwritten. [`Job::run`] renders with progress and cancellation: checkpoints every
//! `checkpoint_interval_s` seconds, [`RenderError::Interrupted`] once `cancel` turns true (the
//! checkpoint then holds the finished tiles and [`JobSettings::resume`] continues from it,
//! bit-identically), and finally writes the outputs atomically and removes the checkpoint.
//! Without an output the image is only returned. [`Job::in_memory`] runs an in-memory camera and
//! scene (the experiments' stacks) through the same checks.
//!
//! The input hash is what a checkpoint carries: a checkpoint of other inputs is refused.
//!
//! ```no_run
//! use std::sync::atomic::AtomicBool;
//! use plenosim::render::{Job, JobSettings, SceneChoice};
//!
//! let mut settings = JobSettings::new("camera.toml", SceneChoice::File("scene.toml".into()));
//! settings.spp = 64;
//! settings.output = Some("raw.exr".into());
//! let job = Job::load(&settings)?;
//! let outcome = job.run(&|p| eprintln!("{}/{}", p.samples_done, p.samples_total), &AtomicBool::new(false))?;
//! println!("{} × {} px in {:.1} s", outcome.image.width, outcome.image.height, outcome.render_seconds);
//! # Ok::<(), plenosim::render::RenderError>(())
//! ```
use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use sha2::{Digest, Sha256};

use super::{
    output, render_with_aovs, AovImage, AovSet, Housed, Image, Progress, RenderError,
    RenderSettings, RenderStats, SceneRadiance, Shard, UniformEmitter,
};
use crate::camera::mla::MicrolensModel;
use crate::camera::{Camera, CameraError};
use crate::optics::batch::Precision;
use crate::scene::{SceneFile, SceneFileError, World};

/// What a job renders.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SceneChoice {
    /// A scene file (TOML, scene frame; see [`crate::scene::file`]).
    File(PathBuf),
    /// The white image: a uniform emitter of radiance 1 in every direction (vignetting
    /// normalisation, light-field decoding).
    White,
}

/// What to render and where: the settings of a job loaded from files (what `plenosim render`
/// takes).
#[derive(Debug, Clone)]
pub struct JobSettings {
    /// Camera file (TOML).
    pub camera: PathBuf,
    /// The scene.
    pub scene: SceneChoice,
    /// Housing occluders (a scene file, scene frame): rays leaving the lens that hit them carry no
    /// light.
    pub housing: Option<PathBuf>,
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of the sample streams.
    pub seed: u64,
    /// Dispersion (see [`RenderSettings::dispersion`]).
    pub dispersion: bool,
    /// Arithmetic of the main-lens trace (see [`RenderSettings::trace_precision`]).
    pub trace_precision: Precision,
    /// Diffraction (see [`RenderSettings::diffraction`]).
    pub diffraction: crate::optics::diffraction::DiffractionSettings,
    /// Tile side in pixels.
    pub tile_px: usize,
    /// The output EXR (its PNG preview `NAME.png` and sidecar `NAME.exr.json` go beside it);
    /// `None`: the image is only returned.
    pub output: Option<PathBuf>,
    /// Seconds between checkpoints to [`checkpoint_path`]`(output)`; `None`: no checkpoints (an
    /// interrupt then loses the work). Only with an output.
    pub checkpoint_interval_s: Option<f64>,
    /// Continue from the output's checkpoint if it exists; without it an existing checkpoint is
    /// refused rather than overwritten.
    pub resume: bool,
    /// Render only this shard's tiles (see [`super::shard`]): the job then writes
    /// `OUT.shard-K-of-N.exr` and its sidecar (no PNG) instead of `output`, with its own
    /// checkpoint; [`super::merge`] joins the shards into `output`.
    pub shard: Option<Shard>,
    /// Ground-truth outputs (depth, normal, object-id) written beside the output as
    /// `NAME.<aov>.exr` (see [`super::aov`]); none by default.
    pub aovs: AovSet,
    /// Microlens model to render with instead of the camera file's (`render --microlens`, or the
    /// `--tolerance-px` plan); `None`: the file's.
    pub microlens_model: Option<MicrolensModel>,
}

impl JobSettings {
    /// 16 spp, seed 0, no dispersion, f64 trace, 32 px tiles, no output, checkpoints every 30 s.
    pub fn new(camera: impl Into<PathBuf>, scene: SceneChoice) -> Self {
        let d = RenderSettings::default();
        Self {
            camera: camera.into(),
            scene,
            housing: None,
            spp: d.spp,
            seed: d.seed,
            dispersion: d.dispersion,
            trace_precision: d.trace_precision,
            diffraction: d.diffraction,
            tile_px: d.tile_px,
            output: None,
            checkpoint_interval_s: Some(d.checkpoint_interval_s),
            resume: false,
            shard: None,
            aovs: AovSet::none(),
            microlens_model: None,
        }
    }

    /// The EXR the job writes: `output`, or for a shard `OUT.shard-K-of-N.exr`.
    pub fn written_path(&self) -> Option<PathBuf> {
        let out = self.output.as_deref()?;
        Some(match self.shard {
            Some(s) => s.output_path(out),
            None => out.to_path_buf(),
        })
    }
}

/// The checkpoint file of an output: `OUTPUT.ckpt`.
pub fn checkpoint_path(output: &Path) -> PathBuf {
    crate::fsutil::with_suffix(output, ".ckpt")
}

/// What a finished job produced.
#[derive(Debug)]
pub struct JobOutcome {
    /// The raw image (linear RGB, what the sensor records).
    pub image: Image,
    /// Wall time of the render (s), without loading and writing.
    pub render_seconds: f64,
    /// Where the time went, per stage.
    pub stats: RenderStats,
    /// The EXR written (with its PNG and sidecar), if the job has an output.
    pub written: Option<PathBuf>,
    /// The ground-truth AOV images requested (layer order), also written beside the output.
    pub aovs: Vec<AovImage>,
}

/// The scene of a job: owned when loaded from a file, borrowed for in-memory jobs.
enum JobScene<'a> {
    White(UniformEmitter),
    World(World),
    Borrowed(&'a dyn SceneRadiance),
}

/// A render job, loaded and checked (see the module docs).
pub struct Job<'a> {
    camera: Cow<'a, Camera>,
    scene: JobScene<'a>,
    housing: Option<World>,
    render: RenderSettings,
    /// The settings a loaded job came from (file names for the sidecar, the output).
    loaded: Option<JobSettings>,
}

/// Reads a whole input file under the `file-bytes` cap.
fn read_text(path: &Path) -> std::io::Result<String> {
    crate::limits::read_text_capped(path, &crate::limits::current())
}

/// Reads and builds a scene file from its text (the same as
/// [`crate::scene::load_scene_file`]), returning the text for the input hash.
fn load_scene(path: &Path) -> Result<(World, String), SceneFileError> {
    let text = read_text(path).map_err(|source| SceneFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let world =
        SceneFile::parse(&text, path)?.build(path.parent().unwrap_or(Path::new(".")), path)?;
    Ok((world, text))
}

/// Refuses settings no render can use, before anything is loaded.
fn check_settings(spp: u32, tile_px: usize) -> Result<(), RenderError> {
    if spp == 0 {
        return Err(RenderError::Settings("spp must be ≥ 1".into()));
    }
    if tile_px == 0 {
        return Err(RenderError::Settings("tile size must be ≥ 1".into()));
    }
    crate::limits::current().check_spp(|| "spp".into(), u64::from(spp))?;
    Ok(())
}

impl Job<'static> {
    /// Loads and checks a job: camera, scene (or white), housing; the input hash; with an output,
    /// that every file it will write is writable and that no unfinished checkpoint is in the way.
    /// Errors name the file, the field and the reason.
    pub fn load(settings: &JobSettings) -> Result<Self, RenderError> {
        check_settings(settings.spp, settings.tile_px)?;
        if let Some(s) = settings.checkpoint_interval_s {
            if !(s.is_finite() && s >= 0.0) {
                return Err(RenderError::Settings(format!(
                    "checkpoint interval must be a finite number of seconds ≥ 0, got {s}"
                )));
            }
        }
        let camera_text = read_text(&settings.camera).map_err(|source| CameraError::Io {
            path: settings.camera.clone(),
            source,
        })?;
        let base = settings.camera.parent().unwrap_or(Path::new("."));
        let camera = Camera::from_toml_str(&camera_text, &settings.camera, base)?;
        let camera = match settings.microlens_model {
            Some(m) => super::tolerance::with_microlens_model(&camera, m),
            None => camera,
        };
        let (scene, scene_text) = match &settings.scene {
            SceneChoice::White => (JobScene::White(UniformEmitter([1.0; 3])), None),
            SceneChoice::File(path) => {
                let (world, text) = load_scene(path)?;
                (JobScene::World(world), Some(text))
            }
        };
        let (housing, housing_text) = match &settings.housing {
            None => (None, None),
            Some(path) => {
                let (world, text) = load_scene(path)?;
                (Some(world), Some(text))
            }
        };
        let written = settings.written_path();
        let checkpoint = match (&written, settings.checkpoint_interval_s) {
            (Some(out), Some(_)) => Some(checkpoint_path(out)),
            _ => None,
        };
        if let Some(out) = &written {
            check_outputs(
                out,
                checkpoint.as_deref(),
                settings.shard.is_none(),
                &settings.aovs,
            )?;
        }
        let lens_bytes = std::fs::read(&camera.lens_path).map_err(|source| RenderError::Io {
            path: camera.lens_path.clone(),
            source,
        })?;
        let inputs_hash = inputs_hash(
            settings,
            &camera_text,
            &lens_bytes,
            scene_text.as_deref(),
            housing_text.as_deref(),
        );
        if let Some(ckpt) = &checkpoint {
            if !settings.resume && ckpt.exists() {
                return Err(RenderError::CheckpointExists { path: ckpt.clone() });
            }
        }
        let render = RenderSettings {
            spp: settings.spp,
            seed: settings.seed,
            tile_px: settings.tile_px,
            checkpoint,
            checkpoint_interval_s: settings
                .checkpoint_interval_s
                .unwrap_or(RenderSettings::default().checkpoint_interval_s),
            inputs_hash,
            resume: settings.resume,
            dispersion: settings.dispersion,
            trace_precision: settings.trace_precision,
            shard: settings.shard,
            aovs: settings.aovs.clone(),
            diffraction: settings.diffraction,
        };
        Ok(Job {
            camera: Cow::Owned(camera),
            scene,
            housing,
            render,
            loaded: Some(settings.clone()),
        })
    }
}

/// Every file a job writes (EXR, PNG preview, sidecar, checkpoint) must be writable now, not after
/// hours of rendering: a missing or read-only directory or a device as output is refused here.
fn check_outputs(
    out: &Path,
    checkpoint: Option<&Path>,
    png: bool,
    aovs: &AovSet,
) -> Result<(), RenderError> {
    if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(RenderError::OutputDirectory {
                dir: dir.to_path_buf(),
            });
        }
    }
    let files = [
        Some(out.to_path_buf()),
        png.then(|| out.with_extension("png")),
        Some(output::sidecar_path(out)),
        checkpoint.map(Path::to_path_buf),
    ];
    let aov_files = aovs.iter().map(|a| Some(output::aov_path(out, a)));
    for p in files.into_iter().chain(aov_files).flatten() {
        crate::fsutil::check_writable(&p)
            .map_err(|source| RenderError::NotWritable { path: p, source })?;
    }
    Ok(())
}

/// SHA-256 of every input that changes pixels, hex. The byte layout is fixed (checkpoints of
/// earlier versions of this code stay valid): camera file, lens file, scene file, `housing` +
/// housing file, then the settings line; f64 traces add nothing for the precision, as before the
/// option existed, and neither does a render without AOVs.
fn inputs_hash(
    s: &JobSettings,
    camera: &str,
    lens: &[u8],
    scene: Option<&str>,
    housing: Option<&str>,
) -> String {
    let mut hasher = Sha256::new();
    hasher.update(camera.as_bytes());
    hasher.update(lens);
    if let Some(text) = scene {
        hasher.update(text.as_bytes());
    }
    if let Some(text) = housing {
        hasher.update(b"housing");
        hasher.update(text.as_bytes());
    }
    hasher.update(format!(
        "white={} dispersion={}{} spp={} seed={} version={}",
        s.scene == SceneChoice::White,
        s.dispersion,
        match s.trace_precision {
            Precision::F64 => "",
            Precision::F32 => " trace=f32",
        },
        s.spp,
        s.seed,
        env!("CARGO_PKG_VERSION")
    ));
    if !s.aovs.is_empty() {
        hasher.update(format!(" aovs={}", s.aovs.names()));
    }
    // A microlens override adds itself only when given, so earlier checkpoints stay valid.
    if let Some(m) = s.microlens_model {
        hasher.update(format!(" microlens={m:?}"));
    }
    // Diffraction adds its settings only when on, so earlier checkpoints stay valid.
    let d = &s.diffraction;
    if d.mode != crate::optics::diffraction::DiffractionMode::Off {
        hasher.update(format!(
            " diffraction={} stop={} mla={} gamma={:?} wavelength_nm={:?}",
            d.mode.name(),
            d.sites.stop,
            d.sites.mla,
            d.hurb_gamma,
            d.wavelength_nm
        ));
    }
    format!("{:x}", hasher.finalize())
}

fn precision_name(p: Precision) -> &'static str {
    match p {
        Precision::F64 => "f64",
        Precision::F32 => "f32",
    }
}

impl<'a> Job<'a> {
    /// A job over an in-memory camera and scene, returning the image only (no files, no input
    /// hash unless `settings` carries one). `settings` may still name a checkpoint file.
    pub fn in_memory(
        camera: &'a Camera,
        scene: &'a dyn SceneRadiance,
        settings: RenderSettings,
    ) -> Self {
        Job {
            camera: Cow::Borrowed(camera),
            scene: JobScene::Borrowed(scene),
            housing: None,
            render: settings,
            loaded: None,
        }
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The settings the tile loop runs with.
    pub fn render_settings(&self) -> &RenderSettings {
        &self.render
    }

    /// SHA-256 of the inputs (hex), for loaded jobs.
    pub fn inputs_hash(&self) -> Option<&str> {
        Some(self.render.inputs_hash.as_str()).filter(|h| !h.is_empty())
    }

    /// The output EXR, if any (for a shard, `OUT.shard-K-of-N.exr`).
    pub fn output(&self) -> Option<PathBuf> {
        self.loaded.as_ref()?.written_path()
    }

    /// Camera samples in the render (pixels × spp; a shard's pixels only): the total of
    /// [`Progress`].
    pub fn samples_total(&self) -> u64 {
        let (w, h) = (
            self.camera.sensor.width_px as usize,
            self.camera.sensor.height_px as usize,
        );
        let all = super::tiles(w, h, self.render.tile_px);
        let per_row = super::shard::tiles_per_row(&all);
        let px: usize = all
            .iter()
            .enumerate()
            .filter(|(i, _)| {
                self.render
                    .shard
                    .is_none_or(|s| s.owns(*i, per_row, all.len()))
            })
            .map(|(_, t)| t.w * t.h)
            .sum();
        px as u64 * u64::from(self.render.spp)
    }

    /// Renders, then writes the outputs (if any) atomically and removes the checkpoint.
    /// `progress` is called from worker threads after each tile; `cancel` is polled between
    /// batches of tiles (see [`render`](super::render)).
    pub fn run(
        &self,
        progress: &(dyn Fn(Progress) + Sync),
        cancel: &AtomicBool,
    ) -> Result<JobOutcome, RenderError> {
        check_settings(self.render.spp, self.render.tile_px)?;
        let unhoused: &dyn SceneRadiance = match &self.scene {
            JobScene::White(w) => w,
            JobScene::World(w) => w,
            JobScene::Borrowed(s) => *s,
        };
        let housed = self.housing.as_ref().map(|h| Housed {
            housing: h,
            inner: unhoused,
        });
        let scene: &dyn SceneRadiance = match &housed {
            Some(h) => h,
            None => unhoused,
        };
        let stats = RenderStats::default();
        let started = Instant::now();
        let (image, aovs) =
            render_with_aovs(&self.camera, scene, &self.render, progress, cancel, &stats)?;
        let render_seconds = started.elapsed().as_secs_f64();
        let mut written = None;
        if let Some(s) = &self.loaded {
            if let Some(out) = &s.written_path() {
                // the AOV files first: the radiance EXR, renamed into place last, marks the set whole
                for a in &aovs {
                    output::write_aov_exr(a, &output::aov_path(out, a.aov))?;
                }
                let metadata = self.metadata(s, render_seconds);
                match s.shard {
                    None => output::write_outputs(&image, out, &metadata)?,
                    Some(_) => output::write_exr_with_sidecar(&image, out, &metadata)?,
                }
                if let Some(ckpt) = &self.render.checkpoint {
                    let _ = std::fs::remove_file(ckpt);
                    // A checkpoint write cut short by an earlier kill left its temporary file:
                    // gone with the render.
                    let _ = crate::fsutil::remove_stale_temps(ckpt);
                }
                written = Some(out.clone());
            }
        }
        Ok(JobOutcome {
            image,
            render_seconds,
            stats,
            written,
            aovs,
        })
    }

    /// The JSON sidecar of a loaded job's output; a shard's adds its `shard` object (see
    /// [`super::shard`]).
    fn metadata(&self, s: &JobSettings, render_seconds: f64) -> serde_json::Value {
        let mut m = self.common_metadata(s, render_seconds);
        if let Some(shard) = s.shard {
            m["shard"] = serde_json::json!({
                "index": shard.index,
                "count": shard.count,
                "tile_px": self.render.tile_px,
                "assignment": super::shard::ASSIGNMENT,
            });
        }
        m
    }

    fn common_metadata(&self, s: &JobSettings, render_seconds: f64) -> serde_json::Value {
        let camera = &*self.camera;
        let mut meta = serde_json::json!({
            "plenosim_version": env!("CARGO_PKG_VERSION"),
            "camera_file": s.camera,
            "camera": camera.file,
            "lens": camera.lens.name,
            "scene_file": match &s.scene {
                SceneChoice::File(p) => Some(p),
                SceneChoice::White => None,
            },
            "white": s.scene == SceneChoice::White,
            "dispersion_rgb_nm": s.dispersion.then(|| {
                crate::optics::dispersion::IndexLine::named(&camera.lens.index_line)
                    .map(|l| l.rgb_nm())
            }),
            "trace_precision": precision_name(s.trace_precision),
            "housing_file": s.housing,
            "spp": s.spp,
            "seed": s.seed,
            "inputs_hash": self.render.inputs_hash,
            "width_px": camera.sensor.width_px,
            "height_px": camera.sensor.height_px,
            "render_seconds": render_seconds,
            "first_order": camera.first_order,
        });
        // only renders with diffraction or AOVs name them (a plain render's sidecar keeps its keys)
        if s.diffraction.mode != crate::optics::diffraction::DiffractionMode::Off {
            meta["diffraction"] = serde_json::json!(s.diffraction);
        }
        if !s.aovs.is_empty() {
            meta["aovs"] = s.aovs.iter().map(|a| a.name()).collect::<Vec<_>>().into();
        }
        meta
    }
}
