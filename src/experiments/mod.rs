//! The paper's experiments and the report harness. Each experiment is a library function that
//! writes CSV, PNG and a Markdown summary into an output directory and returns a report struct.
//!
//! - [`fig5`]: the error-model curves of the paper's Fig. 5 (Eqs. 12, 14, 16).
//! - [`exp5`]: Experiment V, Table 2 (Pertuz et al., Eq. 32, fitted).
//! - [`report`]: shared CSV/Markdown table and file helpers.

pub mod error;
pub mod exp5;
pub mod fig5;
pub mod report;

pub use error::ExperimentError;
