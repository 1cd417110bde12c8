//! Backward tracing from sensor pixels through the MLA and the main lens into the scene.
//!
//! For each pixel and sample n, the [`sampler::PixelSampler`] gives a point on the pixel and on the
//! aperture in front of it; [`crate::camera::raygen::RayGenerator`] turns them into a ray leaving the main
//! lens with a geometric weight; the ray is moved into the scene frame (`scene_from_lens`) and the scene
//! returns the radiance along it. The pixel value is the mean of radiance × weight over its samples
//! (irradiance, up to the constant pixel area). Tiles render in parallel with rayon; results depend
//! only on (camera, scene, spp, seed), never on tile order or thread count.
//!
//! **Scene frame** (the frame of scene files): origin on the optical axis at the sensor plane, +z toward
//! the scene, +x to the photographer's right, +y down (right-handed, like OpenCV's camera frame).
//! `scene_from_lens`: (x, y, z) ↦ (x, −y, z_sensor − z); directions (dx, dy, dz) ↦ (dx, −dy, −dz).
//! The raw image is what the sensor records: the scene appears rotated by 180°.
pub mod checkpoint;
pub mod output;
pub mod sampler;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use crate::camera::config::Camera;
use crate::camera::raygen::{RayGenerator, SampleBlock};
use crate::optics::batch::f64x::Block;
use crate::optics::batch::{BlockTracer, Precision};
use crate::optics::batch::{ALIVE, BLOCK};
use crate::optics::Direction;
use crate::scene::RaysSoa;
pub use output::Image;
use sampler::{sample_block, PixelSampler, SampleRequests};

/// Errors of rendering and output.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Encoding an output image failed.
    #[error("cannot encode {what}: {reason}")]
    Encode {
        /// Format.
        what: String,
        /// Why.
        reason: String,
    },
    /// A file could not be decoded.
    #[error("{path}: {reason}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Settings that cannot render.
    #[error("invalid render settings: {0}")]
    Settings(String),
    /// The checkpoint belongs to other inputs or is damaged.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// Why it cannot be used.
        reason: String,
    },
    /// Interrupted; the work so far is in the checkpoint.
    #[error("render interrupted after {tiles_done} of {tiles_total} tiles; rerun with --resume to continue from {checkpoint}")]
    Interrupted {
        /// Tiles finished.
        tiles_done: usize,
        /// Tiles in all.
        tiles_total: usize,
        /// Where the checkpoint is.
        checkpoint: PathBuf,
    },
}

/// Radiance of a scene along a ray given in the scene frame (see module docs).
pub trait SceneRadiance: Sync {
    /// Radiance arriving at `origin` from direction −`direction` (i.e. seen looking along `direction`).
    fn radiance(&self, origin: DVec3, direction: DVec3) -> [f32; 3];

    /// [`radiance`](Self::radiance) of many rays: `out[i]` for ray `i` (equal lengths). Scenes
    /// that answer batches faster (Embree packets) override it.
    fn radiance_batch(&self, rays: RaysSoa<'_>, out: &mut [[f32; 3]]) {
        for (i, o) in out.iter_mut().enumerate() {
            let (origin, direction) = rays.ray(i);
            *o = self.radiance(origin, direction);
        }
    }
}

/// A uniform emitter filling every direction: rendering it gives the white image (vignetting).
#[derive(Debug, Clone, Copy)]
pub struct UniformEmitter(pub [f32; 3]);

impl SceneRadiance for UniformEmitter {
    fn radiance(&self, _: DVec3, _: DVec3) -> [f32; 3] {
        self.0
    }
}

/// A scene seen through the camera's housing (lens hood, barrel, body): a ray that leaves the main
/// lens and hits any housing triangle (Embree occlusion query, scene frame) carries no light; the
/// housing is matte black inside. Off unless a housing is given (`render --housing FILE`), so what
/// it changes can be measured against the same render without it.
pub struct Housed<'a> {
    /// Occluders, scene frame (their surfaces are ignored).
    pub housing: &'a crate::scene::world::World,
    /// What the unoccluded rays see.
    pub inner: &'a dyn SceneRadiance,
}

impl SceneRadiance for Housed<'_> {
    fn radiance(&self, origin: DVec3, direction: DVec3) -> [f32; 3] {
        let ray = crate::scene::embree::Ray::new(origin, direction);
        if self.housing.scene.occluded(&ray) {
            [0.0; 3]
        } else {
            self.inner.radiance(origin, direction)
        }
    }

    /// Occlusion tests for the whole batch (Embree packets), then the inner scene's batch query
    /// for the rays that pass (the same values as [`radiance`](Self::radiance) ray by ray).
    fn radiance_batch(&self, rays: RaysSoa<'_>, out: &mut [[f32; 3]]) {
        const CHUNK: usize = crate::optics::batch::BLOCK;
        let mut blocked = [false; CHUNK];
        let mut open = [[0.0f64; CHUNK]; 6];
        let mut seen = [[0.0f32; 3]; CHUNK];
        for (start, os) in (0..rays.len()).step_by(CHUNK).zip(out.chunks_mut(CHUNK)) {
            let n = os.len();
            let rs = rays.slice(start..start + n);
            let blocked = &mut blocked[..n];
            if self.housing.scene.occluded_coherent(rs, blocked).is_err() {
                // a device error of this batch: answer it ray by ray
                for (i, o) in os.iter_mut().enumerate() {
                    let (origin, direction) = rs.ray(i);
                    *o = self.radiance(origin, direction);
                }
                continue;
            }
            // the open rays moved to the front of the columns (every ray written, only the open
            // ones advance)
            let mut n_open = 0;
            for (i, &b) in blocked.iter().enumerate() {
                let (o, d) = rs.ray(i);
                let coords = o.to_array().into_iter().chain(d.to_array());
                for (column, x) in open.iter_mut().zip(coords) {
                    column[n_open] = x;
                }
                n_open += !b as usize;
            }
            self.inner
                .radiance_batch(RaysSoa::from_columns(&open, n_open), &mut seen[..n_open]);
            let mut k = 0;
            for (o, &b) in os.iter_mut().zip(blocked.iter()) {
                *o = if b { [0.0; 3] } else { seen[k] };
                k += !b as usize;
            }
        }
    }
}

/// Render settings.
#[derive(Debug, Clone)]
pub struct RenderSettings {
    /// Samples per pixel.
    pub spp: u32,
    /// Seed of the per-pixel sample streams.
    pub seed: u64,
    /// Tile side in pixels.
    pub tile_px: usize,
    /// Checkpoint file (none: no checkpoints).
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    pub checkpoint_interval_s: f64,
    /// Hash of all inputs; a checkpoint with another hash is refused.
    pub inputs_hash: String,
    /// Continue from the checkpoint if it exists.
    pub resume: bool,
    /// Dispersion: trace each sample through the main lens at three wavelengths (the Abbe number's
    /// long line, the index line and its short line: C, d, F for d-line data; see
    /// [`crate::optics::dispersion`]) and take red, green and blue from them. The microlens array
    /// does not disperse (the camera file gives it no Abbe number). Off by default: then one trace at
    /// the index line gives all three channels, and with it on the green channel equals that render.
    pub dispersion: bool,
    /// Arithmetic of the main-lens block trace: f64 (exact, the default) or f32 (about 2× the lens
    /// throughput; the speed-against-accuracy study measures what it changes).
    pub trace_precision: Precision,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            spp: 16,
            seed: 0,
            tile_px: 32,
            checkpoint: None,
            checkpoint_interval_s: 30.0,
            inputs_hash: String::new(),
            resume: false,
            dispersion: false,
            trace_precision: Precision::F64,
        }
    }
}

/// Maps a lens-frame ray into the scene frame.
#[inline]
pub fn scene_from_lens(sensor_z_mm: f64, origin: DVec3, direction: DVec3) -> (DVec3, DVec3) {
    (
        DVec3::new(origin.x, -origin.y, sensor_z_mm - origin.z),
        DVec3::new(direction.x, -direction.y, -direction.z),
    )
}

/// Time spent per stage, summed over worker threads (nanoseconds), and sample counts.
#[derive(Debug, Default)]
pub struct RenderStats {
    /// Sensor → MLA → main-lens rear (sampling and microlens refraction).
    pub mla_ns: AtomicU64,
    /// Exact main-lens trace (block tracer).
    pub lens_ns: AtomicU64,
    /// Scene queries and shading (Embree closest hit + texture / emission).
    pub scene_ns: AtomicU64,
    /// Accumulation into pixels.
    pub accumulate_ns: AtomicU64,
    /// Camera samples generated.
    pub samples: AtomicU64,
    /// Samples that reached the scene.
    pub passed: AtomicU64,
}

impl RenderStats {
    /// A plain-text breakdown: seconds and share per stage, pass fraction.
    pub fn report(&self) -> String {
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        let stages = [
            ("MLA (sampling, microlens refraction)", get(&self.mla_ns)),
            ("main lens (exact block trace)", get(&self.lens_ns)),
            ("scene (Embree + shading)", get(&self.scene_ns)),
            ("accumulation", get(&self.accumulate_ns)),
        ];
        let total: u64 = stages.iter().map(|s| s.1).sum::<u64>().max(1);
        let mut out = String::new();
        for (name, ns) in stages {
            out += &format!(
                "{name:<40} {:>9.3} s  {:>5.1} %\n",
                ns as f64 * 1e-9,
                100.0 * ns as f64 / total as f64
            );
        }
        let (n, p) = (get(&self.samples), get(&self.passed));
        out += &format!(
            "samples {n}, reached the scene {p} ({:.1} %), {:.2} M samples per thread-second\n",
            100.0 * p as f64 / n.max(1) as f64,
            n as f64 / (total as f64 * 1e-9) / 1e6
        );
        out
    }
}

struct Lanes {
    block: Block,
    pixel: [u32; BLOCK],
    weight: [f64; BLOCK],
    fill: usize,
}

/// Renders one tile: samples in pixel order, then sample order, packed into blocks of [`BLOCK`] rays
/// for the main-lens trace. Each pixel's sum runs over its samples in ascending order, so the result
/// depends neither on the block packing nor on the thread.
// Lanes index several structure-of-arrays fields at once, so index loops read best here.
#[allow(clippy::needless_range_loop)]
fn render_tile(
    camera: &Camera,
    lenses: &[BlockTracer],
    scene: &dyn SceneRadiance,
    settings: &RenderSettings,
    t: Tile,
    stats: &RenderStats,
) -> Vec<[f32; 3]> {
    let width = camera.sensor.width_px as usize;
    let generator = RayGenerator::new(camera);
    let mut acc = vec![[0.0f64; 3]; t.w * t.h];
    let mut lanes = Lanes {
        block: Block::default(),
        pixel: [0; BLOCK],
        weight: [0.0; BLOCK],
        fill: 0,
    };
    let ns = |d: std::time::Duration| d.as_nanos() as u64;
    // One trace at the index line gives all channels; with dispersion, lens `c` gives channel `c`.
    let channels: &[(usize, usize)] = if lenses.len() == 3 {
        &[(0, 1), (1, 2), (2, 3)]
    } else {
        &[(0, 3)]
    };
    let mut traced = Block::default();
    let mut columns = [[0.0f64; BLOCK]; 6];
    let mut live = [0u16; BLOCK];
    let mut seen = [[0.0f32; 3]; BLOCK];
    let mut flush = |lanes: &mut Lanes, acc: &mut [[f64; 3]]| {
        let flush_start = Instant::now();
        let mut passed = 0;
        // Samples that reached the scene are counted on the index-line trace (the middle one).
        let counted = lenses.len() / 2;
        for (k, (lens, range)) in lenses.iter().zip(channels).enumerate() {
            let t0 = Instant::now();
            // the last trace takes the block itself (it is refilled for the next flush), the
            // others (dispersion) a copy
            let b: &Block = if k + 1 == lenses.len() {
                lens.trace(&mut lanes.block, Direction::Reverse);
                &lanes.block
            } else {
                traced.clone_from(&lanes.block);
                lens.trace(&mut traced, Direction::Reverse);
                &traced
            };
            let t1 = Instant::now();
            // the live lanes' rays in the scene frame, moved to the front of the columns (every
            // lane is written, only the live ones advance) and queried as one batch
            let mut n_live = 0;
            for l in 0..lanes.fill {
                let (o, d) = scene_from_lens(
                    camera.sensor_z_mm,
                    DVec3::new(b.ox[l], b.oy[l], b.oz[l]),
                    DVec3::new(b.dx[l], b.dy[l], b.dz[l]),
                );
                let coords = [o.x, o.y, o.z, d.x, d.y, d.z];
                for (column, x) in columns.iter_mut().zip(coords) {
                    column[n_live] = x;
                }
                live[n_live] = l as u16;
                n_live += (b.status[l] == ALIVE) as usize;
            }
            scene.radiance_batch(RaysSoa::from_columns(&columns, n_live), &mut seen[..n_live]);
            passed += if k == counted { n_live as u64 } else { 0 };
            let t2 = Instant::now();
            // live lanes in lane order, so each pixel still sums its samples in ascending order
            for (&l, radiance) in live[..n_live].iter().zip(&seen) {
                let l = usize::from(l);
                let a = &mut acc[lanes.pixel[l] as usize];
                for c in range.0..range.1 {
                    a[c] += f64::from(radiance[c]) * lanes.weight[l];
                }
            }
            let t3 = Instant::now();
            stats.lens_ns.fetch_add(ns(t1 - t0), Ordering::Relaxed);
            stats.scene_ns.fetch_add(ns(t2 - t1), Ordering::Relaxed);
            stats
                .accumulate_ns
                .fetch_add(ns(t3 - t2), Ordering::Relaxed);
        }
        stats.passed.fetch_add(passed, Ordering::Relaxed);
        lanes.fill = 0;
        ns(flush_start.elapsed())
    };
    // Sampling time is the tile's time minus the block flushes (no clock reads per pixel).
    let tile_start = Instant::now();
    let mut flush_ns = 0u64;
    let mut samples = SampleBlock::default();
    let mut requests = SampleRequests::default();
    let mut drawn = [[0.0f64; BLOCK]; 4];
    let sensor = &camera.sensor;
    let mut step = |lanes: &mut Lanes,
                    requests: &SampleRequests,
                    samples: &mut SampleBlock,
                    acc: &mut [[f64; 3]]| {
        // the sample streams, the pixel-plane points and the microlens step for the whole block
        // (`samples` holds each lane's pixel column and row until here), then lens and scene
        sample_block(requests, &mut drawn);
        for l in 0..lanes.fill {
            (samples.x_mm[l], samples.y_mm[l]) =
                sensor.position_mm(samples.x_mm[l] + drawn[0][l], samples.y_mm[l] + drawn[1][l]);
        }
        (samples.u, samples.v) = (drawn[2], drawn[3]);
        generator.to_main_lens_block(samples, lanes.fill, &mut lanes.block, &mut lanes.weight);
        flush(lanes, acc)
    };
    for r in 0..t.h {
        for c in 0..t.w {
            let (row, col) = (t.row0 + r, t.col0 + c);
            let sampler = PixelSampler::new(settings.seed, (row * width + col) as u64);
            let local = (r * t.w + c) as u32;
            for n in 0..u64::from(settings.spp) {
                let l = lanes.fill;
                requests.set(l, &sampler, n);
                (samples.x_mm[l], samples.y_mm[l]) = (col as f64, row as f64);
                lanes.pixel[l] = local;
                lanes.fill += 1;
                if lanes.fill == BLOCK {
                    flush_ns += step(&mut lanes, &requests, &mut samples, &mut acc);
                }
            }
        }
    }
    if lanes.fill > 0 {
        flush_ns += step(&mut lanes, &requests, &mut samples, &mut acc);
    }
    let tile_ns = tile_start.elapsed().as_nanos() as u64;
    stats
        .mla_ns
        .fetch_add(tile_ns.saturating_sub(flush_ns), Ordering::Relaxed);
    stats.samples.fetch_add(
        (t.w * t.h) as u64 * u64::from(settings.spp),
        Ordering::Relaxed,
    );
    let inv = 1.0 / f64::from(settings.spp.max(1));
    acc.iter()
        .map(|a| {
            [
                (a[0] * inv) as f32,
                (a[1] * inv) as f32,
                (a[2] * inv) as f32,
            ]
        })
        .collect()
}

/// A rectangular block of pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tile {
    /// First column.
    pub col0: usize,
    /// First row.
    pub row0: usize,
    /// Width.
    pub w: usize,
    /// Height.
    pub h: usize,
}

/// Tiles covering a `width × height` image in row-major order.
pub fn tiles(width: usize, height: usize, tile_px: usize) -> Vec<Tile> {
    let mut out = Vec::new();
    for row0 in (0..height).step_by(tile_px) {
        for col0 in (0..width).step_by(tile_px) {
            out.push(Tile {
                col0,
                row0,
                w: tile_px.min(width - col0),
                h: tile_px.min(height - row0),
            });
        }
    }
    out
}

/// Progress reported while rendering.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Camera samples done so far (this run and any resumed checkpoint).
    pub samples_done: u64,
    /// Camera samples in the whole render.
    pub samples_total: u64,
}

/// Renders the whole sensor. `progress` is called from worker threads after each tile; `cancel`
/// is polled between batches of tiles: when it turns true, a checkpoint is written (if configured)
/// and [`RenderError::Interrupted`] is returned.
pub fn render(
    camera: &Camera,
    scene: &dyn SceneRadiance,
    settings: &RenderSettings,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
) -> Result<Image, RenderError> {
    render_with_stats(
        camera,
        scene,
        settings,
        progress,
        cancel,
        &RenderStats::default(),
    )
}

/// [`render`], adding the time spent per stage to `stats`.
pub fn render_with_stats(
    camera: &Camera,
    scene: &dyn SceneRadiance,
    settings: &RenderSettings,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
    stats: &RenderStats,
) -> Result<Image, RenderError> {
    if settings.spp == 0 {
        return Err(RenderError::Settings("spp must be ≥ 1".into()));
    }
    if settings.tile_px == 0 {
        return Err(RenderError::Settings("tile size must be ≥ 1".into()));
    }
    let (width, height) = (
        camera.sensor.width_px as usize,
        camera.sensor.height_px as usize,
    );
    let all = tiles(width, height, settings.tile_px);
    let mut done: Vec<Option<Vec<[f32; 3]>>> = vec![None; all.len()];
    if settings.resume {
        if let Some(path) = &settings.checkpoint {
            if path.exists() {
                checkpoint::load(path, settings, width, height, &all, &mut done)?;
            }
        }
    }
    let flat_lenses = main_lens_traces(camera, settings.dispersion, settings.trace_precision)?;
    let per_px = u64::from(settings.spp);
    let samples_total = (width * height) as u64 * per_px;
    let counter = AtomicU64::new(
        done.iter()
            .zip(&all)
            .filter(|(d, _)| d.is_some())
            .map(|(_, t)| (t.w * t.h) as u64 * per_px)
            .sum(),
    );
    let todo: Vec<usize> = (0..all.len()).filter(|&i| done[i].is_none()).collect();
    let batch = (rayon::current_num_threads() * 4).max(1);
    let mut last_checkpoint = std::time::Instant::now();
    for chunk in todo.chunks(batch) {
        if cancel.load(Ordering::Relaxed) {
            return Err(interrupted(settings, width, height, &all, &done));
        }
        let results: Vec<(usize, Vec<[f32; 3]>)> = chunk
            .par_iter()
            .map(|&ti| {
                let t = all[ti];
                let px = render_tile(camera, &flat_lenses, scene, settings, t, stats);
                let n = counter.fetch_add((t.w * t.h) as u64 * per_px, Ordering::Relaxed)
                    + (t.w * t.h) as u64 * per_px;
                progress(Progress {
                    samples_done: n,
                    samples_total,
                });
                (ti, px)
            })
            .collect();
        for (ti, px) in results {
            done[ti] = Some(px);
        }
        if let Some(path) = &settings.checkpoint {
            if last_checkpoint.elapsed().as_secs_f64() >= settings.checkpoint_interval_s {
                checkpoint::save(path, settings, width, height, &all, &done)?;
                last_checkpoint = std::time::Instant::now();
            }
        }
    }
    let mut image = Image::new(width, height);
    for (t, px) in all.iter().zip(done) {
        let px = px.expect("every tile rendered");
        for r in 0..t.h {
            let dst = (t.row0 + r) * width + t.col0;
            image.pixels[dst..dst + t.w].copy_from_slice(&px[r * t.w..(r + 1) * t.w]);
        }
    }
    Ok(image)
}

/// The block tracers of the main lens: one at the index line, or (dispersion) one per channel at
/// the wavelengths of [`crate::optics::dispersion::IndexLine::rgb_nm`].
fn main_lens_traces(
    camera: &Camera,
    dispersion: bool,
    precision: Precision,
) -> Result<Vec<BlockTracer>, RenderError> {
    if !dispersion {
        return Ok(vec![BlockTracer::new(&camera.state, precision)]);
    }
    use crate::optics::dispersion::{state_at_wavelength, IndexLine};
    let line = IndexLine::named(&camera.lens.index_line).ok_or_else(|| {
        RenderError::Settings(format!(
            "dispersion: lens {:?} gives its indices at line {:?}; only d and e are supported",
            camera.lens.name, camera.lens.index_line
        ))
    })?;
    line.rgb_nm()
        .iter()
        .map(|&nm| {
            state_at_wavelength(&camera.lens, &camera.state, nm)
                .map(|s| BlockTracer::new(&s, precision))
                .map_err(|e| RenderError::Settings(format!("dispersion at {nm} nm: {e}")))
        })
        .collect()
}

fn interrupted(
    settings: &RenderSettings,
    width: usize,
    height: usize,
    all: &[Tile],
    done: &[Option<Vec<[f32; 3]>>],
) -> RenderError {
    let tiles_done = done.iter().filter(|d| d.is_some()).count();
    match &settings.checkpoint {
        Some(path) => match checkpoint::save(path, settings, width, height, all, done) {
            Ok(()) => RenderError::Interrupted {
                tiles_done,
                tiles_total: all.len(),
                checkpoint: path.clone(),
            },
            Err(e) => e,
        },
        None => RenderError::Settings(format!(
            "interrupted after {tiles_done} of {} tiles (no checkpoint file configured)",
            all.len()
        )),
    }
}

impl SceneRadiance for crate::scene::world::World {
    fn radiance(&self, origin: DVec3, direction: DVec3) -> [f32; 3] {
        let ray = crate::scene::embree::Ray::new(origin, direction);
        self.hit_radiance(self.scene.intersect(&ray).as_ref())
    }

    /// Embree packets of 8 or 16 (camera rays of a block are coherent: the same hits as single
    /// queries, about twice as fast).
    fn radiance_batch(&self, rays: RaysSoa<'_>, out: &mut [[f32; 3]]) {
        const CHUNK: usize = crate::optics::batch::BLOCK;
        let mut points = [None; CHUNK];
        for (start, os) in (0..rays.len()).step_by(CHUNK).zip(out.chunks_mut(CHUNK)) {
            let rs = rays.slice(start..start + os.len());
            let points = &mut points[..os.len()];
            if self.scene.surface_points_coherent(rs, points).is_err() {
                // a device error of this batch: answer it ray by ray, as `radiance` does
                for (i, o) in os.iter_mut().enumerate() {
                    let (origin, direction) = rs.ray(i);
                    *o = SceneRadiance::radiance(self, origin, direction);
                }
                continue;
            }
            self.radiance_at_batch(points, os);
        }
    }
}
