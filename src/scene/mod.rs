//! Scene layer: Embree (through our own C shim in `ffi/`), meshes, OBJ import, textures,
//! calibration targets, housing meshes and scene files.
//!
//! # Conventions
//! - Scene frame: right-handed, mm. The default camera sits at the origin looking along +z;
//!   targets face −z.
//! - Embree works in `f32`; the API here is `f64` (`glam::DVec3`), rounded on the way in.
//! - Triangles (v0, v1, v2): barycentrics (u, v) weight v1 and v2; the geometric normal is
//!   `(v1 − v0) × (v2 − v0)` normalised (counter-clockwise faces the viewer).
//! - Texture coordinates have v up (OBJ); surface values are emitted radiance (linear RGB).
//! - Transforms: scale, then rotate (`rotate_deg`, degrees about x, then y, then z), then
//!   translate.
//!
//! `unsafe` lives only in [`embree`] and the private bindgen module `sys`.
pub mod embree;
pub mod file;
pub mod housing;
pub mod mesh;
pub mod obj;
mod sys;
pub mod target;
pub mod texture;
pub mod transform;
pub mod world;

pub use embree::{
    embree_major_version, EmbreeError, Hit, ObjectId, Ray, RayColumns, RaysSoa, Scene,
    SceneBuilder, SurfacePoint,
};
pub use file::{check_scene_file, default_world, load_scene_file, SceneFile, SceneFileError};
pub use mesh::{Bounds, TriangleMesh};
pub use texture::Texture;
pub use transform::Transform;
pub use world::{SceneObject, SceneSummary, Surface, World};
