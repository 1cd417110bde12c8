//! The paper's published summary figures (Sec. 5.3), to print beside ours. Values are as printed,
//! in the printed units (variances of percentages are in the paper's "%" unit).

use serde::Serialize;

/// One published number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperFigure {
    /// Stable identifier (used to pair the figure with ours).
    pub key: &'static str,
    /// Experiment label, e.g. `"II"`.
    pub experiment: &'static str,
    /// What is measured.
    pub quantity: &'static str,
    /// The printed value.
    pub value: f64,
    /// The printed unit (`"px"`, `"%"`, `""`, `"mm"`).
    pub unit: &'static str,
}

/// Mean |S_measured − S(o)| over all ten setups (Exp. II), px.
pub const EXP2_MEAN_ABS_SHIFT_DIFF_PX: f64 = 0.008;
/// Variance of |S_measured − S(o)| over all setups (Exp. II), as printed ("px").
pub const EXP2_VAR_ABS_SHIFT_DIFF: f64 = 0.0026;
/// Mean |o_measured − o(S)|/o(S), finite-focus setups (Exp. II), %.
pub const EXP2_FINITE_MEAN_REL_DIST_DIFF_PERCENT: f64 = 0.13;
/// Its variance, as printed (%).
pub const EXP2_FINITE_VAR_REL_DIST_DIFF_PERCENT: f64 = 2e-5;
/// Mean relative distance difference, infinite-focus setups (Exp. II), %.
pub const EXP2_INFINITE_MEAN_REL_DIST_DIFF_PERCENT: f64 = 0.72;
/// Its variance, as printed (%).
pub const EXP2_INFINITE_VAR_REL_DIST_DIFF_PERCENT: f64 = 0.01;
/// Mean |ERR_õ measured − Eq. 13| (Exp. III).
pub const EXP3_MEAN_ABS_ERR_DIFF: f64 = 0.003;
/// Its variance (Exp. III).
pub const EXP3_VAR_ABS_ERR_DIFF: f64 = 1e-5;
/// Mean |ERR_S̃ measured − Eq. 15| (Exp. IV).
pub const EXP4_MEAN_ABS_ERR_DIFF: f64 = 0.004;
/// Its variance (Exp. IV).
pub const EXP4_VAR_ABS_ERR_DIFF: f64 = 2.47e-5;
/// Largest |RMSE(Eq. 32 direct) − RMSE(fitted)| over the setups (Exp. V, Table 2), mm.
pub const EXP5_MAX_RMSE_GAP_MM: f64 = 1.75;

/// All published summary figures, in report order.
pub const PUBLISHED: &[PaperFigure] = &[
    PaperFigure {
        key: "exp2_shift_mean",
        experiment: "II",
        quantity: "mean |S_meas − S(o)|, all setups",
        value: EXP2_MEAN_ABS_SHIFT_DIFF_PX,
        unit: "px",
    },
    PaperFigure {
        key: "exp2_shift_var",
        experiment: "II",
        quantity: "variance of |S_meas − S(o)|, all setups",
        value: EXP2_VAR_ABS_SHIFT_DIFF,
        unit: "px",
    },
    PaperFigure {
        key: "exp2_worst_shift_mean",
        experiment: "II",
        quantity: "worst setup (Olympus, finite): mean |S_meas − S(o)|",
        value: 0.04,
        unit: "px",
    },
    PaperFigure {
        key: "exp2_finite_dist_mean",
        experiment: "II",
        quantity: "mean |o_meas − o(S)|/o(S), finite focus",
        value: EXP2_FINITE_MEAN_REL_DIST_DIFF_PERCENT,
        unit: "%",
    },
    PaperFigure {
        key: "exp2_finite_dist_var",
        experiment: "II",
        quantity: "variance of it, finite focus",
        value: EXP2_FINITE_VAR_REL_DIST_DIFF_PERCENT,
        unit: "%",
    },
    PaperFigure {
        key: "exp2_inf_dist_mean",
        experiment: "II",
        quantity: "mean |o_meas − o(S)|/o(S), infinite focus",
        value: EXP2_INFINITE_MEAN_REL_DIST_DIFF_PERCENT,
        unit: "%",
    },
    PaperFigure {
        key: "exp2_inf_dist_var",
        experiment: "II",
        quantity: "variance of it, infinite focus",
        value: EXP2_INFINITE_VAR_REL_DIST_DIFF_PERCENT,
        unit: "%",
    },
    PaperFigure {
        key: "exp2_worst_dist_mean",
        experiment: "II",
        quantity: "worst setup (Zeiss ∞): mean relative distance difference",
        value: 0.9,
        unit: "%",
    },
    PaperFigure {
        key: "exp3_mean",
        experiment: "III",
        quantity: "mean |ERR_õ meas − Eq. 13|",
        value: EXP3_MEAN_ABS_ERR_DIFF,
        unit: "",
    },
    PaperFigure {
        key: "exp3_var",
        experiment: "III",
        quantity: "variance of it",
        value: EXP3_VAR_ABS_ERR_DIFF,
        unit: "",
    },
    PaperFigure {
        key: "exp4_mean",
        experiment: "IV",
        quantity: "mean |ERR_S̃ meas − Eq. 15|",
        value: EXP4_MEAN_ABS_ERR_DIFF,
        unit: "",
    },
    PaperFigure {
        key: "exp4_var",
        experiment: "IV",
        quantity: "variance of it",
        value: EXP4_VAR_ABS_ERR_DIFF,
        unit: "",
    },
    PaperFigure {
        key: "exp5_max_rmse_gap",
        experiment: "V",
        quantity: "max |RMSE(Eq. 32) − RMSE(fitted)|",
        value: EXP5_MAX_RMSE_GAP_MM,
        unit: "mm",
    },
];
