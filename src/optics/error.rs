//! Error types of the optics module.
use std::path::PathBuf;

/// A lens file (TOML or neutral JSON) that could not be turned into a [`crate::optics::Lens`].
///
/// Every variant names the file; semantic errors also name the surface label (or table) and field.
#[derive(Debug, thiserror::Error)]
pub enum LensFileError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// File path.
        file: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The file is not valid TOML/JSON or a value has the wrong type.
    #[error("{file}: syntax: {message}")]
    Syntax {
        /// File path.
        file: PathBuf,
        /// Parser message (includes the key path where the parser knows it).
        message: String,
    },
    /// A value is missing or not allowed.
    #[error("{file}: surface {label:?}, field `{field}`: {reason}")]
    Field {
        /// File path.
        file: PathBuf,
        /// Surface label, or the table name (`lens`, `variable`) for lens-level fields.
        label: String,
        /// Field name as written in the file.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// Errors of optical computations (geometry, focus, apertures).
#[derive(Debug, thiserror::Error)]
pub enum OpticsError {
    /// A lens file problem.
    #[error(transparent)]
    File(#[from] LensFileError),
    /// The lens has no aperture stop.
    #[error("lens {lens:?} has no aperture stop")]
    NoStop {
        /// Lens name.
        lens: String,
    },
    /// Impossible or unusable geometry (named surface and reason).
    #[error("lens {lens:?}, surface {label:?}: {reason}")]
    Geometry {
        /// Lens name.
        lens: String,
        /// Surface label.
        label: String,
        /// What is wrong.
        reason: String,
    },
    /// A first-order quantity is undefined (e.g. afocal system, pupil at infinity).
    #[error("lens {lens:?}: {reason}")]
    FirstOrder {
        /// Lens name.
        lens: String,
        /// What is undefined.
        reason: String,
    },
    /// Focus or zoom request that cannot be met.
    #[error("lens {lens:?}: {reason}")]
    Focus {
        /// Lens name.
        lens: String,
        /// Why.
        reason: String,
    },
    /// An argument is out of range (NaN, negative f-number, ...).
    #[error("invalid argument `{name}`: {reason}")]
    Argument {
        /// Argument name.
        name: String,
        /// Why.
        reason: String,
    },
}
