//! The study's files: the table as `tradeoff.csv` and the chart `tradeoff.png` (log wall time
//! against mean |S − S_reference|, one series per knob).
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::knob::Knob;
use super::result::TradeoffResult;
use crate::experiments::report::{self, fmt_sig, Table};
use crate::experiments::ExperimentError;

/// Files written by [`write_outputs`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TradeoffFiles {
    /// `tradeoff.csv`.
    pub csv_path: PathBuf,
    /// `tradeoff.png`.
    pub png_path: PathBuf,
}

/// The rows as a table (knob, variant, time_s, error_px, reference, ...).
pub fn table(r: &TradeoffResult) -> Result<Table, ExperimentError> {
    let mut t = Table::new(
        "tradeoff",
        &[
            "knob",
            "variant",
            "time_s",
            "error_px",
            "reference",
            "max_error_px",
            "error_vs_eq6_px",
            "timed",
            "searches_at_range_edge",
            "error_vs_exact_px",
        ],
    );
    for row in &r.rows {
        t.push(vec![
            row.knob.name().to_string(),
            row.variant.clone(),
            fmt_sig(row.time_s, 4),
            fmt_sig(row.error_px, 3),
            row.reference.clone(),
            fmt_sig(row.max_error_px, 3),
            fmt_sig(row.error_vs_eq6_px, 3),
            row.timed.clone(),
            row.at_range_edge.to_string(),
            crate::experiments::report::fmt_opt(row.error_vs_exact_px, 3),
        ])?;
    }
    Ok(t)
}

const KNOB_COLOURS: [(u8, u8, u8); 7] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (23, 190, 207),
    (140, 86, 75),
];

/// Writes `dir/tradeoff.csv` and `dir/tradeoff.png` (log time on x, mean |ΔS| on y, one series per
/// knob, points joined in order of time).
pub fn write_outputs(r: &TradeoffResult, dir: &Path) -> Result<TradeoffFiles, ExperimentError> {
    use plotters::prelude::*;
    report::ensure_dir(dir)?;
    let csv_path = dir.join("tradeoff.csv");
    table(r)?.write_csv(&csv_path)?;
    let png_path = dir.join("tradeoff.png");
    let mut canvas = crate::plot::Canvas::new((900, 560));
    let perr = |e: &dyn std::fmt::Display| ExperimentError::Plot {
        path: png_path.clone(),
        reason: e.to_string(),
    };
    let knobs: Vec<Knob> = Knob::ALL
        .into_iter()
        .filter(|k| r.rows.iter().any(|x| x.knob == *k))
        .collect();
    let times: Vec<f64> = r
        .rows
        .iter()
        .map(|x| x.time_s)
        .filter(|t| *t > 0.0)
        .collect();
    let t_lo = times.iter().copied().fold(f64::INFINITY, f64::min);
    let t_hi = times.iter().copied().fold(0.0, f64::max);
    let (x0, x1) = if t_lo.is_finite() && t_hi > 0.0 {
        (t_lo / 3.0, t_hi * 3.0)
    } else {
        (1e-6, 1.0)
    };
    let y1 = r.rows.iter().map(|x| x.error_px).fold(0.0, f64::max) * 1.15 + 1e-4;
    {
        let root = canvas.backend().into_drawing_area();
        root.fill(&WHITE).map_err(|e| perr(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Speed against accuracy: {} ({} distances)",
                    r.setup,
                    r.distances_mm.len()
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(62)
            .build_cartesian_2d((x0..x1).log_scale(), 0.0..y1)
            .map_err(|e| perr(&e))?;
        chart
            .configure_mesh()
            .x_desc("wall time of the timed stage (s, log)")
            .y_desc("mean |S − S_reference| (px)")
            .x_label_formatter(&|v| fmt_sig(*v, 2))
            .y_label_formatter(&|v| fmt_sig(*v, 2))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(238, 238, 238))
            .draw()
            .map_err(|e| perr(&e))?;
        for (k, knob) in knobs.iter().enumerate() {
            let (cr, cg, cb) = KNOB_COLOURS[k % KNOB_COLOURS.len()];
            let color = RGBColor(cr, cg, cb);
            let mut pts: Vec<(f64, f64)> = r
                .rows
                .iter()
                .filter(|x| x.knob == *knob && x.time_s > 0.0)
                .map(|x| (x.time_s, x.error_px))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(|e| perr(&e))?
                .label(knob.name())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
                .map_err(|e| perr(&e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| perr(&e))?;
        root.present().map_err(|e| perr(&e))?;
    }
    report::write_png(&png_path, &canvas)?;
    Ok(TradeoffFiles { csv_path, png_path })
}
