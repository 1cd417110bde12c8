//! Wavefront OBJ import with `tobj`: positions, normals, texture coordinates (re-indexed to one
//! index per vertex, polygons triangulated) and each material's `map_Kd` texture path.
use super::mesh::TriangleMesh;
use crate::limits::{LimitError, Limits};
use glam::{DVec2, DVec3};
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// Errors importing an OBJ file.
#[derive(Debug, thiserror::Error)]
pub enum ObjError {
    /// tobj failed on the OBJ file itself (I/O or syntax).
    #[error("OBJ file {path}: {reason}")]
    Load {
        /// The OBJ file.
        path: PathBuf,
        /// tobj's description.
        reason: String,
    },
    /// The material library named by the OBJ could not be read.
    #[error("OBJ file {path}: material library: {reason}")]
    Material {
        /// The OBJ file.
        path: PathBuf,
        /// tobj's description.
        reason: String,
    },
    /// The file has more vertices or triangles than the caps allow (checked before loading).
    #[error("OBJ file {path}: {source}")]
    Limit {
        /// The OBJ file.
        path: PathBuf,
        /// Which cap, and how to raise it.
        source: LimitError,
    },
    /// A model is unusable (no triangles, non-finite vertex, ...).
    #[error("OBJ file {path}, model {model:?}: {reason}")]
    Model {
        /// The OBJ file.
        path: PathBuf,
        /// Model name (`o` / `g` line).
        model: String,
        /// Why.
        reason: String,
    },
}

/// One model (`o`/`g` group) of an OBJ file.
#[derive(Clone, Debug)]
pub struct ObjModel {
    /// Model name from the file (may be empty).
    pub name: String,
    /// The triangles, in the file's units (plenosim reads them as mm).
    pub mesh: TriangleMesh,
    /// The material's diffuse texture (`map_Kd`), resolved relative to the OBJ's directory.
    pub diffuse_texture: Option<PathBuf>,
    /// The material's diffuse colour (`Kd`), if any.
    pub diffuse_color: Option<[f32; 3]>,
}

/// Counts of an OBJ file's elements, from a cheap streaming pre-scan (no geometry is stored).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ObjCounts {
    /// `v` lines.
    pub positions: u64,
    /// `vt` lines.
    pub texcoords: u64,
    /// `vn` lines.
    pub normals: u64,
    /// Triangles after fan triangulation of the `f` lines.
    pub triangles: u64,
}

/// Counts the elements of an OBJ stream line by line (only one line is held at a time).
pub fn scan_obj_counts(reader: &mut impl BufRead) -> std::io::Result<ObjCounts> {
    let mut c = ObjCounts::default();
    let mut line = Vec::new();
    loop {
        line.clear();
        if reader.read_until(b'\n', &mut line)? == 0 {
            return Ok(c);
        }
        let mut tokens = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty());
        match tokens.next() {
            Some(b"v") => c.positions += 1,
            Some(b"vt") => c.texcoords += 1,
            Some(b"vn") => c.normals += 1,
            Some(b"f") => c.triangles += (tokens.count() as u64).saturating_sub(2),
            _ => {}
        }
    }
}

impl ObjCounts {
    /// Checks the counts against the mesh caps. With one index per vertex, a mesh has at most
    /// 3 vertices per triangle, so re-indexing stays under 3 × the triangle cap as well.
    pub fn check(&self, limits: &Limits) -> Result<(), LimitError> {
        for (what, n) in [
            ("vertex positions (v lines)", self.positions),
            ("texture coordinates (vt lines)", self.texcoords),
            ("normals (vn lines)", self.normals),
        ] {
            limits.check_mesh_vertices(|| what.to_string(), n)?;
        }
        limits.check_mesh_triangles(
            || "triangles (f lines, triangulated)".into(),
            self.triangles,
        )
    }
}

/// tobj 4.0.5 panics on a colour line (`Ka`, `Kd`, `Ks`, `Ke`) with fewer than three numbers
/// (found by the `obj` fuzz target); such a material library is refused here first.
fn load_mtl_checked(text: &[u8]) -> tobj::MTLLoadResult {
    for line in text.split(|&b| b == b'\n') {
        let mut tokens = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty());
        if let Some(b"Ka" | b"Kd" | b"Ks" | b"Ke") = tokens.next() {
            if tokens.count() < 3 {
                return Err(tobj::LoadError::MaterialParseError);
            }
        }
    }
    tobj::load_mtl_buf(&mut &text[..])
}

fn load_options() -> tobj::LoadOptions {
    // `..Default::default()` covers fields that exist only with some tobj features.
    #[allow(clippy::needless_update)]
    tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    }
}

/// Reads all models of an OBJ file under the limits in force ([`crate::limits::current`]).
/// Models without faces are skipped; a file with no faces at all is an error.
pub fn load_obj(path: &Path) -> Result<Vec<ObjModel>, ObjError> {
    load_obj_with_limits(path, &crate::limits::current())
}

/// Reads all models of an OBJ file; the element counts are checked against `limits` by a
/// streaming pre-scan before anything is loaded.
pub fn load_obj_with_limits(path: &Path, limits: &Limits) -> Result<Vec<ObjModel>, ObjError> {
    let load_err = |reason: String| ObjError::Load {
        path: path.to_path_buf(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|e| load_err(e.to_string()))?;
    let counts =
        scan_obj_counts(&mut std::io::BufReader::new(file)).map_err(|e| load_err(e.to_string()))?;
    counts.check(limits).map_err(|source| ObjError::Limit {
        path: path.to_path_buf(),
        source,
    })?;
    let file = std::fs::File::open(path).map_err(|e| load_err(e.to_string()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    // The material library must be a regular text file under the `file-bytes` cap (an `mtllib`
    // naming a device such as /dev/zero would never end).
    let mtl_error = std::cell::RefCell::new(None);
    let loaded = tobj::load_obj_buf(&mut std::io::BufReader::new(file), &load_options(), |mtl| {
        let mtl_path = dir.join(mtl);
        match crate::limits::read_text_capped(&mtl_path, limits) {
            Ok(text) => load_mtl_checked(text.as_bytes()),
            Err(e) => {
                *mtl_error.borrow_mut() = Some(format!("{}: {e}", mtl_path.display()));
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    });
    match (convert(path, loaded), mtl_error.into_inner()) {
        (Err(ObjError::Material { path, .. }), Some(reason)) => {
            Err(ObjError::Material { path, reason })
        }
        (r, _) => r,
    }
}

/// Parses an OBJ held in memory (`path` names it in errors and anchors relative `map_Kd` paths).
/// `mtl` is the content of its material library, whatever `mtllib` names; without one, an
/// `mtllib` line is an error.
pub fn load_obj_from_bytes(
    bytes: &[u8],
    mtl: Option<&[u8]>,
    path: &Path,
    limits: &Limits,
) -> Result<Vec<ObjModel>, ObjError> {
    let counts = scan_obj_counts(&mut &bytes[..]).map_err(|e| ObjError::Load {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    counts.check(limits).map_err(|source| ObjError::Limit {
        path: path.to_path_buf(),
        source,
    })?;
    let loaded = tobj::load_obj_buf(&mut &bytes[..], &load_options(), |_name| match mtl {
        Some(m) => load_mtl_checked(m),
        None => Err(tobj::LoadError::OpenFileFailed),
    });
    convert(path, loaded)
}

fn convert(path: &Path, loaded: tobj::LoadResult) -> Result<Vec<ObjModel>, ObjError> {
    let (models, materials) = loaded.map_err(|e| ObjError::Load {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let materials = materials.map_err(|e| ObjError::Material {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for m in models {
        let mesh = &m.mesh;
        if mesh.indices.is_empty() {
            continue;
        }
        let model_err = |reason: String| ObjError::Model {
            path: path.to_path_buf(),
            model: m.name.clone(),
            reason,
        };
        let triple = |v: &[f32]| -> Vec<DVec3> {
            v.chunks_exact(3)
                .map(|c| DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64))
                .collect()
        };
        let positions = triple(&mesh.positions);
        let normals = triple(&mesh.normals);
        let texcoords: Vec<DVec2> = mesh
            .texcoords
            .chunks_exact(2)
            .map(|c| DVec2::new(c[0] as f64, c[1] as f64))
            .collect();
        if mesh.indices.len() % 3 != 0 {
            return Err(model_err(format!(
                "{} face indices, not a multiple of 3",
                mesh.indices.len()
            )));
        }
        let triangles = mesh
            .indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let tm = TriangleMesh {
            positions,
            normals,
            texcoords,
            triangles,
        };
        tm.validate().map_err(model_err)?;
        let material = mesh.material_id.and_then(|i| materials.get(i));
        out.push(ObjModel {
            name: m.name.clone(),
            mesh: tm,
            diffuse_texture: material
                .and_then(|mat| mat.diffuse_texture.as_ref())
                .map(|t| dir.join(t)),
            diffuse_color: material.and_then(|mat| mat.diffuse),
        });
    }
    if out.is_empty() {
        return Err(ObjError::Load {
            path: path.to_path_buf(),
            reason: "no faces found".into(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUAD: &[u8] = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1 2 3 4\n";

    #[test]
    fn counts_are_checked_before_loading() {
        let c = scan_obj_counts(&mut &QUAD[..]).unwrap();
        assert_eq!(
            c,
            ObjCounts {
                positions: 4,
                texcoords: 1,
                normals: 0,
                triangles: 2
            }
        );
        let p = Path::new("quad.obj");
        assert_eq!(
            load_obj_from_bytes(QUAD, None, p, &Limits::default()).unwrap()[0]
                .mesh
                .triangle_count(),
            2
        );
        let few = Limits {
            mesh_triangles: 1,
            ..Limits::default()
        };
        let msg = load_obj_from_bytes(QUAD, None, p, &few)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("quad.obj") && msg.contains("2 exceeds the mesh-triangles cap of 1"),
            "{msg}"
        );
        assert!(msg.contains("--limit mesh-triangles=N"), "{msg}");
        let few = Limits {
            mesh_vertices: 3,
            ..Limits::default()
        };
        let msg = load_obj_from_bytes(QUAD, None, p, &few)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("mesh-vertices cap of 3"), "{msg}");
        // A face claiming vertex 10⁹: an error, not an allocation.
        let claim = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1000000000\n";
        assert!(load_obj_from_bytes(claim, None, p, &Limits::default()).is_err());
        // A material library that is a device is refused, not read forever.
        let dir = tempfile::tempdir().unwrap();
        let obj = dir.path().join("m.obj");
        std::fs::write(
            &obj,
            b"mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )
        .unwrap();
        if Path::new("/dev/zero").exists() {
            let msg = load_obj(&obj).unwrap_err().to_string();
            assert!(msg.contains("not a regular file"), "{msg}");
        }
    }
}
