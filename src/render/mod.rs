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
//!
//! Two levels:
//! - [`Job`]: the library-level render job — load a camera and a scene (or a white image, with
//!   housing occluders), hash the inputs, check the outputs are writable, render with checkpoints
//!   and resume, write EXR + PNG + JSON sidecar atomically (or return the image in memory). What
//!   `plenosim render`, the demo and the experiments run.
//! - [`render`] / [`render_with_stats`]: the tile loop over an in-memory camera and scene.
//!
//! Files: [`settings`](RenderSettings), [`scene`](SceneRadiance) adapters (uniform emitter,
//! housing, Embree world, the frame map), [`main_lens`](MainLensTracing) tracing per channel,
//! [`tile`](Tile) (tiles and the work of one tile), the [`parallel`](render) loop with progress,
//! [`stats`](RenderStats), [`job`](Job), [`checkpoint`], [`output`] and [`sampler`]; [`aov`]
//! (ground-truth outputs beside the radiance), [`shard`] (a render split into N pieces) and
//! [`merge`] (the pieces joined, byte-identical to one piece); [`grid_camera_rays`] (the renderer's own rays on a pixel grid, for main-lens-only studies); [`tolerance`] (the cheapest settings
//! that keep the shift within `--tolerance-px` of the most exact model).
pub mod aov;
pub mod checkpoint;
pub mod diffraction;
mod error;
mod exr_blocks;
mod grid_rays;
mod job;
mod main_lens;
pub mod merge;
pub mod output;
mod parallel;
pub mod psf;
pub mod sampler;
mod scene;
mod settings;
pub mod shard;
mod stats;
mod tile;
pub mod tolerance;

pub use aov::{Aov, AovImage, AovSet};
pub use error::RenderError;
pub use grid_rays::grid_camera_rays;
pub use job::{checkpoint_path, Job, JobOutcome, JobSettings, SceneChoice};
pub use main_lens::{MainLensTracing, Pass};
pub use output::Image;
pub use parallel::{render, render_with_aovs, render_with_stats, Progress};
pub use scene::{scene_from_lens, Housed, SceneRadiance, UniformEmitter};
pub use settings::RenderSettings;
pub use shard::Shard;
pub use stats::RenderStats;
pub use tile::{tiles, Tile};
