//! Plenoptic camera: microlens array, sensor, SPC configuration (camera files and the design
//! assistant), ray generation from the sensor through the MLA and the main lens, and placing
//! targets in front of a camera.
pub mod config;
pub mod design;
pub mod fpc;
pub mod kind;
pub mod mla;
pub mod mla_lookup;
pub mod placement;
pub mod raygen;
pub mod sensor;
pub mod truth;

use std::path::PathBuf;

pub use config::{Camera, CameraFile, FocusSetting};
pub use design::{conventional_camera, design_spc, Design, DesignBase, DesignRequest};
pub use kind::CameraKind;
pub use mla::{Lattice, MicrolensModel, Mla};
pub use placement::{PlacementError, TargetKind, TargetPlacement};
pub use sensor::Sensor;
pub use truth::{camera_truth, CameraTruth, TruthError, TruthOptions};

use crate::optics::{LensFileError, OpticsError};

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
    /// The camera file cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The camera file is not valid TOML or misses a field.
    #[error("{path}: {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong (names the field).
        reason: String,
    },
    /// The lens file is malformed.
    #[error(transparent)]
    LensFile(#[from] LensFileError),
    /// The lens cannot be set up as asked (f-number, focus, zoom).
    #[error(transparent)]
    Optics(#[from] OpticsError),
    /// An error while resolving a camera file, with the file named.
    #[error("{path}: {source}")]
    InFile {
        /// The camera file.
        path: PathBuf,
        /// The error.
        source: Box<CameraError>,
    },
}

impl CameraError {
    /// Wraps the error with the camera file it came from (unless it already names a file).
    pub fn in_file(self, path: &std::path::Path) -> CameraError {
        match self {
            e @ (CameraError::Io { .. }
            | CameraError::Parse { .. }
            | CameraError::InFile { .. }) => e,
            e => CameraError::InFile {
                path: path.to_path_buf(),
                source: Box::new(e),
            },
        }
    }
}
