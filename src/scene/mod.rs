//! Embree scene (safe wrapper over the ffi/ shim), meshes, textures, calibration targets, housing.
