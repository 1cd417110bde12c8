//! Plenoptic camera: microlens array, sensor, SPC configuration, ray generation.
