//! Plenoptic camera: microlens array, sensor, SPC configuration, ray generation.
pub mod mla;
pub mod sensor;

pub use mla::{Lattice, MicrolensModel, Mla};
pub use sensor::Sensor;

/// Errors of camera construction and validation.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// A field has an impossible value.
    #[error("invalid camera: {field}: {reason}")]
    Invalid {
        /// The offending field (dotted path as in the camera file).
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A sensor preset name that does not exist.
    #[error("unknown sensor preset '{name}' (known: {known})")]
    UnknownSensor {
        /// The name asked for.
        name: String,
        /// The known preset names.
        known: String,
    },
}
