//! Builds the Embree shim in `ffi/` and generates its Rust bindings.
//!
//! 1. Finds Embree: `PLENOSIM_EMBREE_DIR` (a prefix with `include/` and `lib/`) if set, else
//!    `pkg-config embree4` / `embree3`, else the headers in `/usr/include`, `/usr/local/include`
//!    (and `/opt/homebrew/include`). Embree 4 is preferred when both are present;
//!    `PLENOSIM_EMBREE_VERSION=3` or `=4` forces one.
//! 2. Compiles `ffi/plenosim_embree.c` with `cc` (`-DPLENOSIM_EMBREE4` for Embree 4).
//! 3. Runs bindgen on `ffi/plenosim_embree.h` only (allowlist `pse_*` / `PSE_*`).
//! 4. Links `embree4` or `embree3`.
use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

const INSTALL_HINT: &str = "plenosim needs Embree 3 or 4 and libclang. On Debian/Ubuntu: \
     `sudo apt-get install libembree-dev libclang-dev` \
     (or set PLENOSIM_EMBREE_DIR to an Embree install prefix containing include/embree{3,4}/rtcore.h).";

/// Where one Embree installation lives.
struct Embree {
    major: u32,
    include_dirs: Vec<PathBuf>,
    lib_dirs: Vec<PathBuf>,
    how: String,
}

fn header(dir: &Path, major: u32) -> PathBuf {
    dir.join(format!("embree{major}")).join("rtcore.h")
}

fn wanted_versions() -> Vec<u32> {
    match env::var("PLENOSIM_EMBREE_VERSION").ok().as_deref() {
        Some("3") => vec![3],
        Some("4") => vec![4],
        Some(other) => panic!("PLENOSIM_EMBREE_VERSION must be 3 or 4, got {other:?}"),
        None => vec![4, 3],
    }
}

fn from_prefix(prefix: &Path, versions: &[u32]) -> Option<Embree> {
    let inc = prefix.join("include");
    versions
        .iter()
        .find(|&&m| header(&inc, m).is_file())
        .map(|&m| Embree {
            major: m,
            include_dirs: vec![inc.clone()],
            lib_dirs: vec![prefix.join("lib"), prefix.join("lib64")],
            how: format!("PLENOSIM_EMBREE_DIR={}", prefix.display()),
        })
}

fn from_pkg_config(versions: &[u32]) -> Option<Embree> {
    for &m in versions {
        let name = format!("embree{m}");
        let out = Command::new("pkg-config")
            .args(["--cflags-only-I", "--libs-only-L", &name])
            .output()
            .ok()?;
        if !out.status.success() {
            continue;
        }
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        let mut e = Embree {
            major: m,
            include_dirs: vec![],
            lib_dirs: vec![],
            how: format!("pkg-config {name}"),
        };
        for tok in text.split_whitespace() {
            if let Some(p) = tok.strip_prefix("-I") {
                e.include_dirs.push(PathBuf::from(p));
            } else if let Some(p) = tok.strip_prefix("-L") {
                e.lib_dirs.push(PathBuf::from(p));
            }
        }
        return Some(e);
    }
    None
}

fn from_system_headers(versions: &[u32]) -> Option<Embree> {
    let roots = [
        "/usr/include",
        "/usr/local/include",
        "/opt/homebrew/include",
    ];
    for &m in versions {
        for root in roots {
            let inc = Path::new(root);
            if header(inc, m).is_file() {
                let prefix = inc.parent().unwrap_or(Path::new("/usr"));
                return Some(Embree {
                    major: m,
                    include_dirs: if root == "/usr/include" {
                        vec![]
                    } else {
                        vec![inc.into()]
                    },
                    lib_dirs: if root == "/usr/include" {
                        vec![]
                    } else {
                        vec![prefix.join("lib")]
                    },
                    how: format!("header {}", header(inc, m).display()),
                });
            }
        }
    }
    None
}

fn main() {
    println!("cargo:rerun-if-changed=ffi/plenosim_embree.h");
    println!("cargo:rerun-if-changed=ffi/plenosim_embree.c");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=PLENOSIM_EMBREE_DIR");
    println!("cargo:rerun-if-env-changed=PLENOSIM_EMBREE_VERSION");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");

    let versions = wanted_versions();
    let embree = match env::var_os("PLENOSIM_EMBREE_DIR") {
        Some(dir) => from_prefix(Path::new(&dir), &versions).unwrap_or_else(|| {
            panic!(
                "PLENOSIM_EMBREE_DIR={} has no include/embree4/rtcore.h or include/embree3/rtcore.h. {INSTALL_HINT}",
                Path::new(&dir).display()
            )
        }),
        None => from_pkg_config(&versions)
            .or_else(|| from_system_headers(&versions))
            .unwrap_or_else(|| panic!("Embree not found (tried pkg-config and /usr/include, /usr/local/include). {INSTALL_HINT}")),
    };
    // Shown by `cargo build -vv`; the library reports the version at run time too.
    eprintln!("plenosim: using Embree {} ({})", embree.major, embree.how);
    println!("cargo:rustc-env=PLENOSIM_EMBREE_MAJOR={}", embree.major);

    let mut build = cc::Build::new();
    build
        .file("ffi/plenosim_embree.c")
        .include("ffi")
        .flag_if_supported("-std=c11");
    for d in &embree.include_dirs {
        build.include(d);
    }
    if embree.major == 4 {
        build.define("PLENOSIM_EMBREE4", None);
    }
    build.warnings(true).compile("plenosim_embree");

    for d in &embree.lib_dirs {
        if d.is_dir() {
            println!("cargo:rustc-link-search=native={}", d.display());
        }
    }
    println!("cargo:rustc-link-lib=dylib=embree{}", embree.major);
    println!("cargo:rustc-link-lib=dylib=pthread");

    let builder = bindgen::Builder::default()
        .header("ffi/plenosim_embree.h")
        .allowlist_function("pse_.*")
        .allowlist_type("pse_.*")
        .allowlist_var("PSE_.*")
        .default_enum_style(bindgen::EnumVariation::Consts)
        .layout_tests(true);
    // bindgen panics ("Unable to find libclang") when libclang is missing; turn that into our hint.
    let bindings =
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| builder.generate())) {
            Ok(Ok(b)) => b,
            Ok(Err(e)) => panic!("bindgen failed on ffi/plenosim_embree.h: {e}. {INSTALL_HINT}"),
            Err(_) => panic!("bindgen could not load libclang. {INSTALL_HINT}"),
        };
    let out = PathBuf::from(env::var("OUT_DIR").expect("OUT_DIR is set by cargo"));
    bindings
        .write_to_file(out.join("plenosim_embree_sys.rs"))
        .expect("writing bindings to OUT_DIR");
}
