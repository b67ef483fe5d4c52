//! Finding and loading the ONNX Runtime shared library (DESIGN.md §6), and session options.
//!
//! `ort` is built with `load-dynamic`: nothing is linked or downloaded at build time, the
//! library is `dlopen`ed on first use. Discovery order:
//!
//! 1. `ORT_DYLIB_PATH`, when set and non-empty (then only that path is tried);
//! 2. the project-local virtual environment that `./scripts/setup-python.sh` creates:
//!    `.venv/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.1.31.1`, looked up
//!    under the current directory and under the workspace root this crate was built in;
//! 3. the `onnxruntime` package of `python3` (its directory as `python3` reports it, `capi/`
//!    below it).
//!
//! The library is loaded once per process through [`ort::init_from`]; the outcome (an
//! environment or the error) is remembered, so a missing library is reported the same way on
//! every call and `ort` never gets to load a library by itself (its fallback would panic).
//! A library whose version is not 1.31.x is refused: the project pins `onnxruntime==1.31.1`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use crate::error::{OnnxError, Result};

/// The ONNX Runtime version the project pins (PyPI `onnxruntime==1.31.1`).
pub const ONNXRUNTIME_VERSION: &str = "1.31.1";
/// The pinned minor version; a library with another minor version is refused.
const PINNED_MINOR: &str = "1.31";
/// The file name of the shared library inside the wheel.
pub const LIBRARY_FILE: &str = "libonnxruntime.so.1.31.1";

/// The process-wide ONNX Runtime environment, or why there is none.
static ENVIRONMENT: OnceLock<std::result::Result<Loaded, (String, String)>> = OnceLock::new();

struct Loaded {
    environment: ort::environment::Environment,
    path: PathBuf,
}

/// Candidate library paths in discovery order, each with where it came from.
pub fn candidate_paths() -> Vec<(String, PathBuf)> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH").filter(|p| !p.is_empty()) {
        return vec![("ORT_DYLIB_PATH".into(), PathBuf::from(p))];
    }
    let mut out = Vec::new();
    let mut roots = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        roots.push(cwd);
    }
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if let Ok(w) = workspace.canonicalize() {
        if !roots.contains(&w) {
            roots.push(w);
        }
    }
    for root in roots {
        let lib = root.join(".venv/lib");
        let mut found = false;
        if let Ok(entries) = std::fs::read_dir(&lib) {
            let mut dirs: Vec<PathBuf> = entries
                .filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("python3")))
                .collect();
            dirs.sort();
            for d in dirs {
                let candidate = d.join("site-packages/onnxruntime/capi").join(LIBRARY_FILE);
                if candidate.exists() {
                    out.push((format!("project .venv ({})", root.display()), candidate));
                    found = true;
                }
            }
        }
        if !found {
            out.push((
                format!("project .venv ({})", root.display()),
                lib.join("python3*/site-packages/onnxruntime/capi").join(LIBRARY_FILE),
            ));
        }
    }
    match python_onnxruntime_dir() {
        Ok(dir) => out.push(("python3's onnxruntime".into(), dir.join("capi").join(LIBRARY_FILE))),
        Err(why) => out.push((format!("python3's onnxruntime ({why})"), PathBuf::new())),
    }
    out
}

fn python_onnxruntime_dir() -> std::result::Result<PathBuf, String> {
    let output = std::process::Command::new("python3")
        .args(["-c", "import onnxruntime, os; print(os.path.dirname(onnxruntime.__file__))"])
        .stderr(std::process::Stdio::null())
        .output()
        .map_err(|e| format!("cannot run python3: {e}"))?;
    if !output.status.success() {
        return Err("python3 has no onnxruntime package".into());
    }
    let text = String::from_utf8_lossy(&output.stdout).trim().to_string();
    if text.is_empty() {
        return Err("python3 printed no directory".into());
    }
    Ok(PathBuf::from(text))
}

/// Open the library on its own, ask it for its version (`OrtGetApiBase()->GetVersionString()`)
/// and close it again, before `ort` loads it for good: a library of another version is refused
/// without ever being handed to `ort` (which accepts any version ≥ its minimum API).
fn probe_version(path: &Path) -> std::result::Result<String, String> {
    // SAFETY: loading a shared library runs its initialisers; the candidates are ONNX Runtime
    // libraries the user pointed us to (or that the set-up installed). `OrtGetApiBase` has the
    // signature of `ort_sys::OrtApiBase`'s getter in every ONNX Runtime release, and the returned
    // version string is static, NUL-terminated and copied before the library is closed.
    unsafe {
        let lib = libloading::Library::new(path).map_err(|e| format!("cannot load {}: {e}", path.display()))?;
        let getter: libloading::Symbol<'_, unsafe extern "system" fn() -> *const ort::sys::OrtApiBase> = lib
            .get(b"OrtGetApiBase")
            .map_err(|_| format!("{} does not export OrtGetApiBase: not ONNX Runtime", path.display()))?;
        let base = getter();
        if base.is_null() {
            return Err(format!("{}: OrtGetApiBase returned null", path.display()));
        }
        let version = ((*base).GetVersionString)();
        if version.is_null() {
            return Err(format!("{}: GetVersionString returned null", path.display()));
        }
        Ok(std::ffi::CStr::from_ptr(version).to_string_lossy().into_owned())
    }
}

/// The version embedded in a file name `libonnxruntime.so.X.Y.Z`, if any.
fn version_in_file_name(path: &Path) -> Option<String> {
    let name = path.file_name()?.to_str()?;
    let v = name.strip_prefix("libonnxruntime.so.")?;
    (!v.is_empty()).then(|| v.to_string())
}

fn load() -> std::result::Result<Loaded, (String, String)> {
    let candidates = candidate_paths();
    let mut tried = Vec::new();
    let mut last_reason = String::from("no candidate library found");
    for (origin, path) in candidates {
        if path.as_os_str().is_empty() {
            tried.push(origin);
            continue;
        }
        if !path.is_file() {
            tried.push(format!("{} [{origin}]: not found", path.display()));
            last_reason = format!("{} does not exist", path.display());
            continue;
        }
        if let Some(v) = version_in_file_name(&path) {
            if !v.starts_with(&format!("{PINNED_MINOR}.")) && v != PINNED_MINOR {
                tried.push(format!("{} [{origin}]: version {v}", path.display()));
                last_reason = format!("{} is ONNX Runtime {v}, the project pins {ONNXRUNTIME_VERSION}", path.display());
                continue;
            }
        }
        let path = path.canonicalize().unwrap_or(path);
        match probe_version(&path) {
            Ok(v) if v.starts_with(&format!("{PINNED_MINOR}.")) => {}
            Ok(v) => {
                tried.push(format!("{} [{origin}]: ONNX Runtime {v}", path.display()));
                last_reason = format!("{} is ONNX Runtime {v}, the project pins {ONNXRUNTIME_VERSION}", path.display());
                continue;
            }
            Err(e) => {
                tried.push(format!("{} [{origin}]: {e}", path.display()));
                last_reason = e;
                continue;
            }
        }
        // ort's loader only returns errors, but guard against a panic anyway: it must never
        // cross into the caller.
        let attempt = std::panic::catch_unwind(|| -> std::result::Result<ort::environment::Environment, String> {
            let builder = ort::init_from(&path).map_err(|e| e.to_string())?;
            let pool = ort::environment::GlobalThreadPoolOptions::default()
                .with_intra_threads(shared_pool_threads())
                .and_then(|o| o.with_inter_threads(1))
                .and_then(|o| o.with_spin_control(true))
                .map_err(|e| e.to_string())?;
            let environment = builder
                .with_name("radar-ogm")
                .with_telemetry(false)
                .with_global_thread_pool(pool)
                .build()
                .map_err(|e| e.to_string())?;
            Ok(environment)
        });
        match attempt {
            Ok(Ok(environment)) => {
                log::info!("radar-ogm-onnx: ONNX Runtime loaded from {} [{origin}]", path.display());
                return Ok(Loaded { environment, path });
            }
            Ok(Err(e)) => {
                tried.push(format!("{} [{origin}]: {e}", path.display()));
                // A library that was opened but refused (e.g. too old) cannot be replaced in this
                // process; report it.
                return Err((e, tried.join("; ")));
            }
            Err(_) => {
                tried.push(format!("{} [{origin}]: ort panicked while loading", path.display()));
                return Err(("ort panicked while loading the library".into(), tried.join("; ")));
            }
        }
    }
    Err((last_reason, tried.join("; ")))
}

/// The environment variable that sizes the process-wide shared intra-op pool
/// ([`ThreadPool::Shared`]); unset, empty or `0` means ONNX Runtime's default (one thread per
/// physical core).
pub const SHARED_THREADS_ENV: &str = "RADAR_OGM_ORT_SHARED_THREADS";

/// Intra-op threads of the shared pool, from [`SHARED_THREADS_ENV`] (0 = ONNX Runtime's default).
/// A value that is not a number up to [`MAX_THREADS`] is ignored with a warning.
pub fn shared_pool_threads() -> usize {
    match std::env::var(SHARED_THREADS_ENV) {
        Ok(v) if !v.trim().is_empty() => match v.trim().parse::<usize>() {
            Ok(n) if n <= MAX_THREADS => n,
            _ => {
                log::warn!("{SHARED_THREADS_ENV}={v:?} is not a thread count 0..={MAX_THREADS}; using the default");
                0
            }
        },
        _ => 0,
    }
}

/// The process-wide ONNX Runtime environment, loading the library on first use.
///
/// Errors with [`OnnxError::RuntimeUnavailable`] (naming `./scripts/setup-python.sh`) when no
/// candidate works; the outcome is cached for the life of the process.
pub fn environment() -> Result<&'static ort::environment::Environment> {
    match ENVIRONMENT.get_or_init(load) {
        Ok(l) => Ok(&l.environment),
        Err((reason, tried)) => Err(OnnxError::RuntimeUnavailable { reason: reason.clone(), tried: tried.clone() }),
    }
}

/// Whether ONNX Runtime can be loaded in this process (loads it on first call).
pub fn is_available() -> bool {
    environment().is_ok()
}

/// The path ONNX Runtime was loaded from, if it was.
pub fn loaded_library() -> Option<&'static Path> {
    match ENVIRONMENT.get() {
        Some(Ok(l)) => Some(&l.path),
        _ => None,
    }
}

/// Graph optimisation level (ONNX Runtime's `GraphOptimizationLevel`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OptimizationLevel {
    /// No graph optimisation.
    Disable,
    /// Basic: constant folding, redundant-node elimination.
    Basic,
    /// Extended: basic plus node fusions.
    Extended,
    /// Everything, layout optimisations included (ONNX Runtime's default).
    #[default]
    All,
}

impl OptimizationLevel {
    fn to_ort(self) -> ort::session::builder::GraphOptimizationLevel {
        use ort::session::builder::GraphOptimizationLevel as L;
        match self {
            OptimizationLevel::Disable => L::Disable,
            OptimizationLevel::Basic => L::Level1,
            OptimizationLevel::Extended => L::Level2,
            OptimizationLevel::All => L::All,
        }
    }
}

/// An execution provider. CPU always works; CUDA and TensorRT need this crate's `cuda` /
/// `tensorrt` features **and** a libonnxruntime built with them (PyPI's `onnxruntime-gpu`, not
/// the CPU wheel the project pins). Providers are tried in the order given; ONNX Runtime falls
/// back to CPU for what they cannot run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExecutionProvider {
    /// ONNX Runtime's CPU provider.
    Cpu,
    /// NVIDIA CUDA (feature `cuda`).
    Cuda,
    /// NVIDIA TensorRT (feature `tensorrt`).
    Tensorrt,
}

/// Session options shared by every model of an estimator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SessionParams {
    /// Intra-op threads (0 = ONNX Runtime's default: one per physical core).
    pub intra_threads: usize,
    /// Graph optimisation level.
    pub optimization: OptimizationLevel,
    /// Execution providers in order of preference (default: CPU only).
    pub execution_providers: Vec<ExecutionProvider>,
    /// Let idle intra-op threads spin before blocking (ONNX Runtime's default, `true`). Turn it
    /// off when several sessions run back to back on few cores (the temporal estimator's
    /// encoder and head): a finished session's spinning threads otherwise steal the next
    /// one's cores.
    pub intra_spinning: bool,
    /// Whose intra-op threads run the session: its own pool (default; sized by
    /// `intra_threads`, spinning per `intra_spinning`) or the process-wide shared pool (sized
    /// by [`SHARED_THREADS_ENV`], spinning on; `intra_threads` must then be 0 and
    /// `intra_spinning` is not used). Sessions that run back to back — the temporal
    /// estimator's encoder and head — share threads without stealing each other's cores.
    pub thread_pool: ThreadPool,
}

/// Which intra-op thread pool a session uses (see [`SessionParams::thread_pool`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThreadPool {
    /// The session's own pool.
    #[default]
    Own,
    /// The process-wide pool shared by every session that asks for it.
    Shared,
}

impl Default for SessionParams {
    fn default() -> Self {
        SessionParams {
            intra_threads: 0,
            optimization: OptimizationLevel::All,
            execution_providers: vec![ExecutionProvider::Cpu],
            intra_spinning: true,
            thread_pool: ThreadPool::Own,
        }
    }
}

/// Largest intra-op thread count accepted.
pub const MAX_THREADS: usize = 1024;

impl SessionParams {
    /// Check the options (thread count bounded; a GPU provider needs its crate feature).
    pub fn validate(&self, prefix: &str) -> Result<()> {
        if self.intra_threads > MAX_THREADS {
            return Err(OnnxError::params(
                format!("{prefix}.intra_threads"),
                format!("{} exceeds {MAX_THREADS}", self.intra_threads),
            ));
        }
        if self.thread_pool == ThreadPool::Shared && self.intra_threads != 0 {
            return Err(OnnxError::params(
                format!("{prefix}.intra_threads"),
                format!(
                    "{} with `thread_pool: shared`: the shared pool is sized by {SHARED_THREADS_ENV}; \
                     set intra_threads to 0 or use `thread_pool: own`",
                    self.intra_threads
                ),
            ));
        }
        for ep in &self.execution_providers {
            match ep {
                ExecutionProvider::Cpu => {}
                ExecutionProvider::Cuda if !cfg!(feature = "cuda") => {
                    return Err(OnnxError::params(
                        format!("{prefix}.execution_providers"),
                        "`cuda` needs radar-ogm-onnx built with the `cuda` feature",
                    ))
                }
                ExecutionProvider::Tensorrt if !cfg!(feature = "tensorrt") => {
                    return Err(OnnxError::params(
                        format!("{prefix}.execution_providers"),
                        "`tensorrt` needs radar-ogm-onnx built with the `tensorrt` feature",
                    ))
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Open a session on `path` with these options.
    pub(crate) fn open(&self, path: &Path) -> Result<ort::session::Session> {
        let environment = environment()?;
        let fail = |action: &str, message: String| OnnxError::Runtime {
            action: action.into(),
            path: path.to_path_buf(),
            message,
        };
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> Result<ort::session::Session> {
            let mut builder =
                ort::session::Session::builder(environment).map_err(|e| fail("create a session for", e.to_string()))?;
            builder = builder
                .with_optimization_level(self.optimization.to_ort())
                .map_err(|e| fail("set the optimisation level for", e.to_string()))?;
            if self.thread_pool == ThreadPool::Own {
                builder = builder
                    .with_independent_thread_pool()
                    .map_err(|e| fail("give its own thread pool to", e.to_string()))?;
            }
            if self.thread_pool == ThreadPool::Own && self.intra_threads > 0 {
                builder = builder
                    .with_intra_threads(self.intra_threads)
                    .map_err(|e| fail("set intra-op threads for", e.to_string()))?;
            }
            if self.thread_pool == ThreadPool::Own && !self.intra_spinning {
                builder = builder
                    .with_intra_op_spinning(false)
                    .map_err(|e| fail("disable intra-op spinning for", e.to_string()))?;
            }
            builder = builder
                .with_execution_providers(self.dispatch())
                .map_err(|e| fail("register execution providers for", e.to_string()))?;
            builder.commit_from_file(path).map_err(|e| fail("load model", e.to_string()))
        }));
        result.unwrap_or_else(|_| Err(fail("load model", "ort panicked".into())))
    }

    fn dispatch(&self) -> Vec<ort::ep::ExecutionProviderDispatch> {
        let mut out = Vec::new();
        for ep in &self.execution_providers {
            match ep {
                ExecutionProvider::Cpu => out.push(ort::ep::CPU::default().build()),
                #[cfg(feature = "cuda")]
                ExecutionProvider::Cuda => out.push(ort::ep::CUDA::default().build()),
                #[cfg(feature = "tensorrt")]
                ExecutionProvider::Tensorrt => out.push(ort::ep::TensorRT::default().build()),
                #[allow(unreachable_patterns)]
                _ => {}
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_pool_refuses_a_session_thread_count() {
        let ok = SessionParams { thread_pool: ThreadPool::Shared, ..SessionParams::default() };
        assert!(ok.validate("temporal.session").is_ok());
        let bad = SessionParams { thread_pool: ThreadPool::Shared, intra_threads: 2, ..SessionParams::default() };
        let msg = bad.validate("temporal.session").unwrap_err().to_string();
        assert!(msg.contains("temporal.session.intra_threads") && msg.contains(SHARED_THREADS_ENV), "{msg}");
        let own = SessionParams { intra_threads: 2, ..SessionParams::default() };
        assert!(own.validate("first-return.session").is_ok());
    }

    #[test]
    fn thread_pool_serde_names() {
        let p: SessionParams = serde_json::from_str(r#"{"thread_pool": "shared"}"#).unwrap();
        assert_eq!(p.thread_pool, ThreadPool::Shared);
        assert!(serde_json::from_str::<SessionParams>(r#"{"thread_pool": "global"}"#).is_err());
    }
}
