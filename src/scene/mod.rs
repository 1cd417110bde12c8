//! Embree scene (safe wrapper over the ffi/ shim), meshes, textures, calibration targets, housing.
mod sys;
pub mod embree;
pub use embree::{embree_major_version, EmbreeError, Hit, ObjectId, Ray, Scene, SceneBuilder};
