//! A renderable scene: objects (mesh + surface), background radiance, and the committed Embree
//! [`Scene`] built from them. Surface values are emitted radiance (RGB, linear); the renderer
//! looks them up per hit with [`World::radiance`].
use super::embree::{EmbreeError, Hit, ObjectId, Scene, SceneBuilder, SurfacePoint};
use super::mesh::{Bounds, TriangleMesh};
use super::target::DEFAULT_FOOTPRINT_UV;
use super::texture::{StarTexture, Texture};
use glam::DVec2;
use std::sync::Arc;

/// What an object's surface radiates toward the camera.
#[derive(Clone, Debug, PartialEq)]
pub enum Surface {
    /// Constant radiance (RGB). `[0, 0, 0]` is a black absorber (e.g. the housing).
    Emission([f32; 3]),
    /// A texture looked up at the hit's interpolated texture coordinate (the mesh must have them).
    Texture(Arc<Texture>),
}

/// One object of a [`World`].
#[derive(Clone, Debug)]
pub struct SceneObject {
    /// Display name (`file.obj:model`, `siemens-star`, ...).
    pub name: String,
    /// The mesh in the scene frame (already transformed; mm).
    pub mesh: TriangleMesh,
    /// Its surface.
    pub surface: Surface,
}

/// Summary of one object.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ObjectSummary {
    /// Display name.
    pub name: String,
    /// `"emission"` or `"texture"`.
    pub surface: String,
    /// Triangle count.
    pub triangles: usize,
    /// Bounding box (mm).
    pub bounds: Bounds,
}

/// What `plenosim scene check` prints.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SceneSummary {
    /// Background radiance (RGB).
    pub background: [f32; 3],
    /// One entry per object.
    pub objects: Vec<ObjectSummary>,
    /// Total triangle count.
    pub triangle_count: usize,
    /// Bounds of all objects (mm), `None` for an empty scene.
    pub bounds: Option<Bounds>,
    /// Embree major version in use.
    pub embree_major_version: i32,
    /// Rays per coherent Embree packet on this CPU ([`Scene::packet_width`]).
    pub embree_packet_width: usize,
}

/// Objects, background, and their committed Embree scene. `ObjectId(i)` is `objects[i]`.
#[derive(Debug)]
pub struct World {
    /// Radiance of rays that hit nothing.
    pub background: [f32; 3],
    /// The objects, indexed by [`ObjectId`].
    pub objects: Vec<SceneObject>,
    /// The Embree scene (query it for [`Hit`]s).
    pub scene: Scene,
}

impl World {
    /// Commits `objects` into an Embree scene. Fails if a mesh is invalid (the error's object index
    /// is the position in `objects`) or a textured mesh lacks texture coordinates.
    pub fn build(background: [f32; 3], objects: Vec<SceneObject>) -> Result<Self, EmbreeError> {
        let mut b = SceneBuilder::new()?;
        for (i, o) in objects.iter().enumerate() {
            if let Surface::Texture(_) = o.surface {
                if o.mesh.texcoords.len() != o.mesh.positions.len() {
                    return Err(EmbreeError::InvalidMesh {
                        object: i,
                        reason: format!("{}: textured mesh has no texture coordinates", o.name),
                    });
                }
            }
            o.mesh
                .validate()
                .map_err(|reason| EmbreeError::InvalidMesh {
                    object: i,
                    reason: format!("{}: {reason}", o.name),
                })?;
            let id = b.add_mesh(&o.mesh.positions, &o.mesh.triangles)?;
            debug_assert_eq!(id, ObjectId(i));
        }
        Ok(Self {
            background,
            objects,
            scene: b.commit()?,
        })
    }

    /// Radiance of `object` at barycentrics (u, v) of triangle `primitive` (Embree convention),
    /// procedural textures filtered over [`DEFAULT_FOOTPRINT_UV`]. Unknown ids give the background.
    pub fn radiance(&self, object: ObjectId, primitive: u32, u: f64, v: f64) -> [f32; 3] {
        self.radiance_filtered(object, primitive, u, v, DEFAULT_FOOTPRINT_UV)
    }

    /// Like [`radiance`](Self::radiance) with an explicit texture footprint (UV units).
    pub fn radiance_filtered(
        &self,
        object: ObjectId,
        primitive: u32,
        u: f64,
        v: f64,
        footprint_uv: f64,
    ) -> [f32; 3] {
        let Some(o) = self.objects.get(object.0) else {
            return self.background;
        };
        match &o.surface {
            Surface::Emission(e) => *e,
            Surface::Texture(t) => match o.mesh.texcoord_at(primitive, u, v) {
                Some(uv) => t.eval_filtered(uv, footprint_uv),
                None => self.background,
            },
        }
    }

    /// Radiance seen along a ray that hit this surface point (from
    /// [`super::embree::Scene::surface_points_coherent`]), or the background for `None`.
    pub fn radiance_at(&self, point: Option<&SurfacePoint>) -> [f32; 3] {
        match point {
            Some(p) => self.radiance(p.object, p.primitive, p.u, p.v),
            None => self.background,
        }
    }

    /// [`radiance_at`](Self::radiance_at) of many surface points: `out[i]` for `points[i]`, the
    /// same values bit for bit. In each chunk of 256 points, the hits on the first Siemens-star
    /// object met are shaded together, vectorised ([`StarTexture::radiance_batch`]); all other
    /// points one by one. Panics if the lengths differ.
    pub fn radiance_at_batch(&self, points: &[Option<SurfacePoint>], out: &mut [[f32; 3]]) {
        assert_eq!(points.len(), out.len(), "one output per point");
        const CHUNK: usize = 256;
        let mut uv = [DVec2::ZERO; CHUNK];
        let mut lane = [0u16; CHUNK];
        let mut grey = [0.0f32; CHUNK];
        for (ps, os) in points.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
            let mut star: Option<(ObjectId, &StarTexture)> = None;
            let mut n = 0;
            for (i, (p, o)) in ps.iter().zip(os.iter_mut()).enumerate() {
                if let Some((p, tex)) = p.as_ref().and_then(|p| Some((p, self.star_of(p.object)?)))
                {
                    let same = star.is_none_or(|(id, _)| id == p.object);
                    let mesh = &self.objects[p.object.0].mesh;
                    if let Some(at) = same
                        .then(|| mesh.texcoord_at(p.primitive, p.u, p.v))
                        .flatten()
                    {
                        star = Some((p.object, tex));
                        (uv[n], lane[n]) = (at, i as u16);
                        n += 1;
                        continue;
                    }
                }
                *o = self.radiance_at(p.as_ref());
            }
            if let Some((_, tex)) = star {
                tex.radiance_batch(&uv[..n], DEFAULT_FOOTPRINT_UV, &mut grey[..n]);
                for (&i, &g) in lane[..n].iter().zip(&grey[..n]) {
                    os[usize::from(i)] = [g; 3];
                }
            }
        }
    }

    /// The Siemens-star texture of `object`, if it has one.
    fn star_of(&self, object: ObjectId) -> Option<&StarTexture> {
        match &self.objects.get(object.0)?.surface {
            Surface::Texture(t) => match t.as_ref() {
                Texture::SiemensStar(s) => Some(s),
                _ => None,
            },
            Surface::Emission(_) => None,
        }
    }

    /// Radiance seen along a ray with this hit (or the background for `None`).
    pub fn hit_radiance(&self, hit: Option<&Hit>) -> [f32; 3] {
        self.radiance_at(hit.map(Hit::surface_point).as_ref())
    }

    /// Objects, triangle count and bounds.
    pub fn summary(&self) -> SceneSummary {
        let objects: Vec<ObjectSummary> = self
            .objects
            .iter()
            .filter_map(|o| {
                Some(ObjectSummary {
                    name: o.name.clone(),
                    surface: match o.surface {
                        Surface::Emission(_) => "emission".into(),
                        Surface::Texture(_) => "texture".into(),
                    },
                    triangles: o.mesh.triangle_count(),
                    bounds: o.mesh.bounds()?,
                })
            })
            .collect();
        SceneSummary {
            background: self.background,
            triangle_count: objects.iter().map(|o| o.triangles).sum(),
            bounds: objects.iter().map(|o| o.bounds).reduce(Bounds::union),
            objects,
            embree_major_version: super::embree::embree_major_version(),
            embree_packet_width: self.scene.packet_width(),
        }
    }
}
