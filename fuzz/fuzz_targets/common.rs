//! Shared by the targets (included with `#[path]`): a per-process scratch folder, and the check
//! that an error names its file.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A scratch folder for this fuzzing process (removed by the OS's temp cleaning; one per pid).
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("radar-ogm-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("scratch folder");
        d
    })
}

/// Write `bytes` to `name` in the scratch folder.
pub fn file(name: &str, bytes: &[u8]) -> PathBuf {
    let p = scratch().join(name);
    std::fs::write(&p, bytes).expect("write scratch file");
    p
}

/// An error message must name the file it is about (and not be raw library wording).
pub fn assert_names(message: &str, path: &Path) {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    assert!(message.contains(name), "the error does not name {name}: {message}");
    for raw in ["NDIM = Some", "failed to fill whole buffer"] {
        assert!(!message.contains(raw), "raw library wording in: {message}");
    }
}
