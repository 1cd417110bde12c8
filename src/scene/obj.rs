//! Wavefront OBJ import with `tobj`: positions, normals, texture coordinates (re-indexed to one
//! index per vertex, polygons triangulated) and each material's `map_Kd` texture path.
use super::mesh::TriangleMesh;
use glam::{DVec2, DVec3};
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

/// Reads all models of an OBJ file. Models without faces are skipped; a file with no faces at all
/// is an error.
pub fn load_obj(path: &Path) -> Result<Vec<ObjModel>, ObjError> {
    // `..Default::default()` covers fields that exist only with some tobj features.
    #[allow(clippy::needless_update)]
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let (models, materials) = tobj::load_obj(path, &opts).map_err(|e| ObjError::Load {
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
