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

/// `target` expressed relative to directory `base`, both made absolute first (against the current
/// directory); `target` itself, absolute, when they share no prefix. How a file that names another
/// (a camera file its lens) records it, since such paths resolve against the naming file's directory.
pub fn relative_to(target: &Path, base: &Path) -> std::io::Result<PathBuf> {
    let t = std::path::absolute(target)?;
    let b = std::path::absolute(base)?;
    let (tc, bc): (Vec<_>, Vec<_>) = (t.components().collect(), b.components().collect());
    let common = tc.iter().zip(&bc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return Ok(t);
    }
    let mut out = PathBuf::new();
    for _ in common..bc.len() {
        out.push("..");
    }
    for c in &tc[common..] {
        out.push(c);
    }
    Ok(out)
}

/// The temporary sibling that [`write_atomic`] writes before renaming: `NAME.partial`.
pub fn partial_path(path: &Path) -> PathBuf {
    with_suffix(path, ".partial")
}

/// Writes `bytes` to `path` atomically: a temporary sibling is written and synced, then renamed over
/// `path`. On any failure the temporary file is removed and `path` is untouched, so a crash or a full
/// disk never leaves a truncated file under the final name.
///
/// An existing `path` that is not a regular file (a device such as `/dev/full`, a directory, a
/// FIFO) is refused: renaming over it would replace it. A stale temporary file (or a symlink in its
/// place) from an earlier crash is removed first, and the temporary file is created anew, never
/// opened through a link.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Ok(meta) = std::fs::symlink_metadata(path) {
        let regular = meta.file_type().is_file()
            || (meta.file_type().is_symlink()
                && std::fs::metadata(path).is_ok_and(|m| m.file_type().is_file()));
        if !regular {
            return Err(std::io::Error::other(format!(
                "{} exists and is not a regular file; refusing to replace it",
                path.display()
            )));
        }
    }
    let tmp = partial_path(path);
    match std::fs::remove_file(&tmp) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Checks, before hours of work, that [`write_atomic`] can later write `path`: an existing `path`
/// must be a regular file, and a temporary sibling must be creatable (it is removed again). Fails on
/// a missing or read-only directory or a device target, with the reason.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    if let Ok(meta) = std::fs::metadata(path) {
        if !meta.file_type().is_file() {
            return Err(std::io::Error::other(format!(
                "{} exists and is not a regular file",
                path.display()
            )));
        }
    }
    let tmp = partial_path(path);
    let _ = std::fs::remove_file(&tmp);
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| {
            std::io::Error::new(
                e.kind(),
                format!("cannot create files beside {} ({e})", path.display()),
            )
        })?;
    std::fs::remove_file(&tmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path relative to a directory resolves back to the target from that directory, for
    /// relative and absolute inputs alike.
    #[test]
    fn relative_paths_resolve_back_from_their_base() {
        let cases = [
            ("lenses/a.toml", "demo", "../lenses/a.toml"),
            ("lenses/a.toml", ".", "lenses/a.toml"),
            ("a.toml", "out/deep", "../../a.toml"),
            ("/x/lenses/a.toml", "/x/cams", "../lenses/a.toml"),
        ];
        for (target, base, want) in cases {
            let got = relative_to(Path::new(target), Path::new(base)).unwrap();
            assert_eq!(got, Path::new(want), "{target} from {base}");
            let back = std::path::absolute(Path::new(base).join(&got)).unwrap();
            let back: PathBuf = back.components().fold(PathBuf::new(), |mut p, c| {
                match c {
                    std::path::Component::ParentDir => {
                        p.pop();
                    }
                    c => p.push(c),
                }
                p
            });
            assert_eq!(back, std::path::absolute(target).unwrap());
        }
    }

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
        // A device is not replaced, a stale temporary (even a link to a device) is not followed.
        if Path::new("/dev/full").exists() {
            let e = write_atomic(Path::new("/dev/full"), b"x").unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
            #[cfg(unix)]
            {
                let r = dir.path().join("r.bin");
                std::os::unix::fs::symlink("/dev/full", partial_path(&r)).unwrap();
                write_atomic(&r, b"whole").unwrap();
                assert_eq!(std::fs::read(&r).unwrap(), b"whole");
            }
        }
        assert!(write_atomic(dir.path(), b"x").is_err());
        assert_eq!(
            with_suffix(Path::new("/x/raw.exr"), ".json"),
            PathBuf::from("/x/raw.exr.json")
        );
    }
}
