//! Triangle meshes in f64 (scene frame, mm) with optional per-vertex normals and texture coordinates.
use super::transform::Transform;
use glam::{DVec2, DVec3};

/// An axis-aligned bounding box (mm).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Bounds {
    /// Smallest x, y, z.
    pub min: DVec3,
    /// Largest x, y, z.
    pub max: DVec3,
}

impl Bounds {
    /// The box around a set of points, `None` when empty.
    pub fn of_points<'a>(points: impl IntoIterator<Item = &'a DVec3>) -> Option<Self> {
        let mut it = points.into_iter();
        let first = *it.next()?;
        Some(it.fold(
            Self {
                min: first,
                max: first,
            },
            |b, &p| Self {
                min: b.min.min(p),
                max: b.max.max(p),
            },
        ))
    }

    /// The smallest box holding both.
    pub fn union(self, other: Self) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Edge lengths (mm).
    pub fn size(&self) -> DVec3 {
        self.max - self.min
    }
}

/// An indexed triangle mesh. `normals` and `texcoords` are either empty or have one entry per
/// position (OBJ data is re-indexed to a single index per vertex on import).
///
/// Texture coordinates: (u, v) with v up, as in OBJ (image row 0 is at v = 1).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions (mm).
    pub positions: Vec<DVec3>,
    /// Per-vertex unit normals (may be empty).
    pub normals: Vec<DVec3>,
    /// Per-vertex texture coordinates (may be empty).
    pub texcoords: Vec<DVec2>,
    /// Triangles as three indices into `positions`, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Bounding box of the positions (`None` for an empty mesh).
    pub fn bounds(&self) -> Option<Bounds> {
        Bounds::of_points(&self.positions)
    }

    /// Checks index ranges, attribute lengths and finiteness; returns a reason on failure.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.triangles.is_empty() {
            return Err("mesh has no triangles".into());
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(format!("vertex {i} is not finite: {}", self.positions[i]));
        }
        if let Some(i) = self
            .triangles
            .iter()
            .position(|t| t.iter().any(|&k| k as usize >= n))
        {
            return Err(format!(
                "triangle {i} {:?} indexes past the {n} vertices",
                self.triangles[i]
            ));
        }
        if !self.normals.is_empty() && self.normals.len() != n {
            return Err(format!("{} normals for {n} vertices", self.normals.len()));
        }
        if !self.texcoords.is_empty() && self.texcoords.len() != n {
            return Err(format!(
                "{} texcoords for {n} vertices",
                self.texcoords.len()
            ));
        }
        Ok(())
    }

    /// Texture coordinate at barycentrics (u, v) of triangle `primitive` (Embree convention:
    /// `(1 − u − v)·t0 + u·t1 + v·t2`), `None` without texcoords or for a bad primitive index.
    pub fn texcoord_at(&self, primitive: u32, u: f64, v: f64) -> Option<DVec2> {
        let tri = self.triangles.get(primitive as usize)?;
        let t = |k: usize| self.texcoords.get(tri[k] as usize).copied();
        Some((1.0 - u - v) * t(0)? + u * t(1)? + v * t(2)?)
    }

    /// Interpolated unit shading normal at barycentrics (u, v) of triangle `primitive`, `None`
    /// without per-vertex normals or for a bad primitive index.
    pub fn normal_at(&self, primitive: u32, u: f64, v: f64) -> Option<DVec3> {
        let tri = self.triangles.get(primitive as usize)?;
        let n = |k: usize| self.normals.get(tri[k] as usize).copied();
        Some(((1.0 - u - v) * n(0)? + u * n(1)? + v * n(2)?).normalize_or_zero())
    }

    /// The mesh with `transform` applied to positions and (by the inverse transpose) normals.
    pub fn transformed(&self, transform: &Transform) -> Self {
        let m = transform.to_affine();
        let normal_matrix = m.matrix3.inverse().transpose();
        Self {
            positions: self
                .positions
                .iter()
                .map(|&p| m.transform_point3(p))
                .collect(),
            normals: self
                .normals
                .iter()
                .map(|&n| (normal_matrix * n).normalize_or_zero())
                .collect(),
            texcoords: self.texcoords.clone(),
            triangles: self.triangles.clone(),
        }
    }

    /// A `width_mm` × `height_mm` rectangle in the z = 0 plane, centred on the origin, two
    /// triangles, facing −z (toward a camera at the origin looking along +z once translated to
    /// z > 0). Texture coordinates: u along +x, v along +y, (0, 0) at (−w/2, −h/2).
    pub fn quad(width_mm: f64, height_mm: f64) -> Self {
        let (w, h) = (0.5 * width_mm, 0.5 * height_mm);
        Self {
            positions: vec![
                DVec3::new(-w, -h, 0.0),
                DVec3::new(w, -h, 0.0),
                DVec3::new(w, h, 0.0),
                DVec3::new(-w, h, 0.0),
            ],
            normals: vec![DVec3::NEG_Z; 4],
            texcoords: vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(1.0, 0.0),
                DVec2::new(1.0, 1.0),
                DVec2::new(0.0, 1.0),
            ],
            // (v2 − v0) × (v1 − v0) points to −z, so the winding (0, 2, 1) faces −z.
            triangles: vec![[0, 2, 1], [0, 3, 2]],
        }
    }

    /// Appends another mesh (indices shifted). Attributes are kept only if both have them.
    pub fn append(&mut self, other: &Self) {
        let base = self.positions.len() as u32;
        let keep_n = self.normals.len() == self.positions.len() && !other.normals.is_empty();
        let keep_t = self.texcoords.len() == self.positions.len() && !other.texcoords.is_empty();
        self.positions.extend_from_slice(&other.positions);
        if keep_n {
            self.normals.extend_from_slice(&other.normals);
        } else {
            self.normals.clear();
        }
        if keep_t {
            self.texcoords.extend_from_slice(&other.texcoords);
        } else {
            self.texcoords.clear();
        }
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
    }
}
