//! Small shared helpers for experiment outputs: [`Table`] (CSV and Markdown from one definition),
//! number formatting, and whole-or-nothing file writes (a temporary file renamed into place, so an
//! interrupted run never leaves a half-written result that a restart would mistake for finished).

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use super::error::ExperimentError;

/// A rectangular table of strings with a name and column headers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Name used in error messages (e.g. `"fig5"`).
    pub name: String,
    /// Column headers.
    pub headers: Vec<String>,
    /// Rows, each with `headers.len()` cells.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with these headers.
    pub fn new(name: &str, headers: &[&str]) -> Self {
        Self {
            name: name.to_string(),
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; an error if its length differs from the header's.
    pub fn push(&mut self, row: Vec<String>) -> Result<(), ExperimentError> {
        if row.len() != self.headers.len() {
            return Err(ExperimentError::Table {
                table: self.name.clone(),
                reason: format!(
                    "row {} has {} cells, the header has {}",
                    self.rows.len(),
                    row.len(),
                    self.headers.len()
                ),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// RFC 4180 CSV (cells with commas, quotes or newlines are quoted), `\n` line ends.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        for row in std::iter::once(&self.headers).chain(&self.rows) {
            let cells: Vec<String> = row.iter().map(|c| csv_cell(c)).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// A GitHub-flavoured Markdown table (`|` in cells escaped).
    pub fn to_markdown(&self) -> String {
        let esc = |c: &String| c.replace('|', "\\|");
        let mut s = String::new();
        let _ = writeln!(
            s,
            "| {} |",
            self.headers.iter().map(esc).collect::<Vec<_>>().join(" | ")
        );
        let _ = writeln!(s, "|{}|", vec!["---"; self.headers.len()].join("|"));
        for row in &self.rows {
            let _ = writeln!(
                s,
                "| {} |",
                row.iter().map(esc).collect::<Vec<_>>().join(" | ")
            );
        }
        s
    }

    /// Writes [`Table::to_csv`] to `path` whole or not at all.
    pub fn write_csv(&self, path: &Path) -> Result<(), ExperimentError> {
        write_atomic(path, self.to_csv().as_bytes())
    }
}

fn csv_cell(c: &str) -> String {
    if c.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", c.replace('"', "\"\""))
    } else {
        c.to_string()
    }
}

/// `v` with `sig` significant digits (plain or exponent notation, whichever reads better);
/// non-finite values as `""` (an empty CSV cell / blank Markdown cell, e.g. at a pole).
pub fn fmt_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return String::new();
    }
    if v == 0.0 {
        return "0".into();
    }
    let sig = sig.max(1);
    let mag = v.abs().log10().floor() as i32;
    if (-4..=6).contains(&mag) {
        let decimals = (sig as i32 - 1 - mag).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.prec$e}", prec = sig - 1)
    }
}

/// Formats an optional value with [`fmt_sig`]; `None` (e.g. a pole) is an empty cell.
pub fn fmt_opt(v: Option<f64>, sig: usize) -> String {
    v.map_or_else(String::new, |v| fmt_sig(v, sig))
}

/// Creates `dir` and its parents.
pub fn ensure_dir(dir: &Path) -> Result<(), ExperimentError> {
    fs::create_dir_all(dir).map_err(|source| ExperimentError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Writes `bytes` to `path` through a temporary sibling file and a rename, so `path` is either the
/// complete new content or untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    let tmp = tmp_path(path);
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| ExperimentError::Io { path: p, source }
    };
    fs::write(&tmp, bytes).map_err(io(&tmp))?;
    fs::rename(&tmp, path).map_err(io(path))
}

/// The temporary name [`write_atomic`] uses for `path` (`.NAME.tmp` beside it); plotters can draw
/// to it before [`commit_tmp`] renames it.
pub fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{ext}"))
}

/// Renames [`tmp_path`]`(path)` to `path`.
pub fn commit_tmp(path: &Path) -> Result<(), ExperimentError> {
    let tmp = tmp_path(path);
    fs::rename(&tmp, path).map_err(|source| ExperimentError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// `path` relative to `base` when it lies under it (for Markdown links), else `path` itself.
pub fn rel_link(path: &Path, base: &Path) -> String {
    path.strip_prefix(base)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Splits a sampled curve into drawable segments: a `None` value (a pole) ends a segment, and a
/// value outside `[y_min, y_max]` is clamped to the edge and ends the segment, so a plot neither
/// joins across a pole nor draws outside its axes.
pub fn clipped_segments(
    points: impl IntoIterator<Item = (f64, Option<f64>)>,
    y_min: f64,
    y_max: f64,
) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut seg: Vec<(f64, f64)> = Vec::new();
    for (x, v) in points {
        match v {
            Some(v) if v.is_finite() && (y_min..=y_max).contains(&v) => seg.push((x, v)),
            Some(v) if v.is_finite() => {
                seg.push((x, v.clamp(y_min, y_max)));
                out.push(std::mem::take(&mut seg));
            }
            _ => out.push(std::mem::take(&mut seg)),
        }
    }
    out.push(seg);
    out.retain(|s| s.len() > 1);
    out
}
