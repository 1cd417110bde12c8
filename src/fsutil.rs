//! File helpers shared by every layer: outputs are written whole or not at all.
use std::io::Write;
use std::path::{Path, PathBuf};

/// `path` with `suffix` appended to its file name (`raw.exr` + `.json` → `raw.exr.json`).
pub fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(suffix);
    path.with_file_name(name)
}

/// The temporary sibling that [`write_atomic`] writes before renaming: `NAME.partial`.
pub fn partial_path(path: &Path) -> PathBuf {
    with_suffix(path, ".partial")
}

/// Writes `bytes` to `path` atomically: a temporary sibling is written and synced, then renamed over
/// `path`. On any failure the temporary file is removed and `path` is untouched, so a crash or a full
/// disk never leaves a truncated file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = partial_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_whole_files_and_leaves_nothing_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        write_atomic(&p, b"hello").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"hello");
        assert!(!partial_path(&p).exists());
        // A directory that does not exist: an error, and no file appears.
        let q = dir.path().join("missing").join("b.bin");
        assert!(write_atomic(&q, b"x").is_err());
        assert!(!q.exists() && !partial_path(&q).exists());
        assert_eq!(
            with_suffix(Path::new("/x/raw.exr"), ".json"),
            PathBuf::from("/x/raw.exr.json")
        );
    }
}
