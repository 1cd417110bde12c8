//! Pre-rendered measurement images of one setup: the white image and the star at each target
//! distance, rendered one per process (a `reproduce --slurm` array task, `reproduce --image
//! SETUP:K`) and picked up by [`super::measure::measure_setup_with`] instead of rendering them
//! again.
//!
//! Image K of a setup's measurement: K = 0 is the white image, K = q + 1 the star at the q-th
//! target distance (ascending). The directory is named by the same key as the measurement's cache
//! entry, so images of other settings are never mixed in; once the measurement is cached the
//! directory is removed.
//!
//! **File format** (`K.f32`, written atomically through [`crate::fsutil`]): the 8 bytes
//! `PLSIMG1\n`, then width, height and channels as u64 little-endian, then `channels · height ·
//! width` f32 little-endian samples (the [`PlanarImage`] data as it is). The renders are
//! deterministic (seeded per image), so a loaded image is the one the measurement would render.
use std::path::{Path, PathBuf};

use super::report;
use super::setups::{invalid, HarnessError};
use crate::lightfield::PlanarImage;

const MAGIC: &[u8; 8] = b"PLSIMG1\n";

/// The pre-rendered images of one setup's measurement (see the module docs).
#[derive(Debug, Clone)]
pub struct ImageCache {
    dir: PathBuf,
}

impl ImageCache {
    /// The images in `dir` (created when the first is stored).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file of image `k`.
    pub fn path(&self, k: usize) -> PathBuf {
        self.dir.join(format!("{k}.f32"))
    }

    /// Whether image `k` is there.
    pub fn has(&self, k: usize) -> bool {
        self.path(k).is_file()
    }

    /// Image `k`, or `None` if it has not been rendered. A file that is there but not a whole
    /// image of this format is an error naming the file.
    pub fn load(&self, k: usize) -> Result<Option<PlanarImage>, HarnessError> {
        let path = self.path(k);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => {
                return Err(super::ExperimentError::Io { path, source }.into());
            }
        };
        let bad = |reason: String| invalid(path.display().to_string(), reason);
        if bytes.len() < 32 || &bytes[..8] != MAGIC {
            return Err(bad(
                "not a plenosim measurement image (no PLSIMG1 header)".into()
            ));
        }
        let word = |i: usize| {
            let mut w = [0u8; 8];
            w.copy_from_slice(&bytes[8 + 8 * i..16 + 8 * i]);
            u64::from_le_bytes(w)
        };
        let (width, height, channels) = (word(0), word(1), word(2));
        let n = width
            .checked_mul(height)
            .and_then(|v| v.checked_mul(channels))
            .and_then(|v| usize::try_from(v).ok())
            .ok_or_else(|| bad(format!("size {width} × {height} × {channels} overflows")))?;
        if bytes.len() - 32 != n * 4 {
            return Err(bad(format!(
                "{} bytes of samples for {width} × {height} px × {channels} channels (want {})",
                bytes.len() - 32,
                n * 4
            )));
        }
        let data = bytes[32..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok(Some(PlanarImage {
            width: width as usize,
            height: height as usize,
            channels: channels as usize,
            data,
        }))
    }

    /// Stores image `k` (atomically).
    pub fn store(&self, k: usize, img: &PlanarImage) -> Result<(), HarnessError> {
        report::ensure_dir(&self.dir)?;
        let mut bytes = Vec::with_capacity(32 + 4 * img.data.len());
        bytes.extend_from_slice(MAGIC);
        for v in [img.width, img.height, img.channels] {
            bytes.extend_from_slice(&(v as u64).to_le_bytes());
        }
        for v in &img.data {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        report::write_atomic(&self.path(k), &bytes)?;
        Ok(())
    }

    /// Removes the directory and its images (when the measurement they feed is cached).
    pub fn remove(&self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
