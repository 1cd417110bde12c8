//! Resource caps on inputs, so that a hostile or mistaken input (an OBJ with 10⁹ vertices, a
//! 100 000² texture, a billion samples per pixel) fails with a clear error instead of exhausting
//! memory. Every cap is checked **before** the memory it guards is allocated.
//!
//! | cap | default | env variable | CLI |
//! |---|---|---|---|
//! | `mesh-vertices` | 50 000 000 | `PLENOSIM_MAX_MESH_VERTICES` | `--limit mesh-vertices=N` |
//! | `mesh-triangles` | 50 000 000 | `PLENOSIM_MAX_MESH_TRIANGLES` | `--limit mesh-triangles=N` |
//! | `texture-pixels` | 268 435 456 (16384²) | `PLENOSIM_MAX_TEXTURE_PIXELS` | `--limit texture-pixels=N` |
//! | `spp` | 1 048 576 | `PLENOSIM_MAX_SPP` | `--limit spp=N` |
//! | `sensor-pixels` | 268 435 456 (16384²) | `PLENOSIM_MAX_SENSOR_PIXELS` | `--limit sensor-pixels=N` |
//! | `file-bytes` | 67 108 864 (64 MiB) | `PLENOSIM_MAX_FILE_BYTES` | `--limit file-bytes=N` |
//!
//! `file-bytes` applies to text inputs read whole (lens, camera and scene TOML); OBJ files are
//! bounded by their vertex and triangle counts instead. The limits in force are [`current`]: those
//! given to [`set_global`] (the CLI's `--limit` flags), else the environment, else the defaults.
use std::sync::RwLock;

/// The caps. See the module documentation for names and defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Vertices of one OBJ file (positions, and vertices after re-indexing).
    pub mesh_vertices: u64,
    /// Triangles of one OBJ file (after triangulation).
    pub mesh_triangles: u64,
    /// Pixels (width × height) of one texture image.
    pub texture_pixels: u64,
    /// Samples per pixel of a render.
    pub spp: u64,
    /// Pixels (width × height) of a camera's sensor, i.e. of a rendered image.
    pub sensor_pixels: u64,
    /// Bytes of a text input file read whole (lens, camera, scene TOML).
    pub file_bytes: u64,
}

/// One cap: its CLI name, its environment variable, and how to get and set it.
struct Cap {
    name: &'static str,
    env: &'static str,
    get: fn(&Limits) -> u64,
    set: fn(&mut Limits, u64),
}

const CAPS: [Cap; 6] = [
    Cap {
        name: "mesh-vertices",
        env: "PLENOSIM_MAX_MESH_VERTICES",
        get: |l| l.mesh_vertices,
        set: |l, v| l.mesh_vertices = v,
    },
    Cap {
        name: "mesh-triangles",
        env: "PLENOSIM_MAX_MESH_TRIANGLES",
        get: |l| l.mesh_triangles,
        set: |l, v| l.mesh_triangles = v,
    },
    Cap {
        name: "texture-pixels",
        env: "PLENOSIM_MAX_TEXTURE_PIXELS",
        get: |l| l.texture_pixels,
        set: |l, v| l.texture_pixels = v,
    },
    Cap {
        name: "spp",
        env: "PLENOSIM_MAX_SPP",
        get: |l| l.spp,
        set: |l, v| l.spp = v,
    },
    Cap {
        name: "sensor-pixels",
        env: "PLENOSIM_MAX_SENSOR_PIXELS",
        get: |l| l.sensor_pixels,
        set: |l, v| l.sensor_pixels = v,
    },
    Cap {
        name: "file-bytes",
        env: "PLENOSIM_MAX_FILE_BYTES",
        get: |l| l.file_bytes,
        set: |l, v| l.file_bytes = v,
    },
];

/// A value over a cap, or a malformed cap setting.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LimitError {
    /// `what` needs `value`, more than the cap `name` allows.
    #[error("{what}: {value} exceeds the {name} cap of {max}; raise it with `--limit {name}=N` or the environment variable {env}=N")]
    Exceeded {
        /// What was being read or allocated.
        what: String,
        /// The amount asked for.
        value: u64,
        /// The cap's name (as in `--limit NAME=N`).
        name: &'static str,
        /// The cap's value.
        max: u64,
        /// The environment variable that sets it.
        env: &'static str,
    },
    /// A `--limit` or environment setting that cannot be read.
    #[error("limit setting {setting:?}: {reason}")]
    Setting {
        /// The setting as given.
        setting: String,
        /// Why it is unusable.
        reason: String,
    },
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            mesh_vertices: 50_000_000,
            mesh_triangles: 50_000_000,
            texture_pixels: 16384 * 16384,
            spp: 1 << 20,
            sensor_pixels: 16384 * 16384,
            file_bytes: 64 << 20,
        }
    }
}

fn parse_count(setting: &str, value: &str) -> Result<u64, LimitError> {
    let bad = |reason: &str| LimitError::Setting {
        setting: setting.to_string(),
        reason: reason.to_string(),
    };
    let v = value.trim().replace('_', "");
    // Plain integers, or 1e9-style numbers that are whole.
    let n = v.parse::<u64>().or_else(|_| {
        v.parse::<f64>()
            .ok()
            .filter(|f| f.is_finite() && *f >= 0.0 && f.fract() == 0.0 && *f <= u64::MAX as f64)
            .map(|f| f as u64)
            .ok_or_else(|| bad("not a non-negative whole number"))
    })?;
    if n == 0 {
        return Err(bad("a cap of 0 would refuse every input"));
    }
    Ok(n)
}

impl Limits {
    /// The defaults overridden by the `PLENOSIM_MAX_*` environment variables that are set.
    pub fn from_env() -> Result<Self, LimitError> {
        let mut l = Limits::default();
        for cap in &CAPS {
            if let Ok(v) = std::env::var(cap.env) {
                (cap.set)(&mut l, parse_count(&format!("{}={v}", cap.env), &v)?);
            }
        }
        Ok(l)
    }

    /// Applies one `NAME=N` setting (as given to `--limit`), e.g. `mesh-triangles=200000000`.
    pub fn apply(&mut self, setting: &str) -> Result<(), LimitError> {
        let (name, value) = setting.split_once('=').ok_or_else(|| LimitError::Setting {
            setting: setting.to_string(),
            reason: "expected NAME=N".into(),
        })?;
        let cap =
            CAPS.iter()
                .find(|c| c.name == name.trim())
                .ok_or_else(|| LimitError::Setting {
                    setting: setting.to_string(),
                    reason: format!(
                        "unknown cap (known: {})",
                        CAPS.iter().map(|c| c.name).collect::<Vec<_>>().join(", ")
                    ),
                })?;
        (cap.set)(self, parse_count(setting, value)?);
        Ok(())
    }

    fn check(
        &self,
        name: &'static str,
        what: impl FnOnce() -> String,
        value: u64,
    ) -> Result<(), LimitError> {
        let cap = CAPS.iter().find(|c| c.name == name).expect("known cap");
        let max = (cap.get)(self);
        if value > max {
            return Err(LimitError::Exceeded {
                what: what(),
                value,
                name,
                max,
                env: cap.env,
            });
        }
        Ok(())
    }

    /// Checks a mesh's vertex count.
    pub fn check_mesh_vertices(
        &self,
        what: impl FnOnce() -> String,
        n: u64,
    ) -> Result<(), LimitError> {
        self.check("mesh-vertices", what, n)
    }

    /// Checks a mesh's triangle count.
    pub fn check_mesh_triangles(
        &self,
        what: impl FnOnce() -> String,
        n: u64,
    ) -> Result<(), LimitError> {
        self.check("mesh-triangles", what, n)
    }

    /// Checks a texture's size (the product is computed without overflow).
    pub fn check_texture(
        &self,
        what: impl FnOnce() -> String,
        width: u64,
        height: u64,
    ) -> Result<(), LimitError> {
        self.check("texture-pixels", what, width.saturating_mul(height))
    }

    /// Checks a sample count per pixel.
    pub fn check_spp(&self, what: impl FnOnce() -> String, spp: u64) -> Result<(), LimitError> {
        self.check("spp", what, spp)
    }

    /// Checks a sensor's (rendered image's) size.
    pub fn check_sensor(
        &self,
        what: impl FnOnce() -> String,
        width: u64,
        height: u64,
    ) -> Result<(), LimitError> {
        self.check("sensor-pixels", what, width.saturating_mul(height))
    }

    /// Checks the size of a text file to be read whole.
    pub fn check_file_bytes(
        &self,
        what: impl FnOnce() -> String,
        n: u64,
    ) -> Result<(), LimitError> {
        self.check("file-bytes", what, n)
    }
}

static GLOBAL: RwLock<Option<Limits>> = RwLock::new(None);

/// Sets the limits used by the path-based loaders from now on (the CLI's `--limit` flags).
pub fn set_global(limits: Limits) {
    *GLOBAL.write().unwrap_or_else(|e| e.into_inner()) = Some(limits);
}

/// The limits in force: those given to [`set_global`], else [`Limits::from_env`] (an unreadable
/// environment setting falls back to the default of that cap; the CLI reports it at start-up).
pub fn current() -> Limits {
    if let Some(l) = *GLOBAL.read().unwrap_or_else(|e| e.into_inner()) {
        return l;
    }
    let mut l = Limits::default();
    for cap in &CAPS {
        if let Ok(v) = std::env::var(cap.env) {
            if let Ok(n) = parse_count(cap.env, &v) {
                (cap.set)(&mut l, n);
            }
        }
    }
    l
}

/// Reads a whole text file under the `file-bytes` cap. Only regular files are read (a device such
/// as `/dev/zero` never ends); the cap is checked on the file's size and again while reading.
pub fn read_text_capped(path: &std::path::Path, limits: &Limits) -> std::io::Result<String> {
    use std::io::Read;
    let f = std::fs::File::open(path)?;
    let too_big = |n: u64| {
        let e = limits
            .check_file_bytes(|| format!("file {}", path.display()), n)
            .expect_err("over the cap");
        std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string())
    };
    let meta = f.metadata()?;
    if !meta.is_file() {
        // A device, FIFO or terminal may never end (or block): only regular files are inputs.
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} is not a regular file", path.display()),
        ));
    }
    let meta_len = meta.len();
    if meta_len > limits.file_bytes {
        return Err(too_big(meta_len));
    }
    let mut bytes = Vec::new();
    f.take(limits.file_bytes + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limits.file_bytes {
        return Err(too_big(bytes.len() as u64));
    }
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_parse_and_errors_name_the_cap() {
        let mut l = Limits::default();
        l.apply("mesh-triangles=1e9").unwrap();
        assert_eq!(l.mesh_triangles, 1_000_000_000);
        l.apply("spp=1_000").unwrap();
        assert_eq!(l.spp, 1000);
        assert!(l.apply("spp=0").is_err());
        assert!(l.apply("spp=-3").is_err());
        assert!(l
            .apply("nope=3")
            .unwrap_err()
            .to_string()
            .contains("known: mesh-vertices"));
        assert!(l.apply("spp").is_err());
        let msg = l
            .check_spp(|| "render".into(), 1001)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("spp cap of 1000"), "{msg}");
        assert!(
            msg.contains("--limit spp=N") && msg.contains("PLENOSIM_MAX_SPP"),
            "{msg}"
        );
        assert!(l.check_texture(|| "t".into(), u64::MAX, u64::MAX).is_err());
        assert!(l.check_texture(|| "t".into(), 16384, 16384).is_ok());
    }

    #[test]
    fn capped_reads_stop_at_the_cap() {
        let l = Limits {
            file_bytes: 16,
            ..Limits::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.toml");
        std::fs::write(&p, [b'a'; 17]).unwrap();
        let msg = read_text_capped(&p, &l).unwrap_err().to_string();
        assert!(msg.contains("file-bytes cap of 16"), "{msg}");
        std::fs::write(&p, b"name = 1").unwrap();
        assert_eq!(read_text_capped(&p, &l).unwrap(), "name = 1");
        // /dev/zero never ends: refused as not a regular file.
        if std::path::Path::new("/dev/zero").exists() {
            let e = read_text_capped(std::path::Path::new("/dev/zero"), &l).unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
    }
}
