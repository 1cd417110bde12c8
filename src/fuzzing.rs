//! Entry points of the fuzz targets (`fuzz/`, `cargo fuzz`), shared with the regression replay in
//! `tests/fuzz_regressions.rs`. Each takes arbitrary bytes, runs them through the same loader the
//! CLI uses, and panics only when an invariant of that loader is broken (a panic inside the loader
//! is a bug too): whatever the input, the loader returns `Ok` or a non-empty error message.
//!
//! Inputs are bounded by tighter [`Limits`] than the defaults ([`fuzz_limits`]), so that a header
//! claiming a large but allowed size does not exceed libFuzzer's memory limit.
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::limits::Limits;
use crate::optics::paraxial::Conjugate;
use crate::optics::trace::{trace, Direction, Ray};
use crate::optics::FirstOrder;

/// The limits the targets run under: 4 M texture pixels, 1 M mesh elements, 1 MiB text files.
pub fn fuzz_limits() -> Limits {
    Limits {
        mesh_vertices: 1 << 20,
        mesh_triangles: 1 << 20,
        texture_pixels: 1 << 22,
        sensor_pixels: 1 << 22,
        file_bytes: 1 << 20,
        ..Limits::default()
    }
}

fn init() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| crate::limits::set_global(fuzz_limits()));
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn check_message<E: std::fmt::Display>(r: Result<(), E>) {
    if let Err(e) = r {
        assert!(!e.to_string().trim().is_empty(), "empty error message");
    }
}

/// Lens TOML: parse; when it parses, build the design state, its first-order data at infinity and
/// trace an axial and an oblique ray both ways (every outcome finite when passed).
pub fn lens_toml(data: &[u8]) {
    init();
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    check_message(
        crate::optics::file::parse_lens_toml(text, Path::new("fuzz.toml")).map(|lens| {
            let Ok(state) = lens.state(0.0, None) else {
                return;
            };
            let _ = FirstOrder::compute(&state, Conjugate::Infinity);
            let first = DVec3::new(0.0, 0.0, -1.0);
            let last = DVec3::new(0.0, 0.0, state.last_vertex_z_mm() + 1.0);
            for (origin, dir, direction) in [
                (first, DVec3::Z, Direction::Forward),
                (
                    first + DVec3::new(0.5, 0.3, 0.0),
                    DVec3::new(0.05, 0.0, 1.0),
                    Direction::Forward,
                ),
                (last, -DVec3::Z, Direction::Reverse),
                (
                    last + DVec3::new(0.2, -0.4, 0.0),
                    DVec3::new(0.0, 0.03, -1.0),
                    Direction::Reverse,
                ),
            ] {
                if let Some(r) = trace(&state, Ray::new(origin, dir), direction).passed() {
                    assert!(
                        r.origin.is_finite() && r.direction.is_finite(),
                        "passed ray not finite: {r:?}"
                    );
                }
            }
        }),
    );
}

/// Camera TOML: parse and resolve; relative lens paths resolve against `lenses/`.
pub fn camera_toml(data: &[u8]) {
    init();
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    check_message(
        crate::camera::Camera::from_toml_str(
            text,
            Path::new("fuzz-camera.toml"),
            &repo().join("lenses"),
        )
        .map(|_| ()),
    );
}

/// Scene TOML: parse and build the world (Embree included); relative mesh and texture paths
/// resolve against `tests/data/fuzz-base/`.
pub fn scene_toml(data: &[u8]) {
    init();
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz-scene.toml");
    check_message(crate::scene::SceneFile::parse(text, path).and_then(|f| {
        f.build(&repo().join("tests/data/fuzz-base"), path)
            .map(|w| {
                let _ = w.summary();
            })
    }));
}

/// The separator between the OBJ and its material library in an `obj` input.
pub const MTL_SEPARATOR: &[u8] = b"\n#--mtl--\n";

/// OBJ: the input is the OBJ text, optionally followed by [`MTL_SEPARATOR`] and the content of
/// its material library. Loaded meshes must validate (finite vertices, indices in range).
pub fn obj(data: &[u8]) {
    init();
    let (obj, mtl) = match data
        .windows(MTL_SEPARATOR.len())
        .position(|w| w == MTL_SEPARATOR)
    {
        Some(i) => (&data[..i], Some(&data[i + MTL_SEPARATOR.len()..])),
        None => (data, None),
    };
    check_message(
        crate::scene::obj::load_obj_from_bytes(obj, mtl, Path::new("fuzz.obj"), &fuzz_limits())
            .map(|models| {
                for m in models {
                    m.mesh.validate().expect("a loaded mesh validates");
                    let _ = m.mesh.bounds();
                }
            }),
    );
}

/// Texture: PNG, JPEG, TIFF or EXR bytes (the format is recognised from the content). A decoded
/// texture has width × height finite pixels, and lookups stay finite.
pub fn texture(data: &[u8]) {
    init();
    check_message(
        crate::scene::texture::ImageTexture::from_bytes(
            data,
            false,
            Path::new("fuzz-texture"),
            &fuzz_limits(),
        )
        .map(|t| {
            assert_eq!(t.pixels.len(), t.width * t.height);
            let v = t.lookup(glam::DVec2::new(0.3, 0.7));
            assert!(v.iter().all(|c| c.is_finite()));
        }),
    );
}
