//! The TOML lens format of `lenses/` (documented in `lenses/README.md`): parser with errors naming
//! file, surface label and field, and a writer that keeps provenance as fields and comments.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::aperture::{size_apertures, ApertureSpec};
use super::error::LensFileError;
use super::lens::{FocusMechanism, Lens, Medium, Surface, SurfaceKind, VariableGap};
use super::profile::Profile;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLens {
    name: Option<String>,
    source: Option<String>,
    #[serde(default)]
    notes: Vec<String>,
    index_line: Option<String>,
    f_number: Option<f64>,
    #[serde(default)]
    design_focal_length_mm: Vec<f64>,
    focus_mechanism: Option<String>,
    #[serde(default)]
    focus_description: String,
    closest_focus_m: Option<f64>,
    #[serde(default)]
    zoom_positions_mm: Vec<f64>,
    #[serde(default)]
    focus_positions: Vec<f64>,
    apertures: Option<RawApertures>,
    #[serde(default)]
    surface: Vec<RawSurface>,
    #[serde(default)]
    variable: Vec<RawVariable>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSurface {
    label: Option<String>,
    radius_mm: Option<f64>,
    flat: Option<bool>,
    thickness_mm: Option<f64>,
    n: Option<f64>,
    abbe: Option<f64>,
    kind: Option<String>,
    semi_diameter_mm: Option<f64>,
    asphere: Option<BTreeMap<String, f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawApertures {
    field_image_height_mm: Option<f64>,
    margin: Option<f64>,
    vignetting: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariable {
    after: Option<String>,
    values_mm: Option<Vec<Vec<f64>>>,
}

/// Reads and parses a lens file; surfaces without `semi_diameter_mm` are sized at the nominal
/// f-number ([`ApertureSpec::nominal`]).
pub fn load_lens(path: &Path) -> Result<Lens, LensFileError> {
    let text =
        crate::limits::read_text_capped(path, &crate::limits::current()).map_err(|source| {
            LensFileError::Io {
                file: path.to_path_buf(),
                source,
            }
        })?;
    parse_lens_toml(&text, path)
}

fn field(file: &Path, label: &str, field: &str, reason: impl Into<String>) -> LensFileError {
    LensFileError::Field {
        file: file.to_path_buf(),
        label: label.to_string(),
        field: field.to_string(),
        reason: reason.into(),
    }
}

/// Parses lens TOML text; `file` is used in error messages only.
pub fn parse_lens_toml(text: &str, file: &Path) -> Result<Lens, LensFileError> {
    let raw: RawLens = toml::from_str(text).map_err(|e| LensFileError::Syntax {
        file: file.to_path_buf(),
        message: e.to_string(),
    })?;
    let name = raw
        .name
        .ok_or_else(|| field(file, "lens", "name", "missing"))?;
    let f_number = raw
        .f_number
        .ok_or_else(|| field(file, "lens", "f_number", "missing"))?;
    if !(f_number.is_finite() && f_number > 0.0) {
        return Err(field(
            file,
            "lens",
            "f_number",
            format!("must be > 0, got {f_number}"),
        ));
    }
    if raw.surface.is_empty() {
        return Err(field(file, "lens", "surface", "no [[surface]] entries"));
    }
    let mut surfaces = Vec::with_capacity(raw.surface.len());
    let mut fixed = Vec::with_capacity(raw.surface.len());
    let mut prev_n = 1.0;
    for (i, rs) in raw.surface.into_iter().enumerate() {
        let label = rs.label.clone().ok_or_else(|| {
            field(
                file,
                &format!("#{} (unlabelled)", i + 1),
                "label",
                "missing",
            )
        })?;
        let f = |fld: &str, why: String| field(file, &label, fld, why);
        let kind = match rs.kind.as_deref().unwrap_or("refracting") {
            "refracting" => SurfaceKind::Refracting,
            "stop" => SurfaceKind::Stop,
            other => {
                return Err(f(
                    "kind",
                    format!("must be \"refracting\" or \"stop\", got {other:?}"),
                ))
            }
        };
        let thickness_mm = rs
            .thickness_mm
            .ok_or_else(|| f("thickness_mm", "missing".into()))?;
        if !thickness_mm.is_finite() || thickness_mm < 0.0 {
            return Err(f(
                "thickness_mm",
                format!("negative or non-finite thickness {thickness_mm} is not allowed (sequential lenses only)"),
            ));
        }
        let n = rs.n.ok_or_else(|| f("n", "missing".into()))?;
        if !(n.is_finite() && n >= 1.0) {
            return Err(f("n", format!("index must be ≥ 1, got {n}")));
        }
        if let Some(a) = rs.abbe {
            if !(a.is_finite() && a > 0.0) {
                return Err(f("abbe", format!("must be > 0, got {a}")));
            }
        }
        let flat = rs.flat.unwrap_or(false);
        let profile = match (rs.radius_mm, flat) {
            (Some(_), true) => {
                return Err(f("radius_mm", "given together with flat = true".into()))
            }
            (None, false) => {
                return Err(f(
                    "radius_mm",
                    "missing (give radius_mm, or flat = true for a plane)".into(),
                ))
            }
            (Some(r), false) if !(r.is_finite() && r != 0.0) => {
                return Err(f(
                    "radius_mm",
                    format!("must be finite and non-zero (use flat = true), got {r}"),
                ))
            }
            (None, true) => {
                if rs.asphere.is_some() {
                    return Err(f(
                        "asphere",
                        "asphere on a flat surface (no base radius)".into(),
                    ));
                }
                Profile::Plane
            }
            (Some(r), false) => match &rs.asphere {
                None => Profile::sphere(r),
                Some(map) => {
                    let mut coefficients = [0.0; 9];
                    let mut conic = 0.0;
                    for (key, &v) in map {
                        if !v.is_finite() {
                            return Err(f(&format!("asphere.{key}"), format!("not finite: {v}")));
                        }
                        if key == "conic" {
                            conic = v;
                            continue;
                        }
                        let j: Option<usize> = key.strip_prefix('A').and_then(|d| d.parse().ok());
                        match j {
                            Some(j) if (4..=20).contains(&j) && j % 2 == 0 => {
                                coefficients[(j - 4) / 2] = v
                            }
                            _ => {
                                return Err(f(
                                    &format!("asphere.{key}"),
                                    "unknown key (expected conic, A4, A6, …, A20)".into(),
                                ))
                            }
                        }
                    }
                    Profile::EvenAsphere {
                        radius_mm: r,
                        conic,
                        coefficients,
                    }
                }
            },
        };
        if kind == SurfaceKind::Stop {
            if !matches!(profile, Profile::Plane) {
                return Err(f("radius_mm", "the stop must be flat (flat = true)".into()));
            }
            if n != prev_n {
                return Err(f(
                    "n",
                    format!("the stop must not change the index ({prev_n} before, {n} after)"),
                ));
            }
        }
        if let Some(sd) = rs.semi_diameter_mm {
            if !(sd.is_finite() && sd > 0.0) {
                return Err(f("semi_diameter_mm", format!("must be > 0, got {sd}")));
            }
        }
        fixed.push(rs.semi_diameter_mm.is_some());
        surfaces.push(Surface {
            label,
            profile,
            thickness_mm,
            medium: Medium { n, abbe: rs.abbe },
            // Placeholder for unsized surfaces, overwritten by `size_apertures` below.
            semi_diameter_mm: rs.semi_diameter_mm.unwrap_or(1.0),
            kind,
        });
        prev_n = n;
    }
    let stops: Vec<&Surface> = surfaces
        .iter()
        .filter(|s| s.kind == SurfaceKind::Stop)
        .collect();
    if stops.is_empty() {
        return Err(field(
            file,
            "lens",
            "kind",
            "stop missing: no surface has kind = \"stop\"",
        ));
    }
    if stops.len() > 1 {
        return Err(field(
            file,
            &stops[1].label,
            "kind",
            "a second stop (only one aperture stop allowed)",
        ));
    }
    // variable gaps
    let zoom_rows = raw.zoom_positions_mm.len().max(1);
    if raw
        .zoom_positions_mm
        .windows(2)
        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(field(
            file,
            "lens",
            "zoom_positions_mm",
            "must be strictly ascending",
        ));
    }
    let mut focus_positions = raw.focus_positions;
    if focus_positions
        .windows(2)
        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(field(
            file,
            "lens",
            "focus_positions",
            "must be strictly ascending",
        ));
    }
    let mut variable_gaps = Vec::new();
    for v in raw.variable {
        let after = v
            .after
            .ok_or_else(|| field(file, "variable", "after", "missing"))?;
        let gap_index = surfaces
            .iter()
            .position(|s| s.label == after)
            .ok_or_else(|| field(file, &after, "after", "no surface with this label"))?;
        let values = v
            .values_mm
            .ok_or_else(|| field(file, &after, "values_mm", "missing"))?;
        if values.len() != zoom_rows {
            return Err(field(
                file,
                &after,
                "values_mm",
                format!(
                    "{} zoom rows, expected {zoom_rows} (one per zoom position)",
                    values.len()
                ),
            ));
        }
        for row in &values {
            if focus_positions.is_empty() && row.len() == 1 {
                continue;
            }
            if row.len() != focus_positions.len() {
                return Err(field(
                    file,
                    &after,
                    "values_mm",
                    format!(
                        "{} focus states, expected {} (focus_positions)",
                        row.len(),
                        focus_positions.len()
                    ),
                ));
            }
            if let Some(bad) = row.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return Err(field(
                    file,
                    &after,
                    "values_mm",
                    format!("negative or non-finite thickness {bad}"),
                ));
            }
        }
        variable_gaps.push(VariableGap {
            gap_index,
            values_mm: values,
        });
    }
    if focus_positions.is_empty() {
        focus_positions.push(0.0);
    }
    let n_s = surfaces.len();
    let focus_gaps: Vec<usize> = variable_gaps
        .iter()
        .filter(|g| {
            g.values_mm
                .iter()
                .any(|row| row.iter().any(|&x| x != row[0]))
        })
        .map(|g| g.gap_index)
        .collect();
    let focus_mechanism = match raw.focus_mechanism.as_deref() {
        Some("unit") => {
            if focus_gaps.iter().any(|&g| g != n_s - 1) {
                return Err(field(
                    file,
                    "lens",
                    "focus_mechanism",
                    "\"unit\" but gaps other than the last change with focus",
                ));
            }
            FocusMechanism::Unit
        }
        Some("groups") | None => FocusMechanism::Groups { gaps: focus_gaps },
        Some(other) => {
            return Err(field(
                file,
                "lens",
                "focus_mechanism",
                format!("must be \"unit\" or \"groups\", got {other:?}"),
            ))
        }
    };
    let mut lens = Lens {
        name,
        source: raw.source.unwrap_or_default(),
        notes: raw.notes,
        index_line: raw.index_line.unwrap_or_else(|| "d".into()),
        surfaces,
        variable_gaps,
        zoom_positions_mm: raw.zoom_positions_mm,
        focus_positions,
        closest_focus_m: raw.closest_focus_m,
        focus_mechanism,
        focus_description: raw.focus_description,
        f_number,
        design_focal_length_mm: raw.design_focal_length_mm,
        aperture_sizing: None,
    };
    if let Err(e) = lens.state(0.0, None) {
        return Err(field(file, "lens", "surface", e.to_string()));
    }
    if fixed.iter().any(|f| !f) {
        let mut spec = ApertureSpec::nominal(&lens);
        if let Some(a) = &raw.apertures {
            spec.field_image_height_mm = a
                .field_image_height_mm
                .unwrap_or(spec.field_image_height_mm);
            spec.margin = a.margin.unwrap_or(spec.margin);
            spec.vignetting = a.vignetting.unwrap_or(spec.vignetting);
        }
        lens.aperture_sizing = Some(spec);
        size_apertures(&mut lens, spec, &fixed).map_err(|e| {
            field(
                file,
                "lens",
                "semi_diameter_mm",
                format!("aperture sizing failed: {e}"),
            )
        })?;
    }
    Ok(lens)
}

fn fmt_f(x: f64) -> String {
    // shortest round-trip representation, always with a decimal point or exponent
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Writes a lens as TOML (the `lenses/` format). `with_semi_diameters` writes the sized clear
/// apertures; without them the reader re-sizes at the nominal f-number.
pub fn to_toml_string(
    lens: &Lens,
    header_comments: &[String],
    with_semi_diameters: bool,
) -> String {
    let mut o = String::new();
    for c in header_comments {
        o += &format!("# {c}\n");
    }
    o += "# Conventions: lens frame at the first vertex, +z toward the image; radius > 0 when the centre of\n";
    o += "# curvature is at +z; thickness_mm to the next vertex (last: to the image plane); n, abbe of the\n";
    o += "# medium after the surface. Format: lenses/README.md.\n\n";
    o += &format!("name = {}\n", toml_str(&lens.name));
    o += &format!("source = {}\n", toml_str(&lens.source));
    o += &format!("index_line = {}\n", toml_str(&lens.index_line));
    o += &format!("f_number = {}\n", fmt_f(lens.f_number));
    let dfl: Vec<String> = lens
        .design_focal_length_mm
        .iter()
        .map(|&x| fmt_f(x))
        .collect();
    o += &format!("design_focal_length_mm = [{}]\n", dfl.join(", "));
    let mech = match lens.focus_mechanism {
        FocusMechanism::Unit => "unit",
        FocusMechanism::Groups { .. } => "groups",
    };
    o += &format!("focus_mechanism = \"{mech}\"\n");
    o += &format!(
        "focus_description = {}\n",
        toml_str(&lens.focus_description)
    );
    if let Some(c) = lens.closest_focus_m {
        o += &format!("closest_focus_m = {}\n", fmt_f(c));
    }
    if lens.is_zoom() {
        let z: Vec<String> = lens.zoom_positions_mm.iter().map(|&x| fmt_f(x)).collect();
        o += &format!("zoom_positions_mm = [{}]\n", z.join(", "));
    }
    let fp: Vec<String> = lens.focus_positions.iter().map(|&x| fmt_f(x)).collect();
    o += &format!("focus_positions = [{}]\n", fp.join(", "));
    if let Some(a) = &lens.aperture_sizing {
        o += &format!(
            "# Clear semi-diameters: sized at load from the nominal f-number (lenses/README.md, [apertures]).\napertures = {{ field_image_height_mm = {}, margin = {}, vignetting = {} }}\n",
            fmt_f(a.field_image_height_mm),
            fmt_f(a.margin),
            fmt_f(a.vignetting)
        );
    }
    o += "notes = [\n";
    for n in &lens.notes {
        o += &format!("  {},\n", toml_str(n));
    }
    o += "]\n";
    for s in &lens.surfaces {
        o += "\n[[surface]]\n";
        o += &format!("label = {}\n", toml_str(&s.label));
        if s.kind == SurfaceKind::Stop {
            o += "kind = \"stop\"\n";
        }
        match &s.profile {
            Profile::Plane => o += "flat = true\n",
            Profile::Sphere { radius_mm, .. } => {
                o += &format!("radius_mm = {}\n", fmt_f(*radius_mm))
            }
            Profile::EvenAsphere { radius_mm, .. } => {
                o += &format!("radius_mm = {}\n", fmt_f(*radius_mm))
            }
        }
        o += &format!("thickness_mm = {}\n", fmt_f(s.thickness_mm));
        o += &format!("n = {}\n", fmt_f(s.medium.n));
        if let Some(a) = s.medium.abbe {
            o += &format!("abbe = {}\n", fmt_f(a));
        }
        if with_semi_diameters {
            o += &format!("semi_diameter_mm = {}\n", fmt_f(s.semi_diameter_mm));
        }
        if let Profile::EvenAsphere {
            conic,
            coefficients,
            ..
        } = &s.profile
        {
            let mut parts = vec![format!("conic = {}", fmt_f(*conic))];
            for (k, &a) in coefficients.iter().enumerate() {
                if a != 0.0 {
                    parts.push(format!("A{} = {}", 4 + 2 * k, fmt_f(a)));
                }
            }
            o += &format!("asphere = {{ {} }}\n", parts.join(", "));
        }
    }
    for g in &lens.variable_gaps {
        o += "\n[[variable]]\n";
        o += &format!("after = {}\n", toml_str(&lens.surfaces[g.gap_index].label));
        let rows: Vec<String> = g
            .values_mm
            .iter()
            .map(|r| {
                format!(
                    "[{}]",
                    r.iter().map(|&x| fmt_f(x)).collect::<Vec<_>>().join(", ")
                )
            })
            .collect();
        o += &format!(
            "values_mm = [{}]  # [zoom position][focus state]\n",
            rows.join(", ")
        );
    }
    o
}

/// Path helper: `lenses/<stem>.toml` for an input file.
pub fn toml_path_for(input: &Path, out_dir: &Path) -> PathBuf {
    let stem = input.file_stem().unwrap_or_default().to_string_lossy();
    out_dir.join(format!("{stem}.toml"))
}

/// Loads `.toml` (our format) or `.json` (neutral prescription form, converted on the fly).
pub fn load_lens_any(path: &Path) -> Result<Lens, LensFileError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"))
    {
        super::import::import_json_file(path)
    } else {
        load_lens(path)
    }
}
