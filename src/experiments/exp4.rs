//! Experiment IV (paper Sec. 5.2/5.3, Fig. 15): ERR_S̃ measured against Eq. 15. For each known
//! distance o the images are refocused with the X = 0 shift S̃(o) (Eq. 9); the distance whose
//! image is sharpest is the measured o(S̃), and (o(S̃) − o)/o is compared with Eq. 15.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::ExperimentError;
use super::exp2::model_value;
use super::exp3::{row_from_points, write_err_report, ErrExperiment, ErrPoint, ErrReport, ErrRow};
use crate::model::{errors, SpcParams};

/// One Experiment IV measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TildeMeasurement {
    /// Ground-truth distance o (mm).
    pub o_true_mm: f64,
    /// The distance found sharpest when refocusing with S̃(o) (mm).
    pub o_measured_mm: f64,
}

/// One setup's data for Experiment IV.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exp4Setup {
    /// Setup name.
    pub name: String,
    /// The camera.
    pub camera: SpcParams,
    /// Measurements.
    pub measurements: Vec<TildeMeasurement>,
}

/// Computes one setup's Experiment IV row.
pub fn evaluate(setup: &Exp4Setup) -> Result<ErrRow, ExperimentError> {
    let cam = &setup.camera;
    let mut points = Vec::new();
    for (i, m) in setup.measurements.iter().enumerate() {
        if !m.o_true_mm.is_finite() || !m.o_measured_mm.is_finite() {
            return Err(ExperimentError::Table {
                table: format!("{}: exp4 measurements", setup.name),
                reason: format!(
                    "point {i} is not finite (o = {}, measured {})",
                    m.o_true_mm, m.o_measured_mm
                ),
            });
        }
        points.push(ErrPoint {
            o_mm: m.o_true_mm,
            measured: Some((m.o_measured_mm - m.o_true_mm) / m.o_true_mm),
            model: model_value(errors::err_s_tilde(cam, m.o_true_mm))?,
        });
    }
    Ok(row_from_points(&setup.name, cam, points))
}

/// Evaluates all setups and writes `exp4.csv`, `exp4_points.csv`, `exp4.md`, `exp4.png`.
pub fn run(out_dir: &Path, setups: &[Exp4Setup]) -> Result<ErrReport, ExperimentError> {
    let rows = setups.iter().map(evaluate).collect::<Result<Vec<_>, _>>()?;
    let cams: Vec<SpcParams> = setups.iter().map(|s| s.camera).collect();
    write_err_report(
        out_dir,
        &ErrExperiment {
            id: "exp4",
            title: "Experiment IV: ERR_S~, X = 0 shift with the correct distance model (Eq. 15)",
            model_label: "Eq. 15",
            paper_note: "Paper: mean 0.004, variance 2.47·10⁻⁵.",
            model: errors::err_s_tilde,
        },
        rows,
        &cams,
    )
}
