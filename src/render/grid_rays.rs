//! The camera's own rays on a pixel grid, drawn as the renderer draws them: for studies that
//! trace the main lens alone (f32 against f64, housing hits, trace-only benches) and must see
//! the rays a render would see, not a grid of their own.
use glam::DVec2;

use crate::camera::raygen::RayGenerator;
use crate::camera::Camera;
use crate::optics::Ray;

use super::sampler::PixelSampler;

/// The rays leaving the main lens's last surface toward the MLA (lens frame) for every
/// `stride`-th pixel in both axes (row-major), `samples_per_pixel` samples each from the
/// renderer's [`PixelSampler`] with `seed`, pixel index `row · width + col`. Samples the MLA or
/// the main lens's rear aperture stops are left out, so the list can be shorter than
/// pixels × samples.
pub fn grid_camera_rays(
    camera: &Camera,
    stride: usize,
    seed: u64,
    samples_per_pixel: u64,
) -> Vec<Ray> {
    let stride = stride.max(1);
    let generator = RayGenerator::new(camera);
    let (w, h) = (
        camera.sensor.width_px as usize,
        camera.sensor.height_px as usize,
    );
    let mut rays = Vec::new();
    for row in (0..h).step_by(stride) {
        for col in (0..w).step_by(stride) {
            let sampler = PixelSampler::new(seed, (row * w + col) as u64);
            for n in 0..samples_per_pixel {
                let (q, ap) = sampler.sample(n);
                let (x, y) = camera
                    .sensor
                    .position_mm(col as f64 + q.x, row as f64 + q.y);
                if let Ok(cr) = generator.to_main_lens(DVec2::new(x, y), ap) {
                    rays.push(cr.ray);
                }
            }
        }
    }
    rays
}
