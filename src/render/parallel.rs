//! The parallel loop over a sensor's tiles: rayon over batches of tiles, progress after each tile,
//! checkpoints between batches, cancellation, and the finished tiles assembled into the image.
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use rayon::prelude::*;

use super::diffraction::RenderDiffraction;
use super::main_lens::MainLensTracing;
use super::scene::SceneRadiance;
use super::shard::tiles_per_row;
use super::tile::{render_tile, tiles, Tile};
use super::{checkpoint, AovImage, Image, RenderError, RenderSettings, RenderStats};
use crate::camera::config::Camera;

/// Progress reported while rendering.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Camera samples done so far (this run and any resumed checkpoint).
    pub samples_done: u64,
    /// Camera samples in the whole render.
    pub samples_total: u64,
}

/// Renders the whole sensor (or, with [`RenderSettings::shard`], that shard's tiles). `progress` is called from worker threads after each tile; `cancel`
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
    render_with_aovs(camera, scene, settings, progress, cancel, stats).map(|(image, _)| image)
}

/// [`render_with_stats`], returning the ground-truth AOV images of `settings.aovs` too (in layer
/// order; see [`super::aov`]).
pub fn render_with_aovs(
    camera: &Camera,
    scene: &dyn SceneRadiance,
    settings: &RenderSettings,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &AtomicBool,
    stats: &RenderStats,
) -> Result<(Image, Vec<AovImage>), RenderError> {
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
    let lenses = MainLensTracing::new(camera, settings.dispersion, settings.trace_precision)?;
    let wavelengths =
        super::diffraction::pass_wavelengths_nm(camera, &settings.diffraction, settings.dispersion);
    let diffraction = match wavelengths {
        Ok(w) => RenderDiffraction::new(camera, &lenses, &settings.diffraction, &w)?,
        Err(e) if settings.diffraction.at_stop() || settings.diffraction.at_mla() => return Err(e),
        Err(_) => None,
    };
    let per_px = u64::from(settings.spp);
    // A shard renders only its tiles (see `shard`); the rest of the image stays black.
    let per_row = tiles_per_row(&all);
    let mine = |i: usize| settings.shard.is_none_or(|s| s.owns(i, per_row, all.len()));
    let samples_total: u64 = (0..all.len())
        .filter(|&i| mine(i))
        .map(|i| (all[i].w * all[i].h) as u64 * per_px)
        .sum();
    let counter = AtomicU64::new(
        (0..all.len())
            .filter(|&i| mine(i) && done[i].is_some())
            .map(|i| (all[i].w * all[i].h) as u64 * per_px)
            .sum(),
    );
    let todo: Vec<usize> = (0..all.len())
        .filter(|&i| mine(i) && done[i].is_none())
        .collect();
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
                let px = render_tile(
                    camera,
                    &lenses,
                    diffraction.as_ref(),
                    scene,
                    settings,
                    t,
                    stats,
                );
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
    // layer 0 is the radiance, then one plane per AOV (each tile buffer holds them in turn)
    let layers = settings.aovs.layers();
    let mut planes = vec![Image::new(width, height); layers];
    for (i, (t, px)) in all.iter().zip(done).enumerate() {
        if !mine(i) {
            continue;
        }
        let px = px.expect("every tile rendered");
        let n = t.w * t.h;
        for (k, plane) in planes.iter_mut().enumerate() {
            let src = &px[k * n..(k + 1) * n];
            for r in 0..t.h {
                let dst = (t.row0 + r) * width + t.col0;
                plane.pixels[dst..dst + t.w].copy_from_slice(&src[r * t.w..(r + 1) * t.w]);
            }
        }
    }
    let mut planes = planes.into_iter();
    let image = planes.next().expect("the radiance layer");
    let aovs = settings
        .aovs
        .iter()
        .zip(planes)
        .map(|(aov, p)| AovImage {
            aov,
            width,
            height,
            pixels: p.pixels,
        })
        .collect();
    Ok((image, aovs))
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
