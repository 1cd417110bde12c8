//! The error type of the experiment harness.

use std::path::PathBuf;

use thiserror::Error;

use crate::model::ModelError;

/// Why an experiment or its report could not be produced.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Drawing a plot failed.
    #[error("{path}: plotting failed: {reason}")]
    Plot {
        /// The image being drawn.
        path: PathBuf,
        /// The plotting backend's message.
        reason: String,
    },
    /// A table was malformed (e.g. a row with the wrong number of cells).
    #[error("table '{table}': {reason}")]
    Table {
        /// The table's name.
        table: String,
        /// What is wrong.
        reason: String,
    },
    /// A model equation failed outside an expected pole.
    #[error(transparent)]
    Model(#[from] ModelError),
}
