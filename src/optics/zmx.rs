//! Zemax OpticStudio `.zmx` sequential files: import and export.
//!
//! Supported keys: `NAME`, `UNIT` (MM, CM, METER, IN), `ENPD` (entrance pupil diameter), `FNUM`
//! (image-space F/# at infinity), `NOTE` (ignored), and `SURF n` blocks with `TYPE STANDARD` or
//! `TYPE EVENASPH`, `CURV` (1/length), `DISZ` (thickness, `INFINITY` for the object), `STOP`,
//! `CONI`, `PARM 1..8` (EVENASPH: PARM k is the coefficient of r^(2k), so PARM 1 = r², PARM 2 = our
//! A4, …, PARM 8 = A16), `GLAS ___BLANK 1 0 n abbe …` (model glass; no `GLAS` = air), `DIAM`
//! (clear **semi**-diameter, as Zemax stores it), `COMM` (label). Other keys are ignored; catalogue
//! glasses, mirrors and other surface types are errors naming the surface. Files may be UTF-8 or
//! UTF-16 (Zemax's default) with a byte-order mark.
//!
//! Mapping: SURF 0 is the object, the last SURF the image plane; SURF 1 … N−1 become our surfaces
//! with the same sign conventions (Zemax: +z toward the image, positive radius with the centre at
//! +z, `DISZ` = thickness after the surface). A Zemax stop that is flat and in air-like continuity
//! (same index on both sides) becomes our stop; a curved or glass stop is split into a zero-thickness
//! stop plane followed by the refracting surface. Aperture: `ENPD` sets the stop for that entrance
//! pupil; else `FNUM`; else the stop's `DIAM`. Missing `DIAM`s are sized at the resulting f-number
//! ([`size_apertures`]).
//!
//! Export writes the design state (infinity focus, first zoom position): a `.zmx` file has no focus
//! or zoom tables without multi-configuration data, which this module does not write.
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::aperture::{check_sag_limits, set_f_number, size_apertures, ApertureSpec};
use super::lens::{FocusMechanism, Lens, Medium, Surface, SurfaceKind};
use super::paraxial::{Conjugate, FirstOrder};
use super::profile::Profile;

/// Errors reading or writing `.zmx` files.
#[derive(Debug, thiserror::Error)]
pub enum ZmxError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// File path.
        file: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// A line could not be parsed or a value is invalid.
    #[error("{file}:{line}: {reason}")]
    Parse {
        /// File path.
        file: PathBuf,
        /// 1-based line number (0 when not tied to a line).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A feature outside the supported subset.
    #[error("{file}: SURF {surface}: {reason}")]
    Unsupported {
        /// File path.
        file: PathBuf,
        /// Zemax surface number.
        surface: usize,
        /// What is not supported.
        reason: String,
    },
    /// The lens cannot be written as `.zmx` (e.g. A18/A20 terms) or the read lens is unusable.
    #[error("lens {lens:?}: {reason}")]
    Lens {
        /// Lens name.
        lens: String,
        /// Why.
        reason: String,
    },
}

#[derive(Debug, Default, Clone)]
struct RawSurf {
    number: usize,
    line: usize,
    kind: String,
    curv: f64,
    disz: Option<f64>,
    stop: bool,
    conic: f64,
    parm: [f64; 9],
    glass: Option<(f64, Option<f64>)>,
    diam: Option<f64>,
    comment: Option<String>,
}

/// Decodes UTF-8 or BOM-marked UTF-16 (LE/BE) bytes.
fn decode(bytes: &[u8], file: &Path) -> Result<String, ZmxError> {
    let utf16 = |le: bool| -> Result<String, ZmxError> {
        let units: Vec<u16> = bytes[2..]
            .chunks_exact(2)
            .map(|c| {
                if le {
                    u16::from_le_bytes([c[0], c[1]])
                } else {
                    u16::from_be_bytes([c[0], c[1]])
                }
            })
            .collect();
        String::from_utf16(&units).map_err(|e| ZmxError::Parse {
            file: file.to_path_buf(),
            line: 0,
            reason: format!("invalid UTF-16: {e}"),
        })
    };
    match bytes {
        [0xFF, 0xFE, ..] => utf16(true),
        [0xFE, 0xFF, ..] => utf16(false),
        _ => {
            let b = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(bytes);
            String::from_utf8(b.to_vec()).map_err(|e| ZmxError::Parse {
                file: file.to_path_buf(),
                line: 0,
                reason: format!("neither UTF-8 nor BOM-marked UTF-16: {e}"),
            })
        }
    }
}

/// Reads and imports a `.zmx` file.
pub fn load_zmx(path: &Path) -> Result<Lens, ZmxError> {
    let bytes = std::fs::read(path).map_err(|source| ZmxError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    parse_zmx_bytes(&bytes, path)
}

/// Imports `.zmx` bytes (UTF-8 or UTF-16 with BOM); `file` for messages.
pub fn parse_zmx_bytes(bytes: &[u8], file: &Path) -> Result<Lens, ZmxError> {
    parse_zmx_str(&decode(bytes, file)?, file)
}

/// Imports `.zmx` text; `file` for messages.
pub fn parse_zmx_str(text: &str, file: &Path) -> Result<Lens, ZmxError> {
    let perr = |line: usize, reason: String| ZmxError::Parse {
        file: file.to_path_buf(),
        line,
        reason,
    };
    let mut name = String::new();
    let mut unit = 1.0;
    let mut enpd: Option<f64> = None;
    let mut fnum: Option<f64> = None;
    let mut surfs: Vec<RawSurf> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let mut tok = raw.split_whitespace();
        let Some(key) = tok.next() else { continue };
        let args: Vec<&str> = tok.collect();
        let num = |k: usize| -> Result<f64, ZmxError> {
            let s = args
                .get(k)
                .ok_or_else(|| perr(ln, format!("{key}: value {} missing", k + 1)))?;
            if s.eq_ignore_ascii_case("INFINITY") {
                return Ok(f64::INFINITY);
            }
            let v: f64 = s
                .parse()
                .map_err(|_| perr(ln, format!("{key}: {s:?} is not a number")))?;
            if v.is_nan() {
                return Err(perr(ln, format!("{key}: NaN")));
            }
            Ok(v)
        };
        let cur = surfs.last_mut();
        match key {
            "NAME" => name = args.join(" "),
            "UNIT" => {
                unit = match args.first().copied().unwrap_or("MM") {
                    "MM" => 1.0,
                    "CM" => 10.0,
                    "METER" | "M" => 1000.0,
                    "IN" | "INCH" => 25.4,
                    u => {
                        return Err(perr(
                            ln,
                            format!("UNIT {u:?} not supported (MM, CM, METER, IN)"),
                        ))
                    }
                }
            }
            "ENPD" => enpd = Some(num(0)?),
            "FNUM" => fnum = Some(num(0)?),
            "SURF" => {
                let n = num(0)? as usize;
                if n != surfs.len() {
                    return Err(perr(
                        ln,
                        format!("SURF {n} out of order (expected {})", surfs.len()),
                    ));
                }
                surfs.push(RawSurf {
                    number: n,
                    line: ln,
                    kind: "STANDARD".into(),
                    ..Default::default()
                });
            }
            _ => {
                let Some(s) = cur else { continue };
                match key {
                    "TYPE" => s.kind = args.first().copied().unwrap_or("").to_string(),
                    "CURV" => s.curv = num(0)?,
                    "DISZ" => s.disz = Some(num(0)?),
                    "STOP" => s.stop = true,
                    "CONI" => s.conic = num(0)?,
                    "PARM" => {
                        let k = num(0)? as usize;
                        if !(1..=8).contains(&k) {
                            return Err(perr(ln, format!("PARM {k}: only 1..8 are read")));
                        }
                        s.parm[k] = num(1)?;
                    }
                    "DIAM" => s.diam = Some(num(0)?),
                    "COMM" => s.comment = Some(args.join(" ")),
                    "GLAS" => {
                        let g = args.first().copied().unwrap_or("");
                        if g == "___BLANK" {
                            let n = num(3)?;
                            let v = num(4)?;
                            s.glass = Some((n, (v > 0.0).then_some(v)));
                        } else {
                            return Err(ZmxError::Unsupported {
                                file: file.to_path_buf(),
                                surface: s.number,
                                reason: format!("catalogue glass {g:?}: only model glass (GLAS ___BLANK 1 0 n abbe …) is supported"),
                            });
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    if surfs.len() < 3 {
        return Err(perr(
            0,
            format!(
                "{} SURF blocks: need object, at least one surface, image",
                surfs.len()
            ),
        ));
    }
    let last = surfs.len() - 1;
    let mut surfaces = Vec::new();
    let mut fixed = Vec::new();
    let mut n_prev = 1.0;
    for s in &surfs[1..last] {
        let unsup = |reason: String| ZmxError::Unsupported {
            file: file.to_path_buf(),
            surface: s.number,
            reason,
        };
        let t = s
            .disz
            .ok_or_else(|| perr(s.line, format!("SURF {}: DISZ missing", s.number)))?
            * unit;
        if !(t.is_finite() && t >= 0.0) {
            return Err(unsup(format!(
                "thickness {t} mm: must be finite and ≥ 0 (sequential lens)"
            )));
        }
        let c = s.curv / unit;
        let profile = match s.kind.as_str() {
            "STANDARD" => {
                if c == 0.0 {
                    Profile::Plane
                } else if s.conic != 0.0 {
                    Profile::EvenAsphere {
                        radius_mm: 1.0 / c,
                        conic: s.conic,
                        coefficients: [0.0; 9],
                    }
                } else {
                    Profile::sphere(1.0 / c)
                }
            }
            "EVENASPH" => {
                if s.parm[1] != 0.0 {
                    return Err(unsup(
                        "EVENASPH PARM 1 (r² term) ≠ 0 is not supported".into(),
                    ));
                }
                let mut coefficients = [0.0; 9];
                for k in 2..=8 {
                    // PARM k multiplies r^(2k) in lens units: scale to mm.
                    coefficients[k - 2] = s.parm[k] * unit.powi(1 - 2 * k as i32);
                }
                if c == 0.0 {
                    if coefficients.iter().any(|&a| a != 0.0) {
                        return Err(unsup(
                            "even asphere on a flat base (CURV 0) is not supported".into(),
                        ));
                    }
                    Profile::Plane
                } else {
                    Profile::EvenAsphere {
                        radius_mm: 1.0 / c,
                        conic: s.conic,
                        coefficients,
                    }
                }
            }
            other => {
                return Err(unsup(format!(
                    "TYPE {other} not supported (STANDARD, EVENASPH)"
                )))
            }
        };
        let medium = match s.glass {
            Some((n, abbe)) => {
                if !(n.is_finite() && n >= 1.0) {
                    return Err(unsup(format!("model glass index {n} must be ≥ 1")));
                }
                Medium { n, abbe }
            }
            None => Medium::AIR,
        };
        let label = s
            .comment
            .clone()
            .filter(|c| !c.is_empty())
            .unwrap_or_else(|| s.number.to_string());
        let sd = s.diam.map(|d| d * unit).filter(|d| *d > 0.0);
        if s.stop && (profile == Profile::Plane) && medium.n == n_prev {
            surfaces.push(Surface {
                label: if s.comment.is_some() {
                    label
                } else {
                    "STO".into()
                },
                profile,
                thickness_mm: t,
                medium,
                semi_diameter_mm: sd.unwrap_or(1.0),
                kind: SurfaceKind::Stop,
            });
            fixed.push(sd.is_some());
        } else {
            if s.stop {
                surfaces.push(Surface {
                    label: "STO".into(),
                    profile: Profile::Plane,
                    thickness_mm: 0.0,
                    medium: Medium {
                        n: n_prev,
                        abbe: None,
                    },
                    semi_diameter_mm: sd.unwrap_or(1.0),
                    kind: SurfaceKind::Stop,
                });
                fixed.push(sd.is_some());
            }
            surfaces.push(Surface {
                label,
                profile,
                thickness_mm: t,
                medium,
                semi_diameter_mm: sd.unwrap_or(1.0),
                kind: SurfaceKind::Refracting,
            });
            fixed.push(sd.is_some());
        }
        n_prev = medium.n;
    }
    let Some(k) = surfaces.iter().position(|s| s.kind == SurfaceKind::Stop) else {
        return Err(perr(0, "no surface has STOP".into()));
    };
    let mut lens = Lens {
        name: if name.is_empty() {
            file.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        } else {
            name
        },
        source: format!("Zemax file {}", file.display()),
        notes: vec![],
        index_line: "d".into(),
        surfaces,
        variable_gaps: vec![],
        zoom_positions_mm: vec![],
        focus_positions: vec![0.0],
        closest_focus_m: None,
        focus_mechanism: FocusMechanism::Unit,
        focus_description: String::new(),
        f_number: 0.0,
        design_focal_length_mm: vec![],
        aperture_sizing: None,
    };
    let lerr = |l: &Lens, e: super::error::OpticsError| ZmxError::Lens {
        lens: l.name.clone(),
        reason: e.to_string(),
    };
    let probe = |l: &Lens| -> Result<FirstOrder, ZmxError> {
        FirstOrder::compute(
            &l.design_state().map_err(|e| lerr(l, e))?,
            Conjugate::Infinity,
        )
        .map_err(|e| lerr(l, e))
    };
    match (enpd, fnum) {
        (Some(d), _) => {
            if !(d.is_finite() && d > 0.0) {
                return Err(perr(0, format!("ENPD {d}: must be > 0")));
            }
            lens.surfaces[k].semi_diameter_mm = 1.0;
            let fo = probe(&lens)?;
            lens.surfaces[k].semi_diameter_mm = 0.5 * d * unit / fo.entrance_pupil_radius_mm;
            fixed[k] = true;
        }
        (None, Some(n)) => {
            set_f_number(&mut lens, n, 0.0, None).map_err(|e| lerr(&lens, e))?;
            fixed[k] = true;
        }
        (None, None) if fixed[k] => {}
        (None, None) => {
            return Err(perr(
                0,
                "no aperture: give ENPD, FNUM or the stop's DIAM".into(),
            ))
        }
    }
    let fo = probe(&lens)?;
    lens.f_number = fo.f_number;
    if fixed.iter().all(|&f| f) {
        check_sag_limits(&lens).map_err(|e| lerr(&lens, e))?;
    } else {
        let spec = ApertureSpec::nominal(&lens);
        size_apertures(&mut lens, spec, &fixed).map_err(|e| lerr(&lens, e))?;
        lens.aperture_sizing = Some(spec);
    }
    Ok(lens)
}

fn g(x: f64) -> String {
    // shortest round-trip representation
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") {
        s.replace("inf", "INFINITY")
    } else {
        format!("{s}.0")
    }
}

/// Writes the design state of `lens` (infinity focus, first zoom position) as a `.zmx` file
/// (UTF-8, UNIT MM, aperture as ENPD, model glasses, EVENASPH for aspheres).
pub fn to_zmx_string(lens: &Lens) -> Result<String, ZmxError> {
    let lerr = |reason: String| ZmxError::Lens {
        lens: lens.name.clone(),
        reason,
    };
    let st = lens.design_state().map_err(|e| lerr(e.to_string()))?;
    let fo = FirstOrder::compute(&st, Conjugate::Infinity).map_err(|e| lerr(e.to_string()))?;
    let mut o = String::new();
    let w = &mut o;
    // writeln! into a String cannot fail
    let _ = writeln!(w, "VERS 190513 80 123457 L123457");
    let _ = writeln!(w, "MODE SEQ");
    let _ = writeln!(w, "NAME {}", lens.name.replace(['\n', '\r'], " "));
    if !lens.source.is_empty() {
        let _ = writeln!(
            w,
            "NOTE 0 source: {}",
            lens.source.replace(['\n', '\r'], " ")
        );
    }
    if lens.is_zoom() || lens.focus_positions.len() > 1 {
        let _ = writeln!(
            w,
            "NOTE 0 design state only (infinity focus, zoom {:?} mm)",
            st.zoom_mm
        );
    }
    let _ = writeln!(w, "UNIT MM X W X CM MR CPMM");
    let _ = writeln!(w, "ENPD {}", g(2.0 * fo.entrance_pupil_radius_mm));
    let _ = writeln!(w, "SURF 0\n  TYPE STANDARD\n  CURV 0.0\n  DISZ INFINITY");
    for (i, s) in st.surfaces.iter().enumerate() {
        let src = &lens.surfaces[i];
        let _ = writeln!(w, "SURF {}", i + 1);
        let _ = writeln!(w, "  COMM {}", s.label);
        if s.kind == SurfaceKind::Stop {
            let _ = writeln!(w, "  STOP");
        }
        match &s.profile {
            Profile::Plane => {
                let _ = writeln!(w, "  TYPE STANDARD\n  CURV 0.0");
            }
            Profile::Sphere { radius_mm, .. } => {
                let _ = writeln!(w, "  TYPE STANDARD\n  CURV {}", g(1.0 / radius_mm));
            }
            Profile::EvenAsphere {
                radius_mm,
                conic,
                coefficients,
            } => {
                if coefficients[7] != 0.0 || coefficients[8] != 0.0 {
                    return Err(lerr(format!(
                        "surface {:?}: A18/A20 terms cannot be written (EVENASPH has PARM 1..8 = r²…r¹⁶)",
                        s.label
                    )));
                }
                let _ = writeln!(w, "  TYPE EVENASPH\n  CURV {}", g(1.0 / radius_mm));
                let _ = writeln!(w, "  PARM 1 0.0");
                for (k, a) in coefficients[..7].iter().enumerate() {
                    let _ = writeln!(w, "  PARM {} {}", k + 2, g(*a));
                }
                let _ = writeln!(w, "  CONI {}", g(*conic));
            }
        }
        let _ = writeln!(w, "  DISZ {}", g(s.thickness_mm));
        if s.n_after != 1.0 || src.medium.abbe.is_some() {
            let _ = writeln!(
                w,
                "  GLAS ___BLANK 1 0 {} {} 0 0 0 0 0 0",
                g(s.n_after),
                g(src.medium.abbe.unwrap_or(0.0))
            );
        }
        let _ = writeln!(w, "  DIAM {} 1 0 0 1 \"\"", g(s.semi_diameter_mm));
    }
    let _ = writeln!(
        w,
        "SURF {}\n  TYPE STANDARD\n  CURV 0.0\n  DISZ 0.0",
        st.surfaces.len() + 1
    );
    Ok(o)
}
