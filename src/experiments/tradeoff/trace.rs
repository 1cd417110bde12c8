//! f32 against f64 on the camera's own rays: how far the f32 main-lens trace lands from the f64
//! trace at the target planes, and what each costs, trace alone.
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::experiments::measure::scene_z_mm;
use crate::experiments::setups::{invalid, BuiltSetup, HarnessError};
use crate::optics::batch::{f64x, BlockTracer, Precision, ALIVE, BLOCK};
use crate::optics::Direction;
use crate::render::grid_camera_rays;

/// f32 against f64 on the camera's own rays (see [`compare_trace_precision`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceComparison {
    /// Rays traced (sensor → MLA → main lens, a pixel grid with 4 samples each).
    pub rays: usize,
    /// Rays that passed in both precisions.
    pub passed_both: usize,
    /// Rays that passed in one precision only (rim rays).
    pub status_mismatch: usize,
    /// Largest lateral deviation of the f32 ray from the f64 ray at the target planes, in
    /// sub-aperture pixels (object-plane mm × d/o / d_ML, the projection the harness uses).
    pub max_deviation_subaperture_px: f64,
    /// RMS of that deviation.
    pub rms_deviation_subaperture_px: f64,
    /// Largest angle between the f32 and the f64 output direction (rad).
    pub max_direction_error_rad: f64,
    /// Trace-only throughput, f64 blocks, one thread (rays/s).
    pub f64_rays_per_s: f64,
    /// Trace-only throughput, f32 blocks, one thread (rays/s).
    pub f32_rays_per_s: f64,
}

/// Traces the camera's rays (every `stride`-th pixel in both axes, 4 samples each, seed `seed`)
/// through the main lens in f64 and in f32 and compares them where both pass: lateral deviation at
/// each of `distances_mm` (object plane, scaled by d/o onto the MLA and divided by d_ML, i.e. in
/// sub-aperture pixels) and direction error; and the trace-only throughput of each precision on one
/// thread (blocks re-traced until each precision has run ≥ 0.2 s).
pub fn compare_trace_precision(
    setup: &BuiltSetup,
    distances_mm: &[f64],
    stride: usize,
    seed: u64,
) -> Result<TraceComparison, HarnessError> {
    let camera = &setup.camera;
    let p = &setup.params;
    let blocks: Vec<(f64x::Block, usize)> = grid_camera_rays(camera, stride, seed, 4)
        .chunks(BLOCK)
        .map(|c| (f64x::Block::from_rays(c), c.len()))
        .collect();
    let rays: usize = blocks.iter().map(|b| b.1).sum();
    if rays == 0 {
        return Err(invalid(
            "trace comparison",
            "no camera ray reached the main lens",
        ));
    }
    let run = |precision: Precision| -> (Vec<f64x::Block>, f64) {
        let tracer = BlockTracer::new(&camera.state, precision);
        let t0 = Instant::now();
        let mut passes = 0u32;
        loop {
            let out: Vec<f64x::Block> = blocks
                .iter()
                .map(|(b, _)| {
                    let mut b = b.clone();
                    tracer.trace(&mut b, Direction::Reverse);
                    b
                })
                .collect();
            passes += 1;
            if t0.elapsed().as_secs_f64() >= 0.2 {
                let rate = (rays as f64 * f64::from(passes)) / t0.elapsed().as_secs_f64();
                return (out, rate);
            }
        }
    };
    let (b64, f64_rays_per_s) = run(Precision::F64);
    let (b32, f32_rays_per_s) = run(Precision::F32);
    // Object planes in the lens frame (lens z = sensor_z − scene z).
    let planes: Vec<(f64, f64)> = distances_mm
        .iter()
        .map(|&o| {
            (
                camera.sensor_z_mm - scene_z_mm(setup, o),
                p.d_mm / o / p.d_ml_mm,
            )
        })
        .collect();
    let (mut passed_both, mut status_mismatch) = (0usize, 0usize);
    let (mut max_dev, mut sum_dev2, mut n_dev, mut max_dir) = (0.0f64, 0.0f64, 0usize, 0.0f64);
    for ((a, b), (_, fill)) in b64.iter().zip(&b32).zip(&blocks) {
        for l in 0..*fill {
            let (ok_a, ok_b) = (a.status[l] == ALIVE, b.status[l] == ALIVE);
            if ok_a != ok_b {
                status_mismatch += 1;
            }
            if !(ok_a && ok_b) {
                continue;
            }
            passed_both += 1;
            let da = glam::DVec3::new(a.dx[l], a.dy[l], a.dz[l]);
            let db = glam::DVec3::new(b.dx[l], b.dy[l], b.dz[l]);
            max_dir = max_dir.max(da.normalize().angle_between(db.normalize()));
            for &(z, scale) in &planes {
                let ta = (z - a.oz[l]) / a.dz[l];
                let tb = (z - b.oz[l]) / b.dz[l];
                let ex = (a.ox[l] + ta * a.dx[l]) - (b.ox[l] + tb * b.dx[l]);
                let ey = (a.oy[l] + ta * a.dy[l]) - (b.oy[l] + tb * b.dy[l]);
                let dev = ex.hypot(ey) * scale;
                max_dev = max_dev.max(dev);
                sum_dev2 += dev * dev;
                n_dev += 1;
            }
        }
    }
    Ok(TraceComparison {
        rays,
        passed_both,
        status_mismatch,
        max_deviation_subaperture_px: max_dev,
        rms_deviation_subaperture_px: (sum_dev2 / n_dev.max(1) as f64).sqrt(),
        max_direction_error_rad: max_dir,
        f64_rays_per_s,
        f32_rays_per_s,
    })
}
