//! Finding the ONNX Runtime library and loading it, once per process.
//!
//! The `ort` crate is built with `load-dynamic`: nothing is downloaded or
//! linked at build time, and the shared library is opened when the first
//! scorer is made. The one that pip's `onnxruntime` wheel ships is the
//! usual source (`onnxruntime/capi/libonnxruntime.so.*`), which is also
//! what the Python package runs, so both score with the same code.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ort::environment::Environment;

use crate::error::{Error, Result};

/// Environment variable naming the ONNX Runtime shared library (the `ort`
/// crate's own convention). When set, it is the only place looked at.
pub const ORT_DYLIB_ENV: &str = "ORT_DYLIB_PATH";

/// Oldest ONNX Runtime release the scorer runs with (the C API version the
/// `ort` crate is built against).
pub(super) const MIN_VERSION: &str = "1.17";

/// The library this process loaded and the one environment ONNX Runtime
/// allows per process, once made.
static LOADED: Mutex<Option<(PathBuf, Environment)>> = Mutex::new(None);

#[cfg(target_os = "windows")]
const LIB_PREFIX: &str = "onnxruntime";
#[cfg(not(target_os = "windows"))]
const LIB_PREFIX: &str = "libonnxruntime";

#[cfg(target_os = "windows")]
const LIB_NAME: &str = "onnxruntime.dll";
#[cfg(target_os = "macos")]
const LIB_NAME: &str = "libonnxruntime.dylib";
#[cfg(not(any(target_os = "windows", target_os = "macos")))]
const LIB_NAME: &str = "libonnxruntime.so";

/// Where the ONNX Runtime library is looked for, in order.
///
/// With [`ORT_DYLIB_ENV`] set, just that path. Otherwise the library of a
/// pip-installed `onnxruntime` in the active virtual environment
/// (`VIRTUAL_ENV`), the active conda environment (`CONDA_PREFIX`) and the
/// user's site-packages (`~/.local`), and last the bare library name,
/// which the system's loader resolves (`LD_LIBRARY_PATH`, the linker cache).
pub fn onnxruntime_candidates() -> Vec<PathBuf> {
    if let Some(p) = std::env::var_os(ORT_DYLIB_ENV).filter(|p| !p.is_empty()) {
        return vec![PathBuf::from(p)];
    }
    let mut roots: Vec<PathBuf> = Vec::new();
    for var in ["VIRTUAL_ENV", "CONDA_PREFIX"] {
        if let Some(p) = std::env::var_os(var).filter(|p| !p.is_empty()) {
            roots.push(PathBuf::from(p));
        }
    }
    if let Some(home) = std::env::var_os("HOME").filter(|p| !p.is_empty()) {
        roots.push(PathBuf::from(home).join(".local"));
    }
    let mut out: Vec<PathBuf> = roots.iter().flat_map(|r| site_packages(r)).flat_map(|s| pip_library(&s)).collect();
    out.push(PathBuf::from(LIB_NAME));
    out
}

/// The `site-packages` folders under an environment's prefix.
fn site_packages(prefix: &Path) -> Vec<PathBuf> {
    if cfg!(target_os = "windows") {
        return vec![prefix.join("Lib").join("site-packages")];
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(prefix.join("lib"))
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("python"))
        .map(|e| e.path().join("site-packages"))
        .filter(|p| p.is_dir())
        .collect();
    out.sort();
    out
}

/// The ONNX Runtime library inside a site-packages folder's `onnxruntime`
/// wheel, if there is one (`capi/libonnxruntime.so.1.x.y` on Linux).
fn pip_library(site: &Path) -> Vec<PathBuf> {
    let capi = site.join("onnxruntime").join("capi");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&capi)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            // Not libonnxruntime_providers_shared.so: a plug-in, no API.
            name.starts_with(LIB_PREFIX) && name[LIB_PREFIX.len()..].starts_with('.')
        })
        .collect();
    out.sort();
    out
}

/// Loads ONNX Runtime unless this process already has: from `explicit`
/// when given, else from the first of [`onnxruntime_candidates`] that
/// loads. Returns the environment sessions are made in.
pub(super) fn ensure_loaded(explicit: Option<&Path>) -> Result<Environment> {
    let mut loaded = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((path, env)) = loaded.as_ref() {
        if let Some(want) = explicit.filter(|w| *w != path.as_path()) {
            return Err(Error::Model(format!(
                "ONNX Runtime is already loaded from {}, cannot load {} too (one library per process)",
                path.display(),
                want.display()
            )));
        }
        return Ok(env.clone());
    }
    let candidates = match explicit {
        Some(p) => vec![p.to_path_buf()],
        None => onnxruntime_candidates(),
    };
    let mut tried = Vec::new();
    for path in candidates {
        // A bare name goes to the system's loader; a path must exist.
        if path.components().count() > 1 && !path.exists() {
            tried.push(format!("{} (no such file)", path.display()));
            continue;
        }
        match ort::init_from(&path) {
            Ok(builder) => {
                let env = builder.with_name("ptseg-rs").build().map_err(|e| {
                    Error::Model(format!(
                        "cannot set up ONNX Runtime from {}: {e} (ONNX Runtime allows one environment per \
                         process; another part of the program may have made it)",
                        path.display()
                    ))
                })?;
                *loaded = Some((path, env.clone()));
                return Ok(env);
            }
            Err(e) => tried.push(format!("{} ({e})", path.display())),
        }
    }
    Err(Error::Model(format!(
        "cannot load the ONNX Runtime library (version {MIN_VERSION} or later): tried {}. \
         Install it (`pip install onnxruntime` ships one), activate the virtual environment that holds it, or set {ORT_DYLIB_ENV} to the library's path, e.g. \
         `export {ORT_DYLIB_ENV}=$(python3 -c \"import onnxruntime, pathlib; \
         print(next((pathlib.Path(onnxruntime.__file__).parent / 'capi').glob('{LIB_PREFIX}.*')))\")`",
        tried.join("; ")
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_library_of_a_pip_wheel() {
        let dir = std::env::temp_dir().join(format!("ptseg-ort-{}", std::process::id()));
        let capi = dir.join("lib/python3.11/site-packages/onnxruntime/capi");
        std::fs::create_dir_all(&capi).unwrap();
        let lib = capi.join(format!("{LIB_PREFIX}.so.1.32.0"));
        std::fs::write(&lib, b"").unwrap();
        std::fs::write(capi.join(format!("{LIB_PREFIX}_providers_shared.so")), b"").unwrap();
        let sites = site_packages(&dir);
        if !cfg!(target_os = "windows") {
            assert_eq!(sites.len(), 1);
            assert_eq!(pip_library(&sites[0]), vec![lib]);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
