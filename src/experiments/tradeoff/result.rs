//! The study's result: each knob's variants set against the knob's reference, one row each.
use serde::{Deserialize, Serialize};

use super::knob::{Knob, Setting};
use super::settings::TradeoffConfig;
use super::trace::TraceComparison;
use crate::experiments::setups::{invalid, HarnessError};
use crate::model::SpcParams;

/// One variant of one knob.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TradeoffRow {
    /// Knob (e.g. `spp`).
    pub knob: Knob,
    /// Variant as the table names it (e.g. `16`, `auto (bilinear)`).
    pub variant: String,
    /// The variant's setting.
    pub setting: Setting,
    /// Wall time of the timed stage over all distances (s).
    pub time_s: f64,
    /// Mean |S − S_reference| over the distances (px); 0 for the reference itself.
    pub error_px: f64,
    /// Largest |S − S_reference| (px).
    pub max_error_px: f64,
    /// Mean |S − S_Eq.6(o)| (px).
    pub error_vs_eq6_px: f64,
    /// Mean |S − S_exact(o)| (px): against the exact-ray truth of the thick camera
    /// ([`crate::camera::truth`]), the reference where the knob's question is optics; `None` in
    /// results cached before it existed.
    #[serde(default)]
    pub error_vs_exact_px: Option<f64>,
    /// What the error is measured against.
    pub reference: String,
    /// What `time_s` covers.
    pub timed: String,
    /// Measured S per distance (paper sign, px).
    pub shifts_px: Vec<f64>,
    /// Searches whose optimum lay at the edge of the searched range.
    pub at_range_edge: usize,
}

/// The whole study (cached as JSON by `reproduce`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TradeoffResult {
    /// Setup name.
    pub setup: String,
    /// The camera's model parameters (thick MLA).
    pub params: SpcParams,
    /// Settings.
    pub config: TradeoffConfig,
    /// Target distances (mm from H_scene).
    pub distances_mm: Vec<f64>,
    /// Eq. 6 shift per distance (px).
    pub eq6_shifts_px: Vec<f64>,
    /// Every variant of every knob.
    pub rows: Vec<TradeoffRow>,
    /// Mean of S_Eq.6(o; d + t(1 − 1/n)) − S_Eq.6(o; d): the thin array's predicted shift change.
    pub thin_predicted_shift_change_px: f64,
    /// Mean of S_thin − S_thick measured at the base spp.
    pub thin_measured_shift_change_px: f64,
    /// S_exact per distance (exact-ray truth, thick camera, the study's views; px).
    #[serde(default)]
    pub exact_shifts_px: Vec<f64>,
    /// Mean of S_exact(thin) − S_exact(thick): the thin array's shift change in the truth.
    #[serde(default)]
    pub thin_exact_shift_change_px: Option<f64>,
    /// f32 vs f64 on rays.
    pub trace: TraceComparison,
    /// Wall time of the whole study (s).
    pub wall_s: f64,
}

impl TradeoffResult {
    /// The row of `setting`, if the study measured it.
    pub fn row(&self, setting: Setting) -> Option<&TradeoffRow> {
        self.rows.iter().find(|x| x.setting == setting)
    }

    /// The rows of `knob`, in table order.
    pub fn rows_of(&self, knob: Knob) -> impl Iterator<Item = &TradeoffRow> {
        self.rows.iter().filter(move |x| x.knob == knob)
    }
}

/// A variant's measurement before it is compared with its knob's reference.
#[derive(Debug, Clone)]
pub(super) struct Variant {
    /// The setting measured.
    pub setting: Setting,
    /// The table's text for it.
    pub label: String,
    /// Wall time of the knob's timed stages (s).
    pub time_s: f64,
    /// S per distance (paper sign, px).
    pub shifts_px: Vec<f64>,
    /// Searches at the edge of the range.
    pub at_range_edge: usize,
}

/// The rows of `knob`: every variant against the knob's reference (which must be among them) and
/// against Eq. 6 (`eq6`, per distance).
pub(super) fn rows_against(
    knob: Knob,
    variants: Vec<Variant>,
    cfg: &TradeoffConfig,
    eq6: &[f64],
) -> Result<Vec<TradeoffRow>, HarnessError> {
    if let Some(v) = variants.iter().find(|v| v.setting.knob() != knob) {
        return Err(invalid(
            "tradeoff",
            format!(
                "{knob}: variant {} belongs to {}",
                v.label,
                v.setting.knob()
            ),
        ));
    }
    let reference = knob.reference(cfg);
    let ref_s = variants
        .iter()
        .find(|v| v.setting == reference)
        .ok_or_else(|| {
            invalid(
                "tradeoff",
                format!(
                    "{knob}: the reference {} was not measured",
                    reference.name()
                ),
            )
        })?
        .shifts_px
        .clone();
    let (reference_name, timed) = (knob.reference_name(cfg), knob.timed_label());
    Ok(variants
        .into_iter()
        .map(|v| {
            let (error_px, max_error_px) = mean_abs_diff(&v.shifts_px, &ref_s);
            TradeoffRow {
                knob,
                variant: v.label,
                setting: v.setting,
                time_s: v.time_s,
                error_px,
                max_error_px,
                error_vs_eq6_px: mean_abs_diff(&v.shifts_px, eq6).0,
                error_vs_exact_px: None,
                reference: reference_name.clone(),
                timed: timed.clone(),
                shifts_px: v.shifts_px,
                at_range_edge: v.at_range_edge,
            }
        })
        .collect())
}

/// Mean and largest |a − b| over the pairs.
pub(super) fn mean_abs_diff(a: &[f64], b: &[f64]) -> (f64, f64) {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| (x - y).abs()).collect();
    let n = d.len().max(1) as f64;
    (
        d.iter().sum::<f64>() / n,
        d.iter().copied().fold(0.0, f64::max),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::batch::Precision;

    fn v(setting: Setting, shifts_px: Vec<f64>) -> Variant {
        Variant {
            setting,
            label: setting.label(),
            time_s: 1.0,
            shifts_px,
            at_range_edge: 0,
        }
    }

    #[test]
    fn errors_are_against_the_knobs_reference_and_eq6() {
        let cfg = TradeoffConfig::quick();
        let eq6 = [0.0, 0.0, 0.0];
        let rows = rows_against(
            Knob::TracePrecision,
            vec![
                v(Setting::TracePrecision(Precision::F32), vec![0.1, 0.2, 0.3]),
                v(
                    Setting::TracePrecision(Precision::F64),
                    vec![0.1, 0.25, 0.2],
                ),
            ],
            &cfg,
            &eq6,
        )
        .unwrap();
        // |Δ| = 0, 0.05, 0.1 by hand: mean 0.05, max 0.1; against Eq. 6 = 0: mean 0.2.
        assert!((rows[0].error_px - 0.05).abs() < 1e-15);
        assert!((rows[0].max_error_px - 0.1).abs() < 1e-15);
        assert!((rows[0].error_vs_eq6_px - 0.2).abs() < 1e-15);
        assert_eq!((rows[1].error_px, rows[1].max_error_px), (0.0, 0.0));
        assert_eq!(rows[0].reference, "f64 (4 spp)");
        assert_eq!(rows[0].timed, "star renders");
        // A knob without its reference, or with another knob's variant, is refused.
        let only_f32 = vec![v(Setting::TracePrecision(Precision::F32), vec![0.0; 3])];
        assert!(rows_against(Knob::TracePrecision, only_f32, &cfg, &eq6).is_err());
        let foreign = vec![
            v(Setting::Spp(4), vec![0.0; 3]),
            v(Setting::TracePrecision(Precision::F64), vec![0.0; 3]),
        ];
        assert!(rows_against(Knob::TracePrecision, foreign, &cfg, &eq6).is_err());
    }
}
