//! Files that appear complete or not at all.
//!
//! Every file the core writes (`.npy` arrays, `scene.json`, a scene's streamed `cubes.npy`) is
//! written under a temporary name in the destination's folder and renamed onto the destination
//! once it is complete, so a failure half-way (a bad input, a full disk, a killed process)
//! leaves the previous file — or no file — rather than a truncated one. A rename within one
//! folder is atomic on POSIX file systems.
//!
//! The temporary name is `.<file name>.partial-<pid>-<n>`: hidden, and with no `.npy` ending,
//! so no reader that lists a folder's `.npy` files picks it up.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io { path: path.to_path_buf(), source }
}

/// A fresh temporary path beside `dest` (same folder, so renaming it onto `dest` is atomic).
pub fn temp_path(dest: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "file".into());
    dest.with_file_name(format!(".{name}.partial-{}-{n}", std::process::id()))
}

/// A file being written under a temporary name; [`commit`](Self::commit) renames it onto its
/// destination, dropping it uncommitted removes it.
pub struct AtomicFile {
    dest: PathBuf,
    temp: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Start writing `dest` (created under a temporary name beside it).
    pub fn create(dest: impl AsRef<Path>) -> Result<Self> {
        let dest = dest.as_ref().to_path_buf();
        let temp = temp_path(&dest);
        // Errors name the destination: the temporary name means nothing to a user.
        let file = File::create(&temp).map_err(io_err(&dest))?;
        Ok(AtomicFile { dest, temp, writer: Some(BufWriter::with_capacity(1 << 16, file)) })
    }

    /// The destination path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// The buffered writer of the temporary file.
    pub fn writer(&mut self) -> Result<&mut BufWriter<File>> {
        let dest = &self.dest;
        self.writer.as_mut().ok_or_else(|| Error::Format { path: dest.clone(), reason: "already committed".into() })
    }

    /// Write all of `bytes` (errors name the destination).
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<()> {
        let dest = self.dest.clone();
        self.writer()?.write_all(bytes).map_err(io_err(&dest))
    }

    /// Flush and rename the file onto its destination (replacing an existing file).
    pub fn commit(mut self) -> Result<()> {
        let Some(writer) = self.writer.take() else {
            return Ok(());
        };
        let file = writer.into_inner().map_err(|e| Error::Io { path: self.dest.clone(), source: e.into_error() })?;
        drop(file);
        std::fs::rename(&self.temp, &self.dest).map_err(io_err(&self.dest))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.writer.take().is_some() {
            // Best effort: the file is ours and incomplete.
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Write `bytes` to `path` atomically (temporary name, then rename).
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes)?;
    file.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_renames_and_drop_removes() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.npy");
        std::fs::write(&dest, b"old").unwrap();
        let mut f = AtomicFile::create(&dest).unwrap();
        f.write_all(b"new content").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"old", "the destination is untouched until commit");
        f.commit().unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"new content");
        let mut g = AtomicFile::create(&dest).unwrap();
        g.write_all(b"half").unwrap();
        drop(g);
        assert_eq!(std::fs::read(&dest).unwrap(), b"new content");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.npy")], "no temporary file is left behind");
    }

    #[test]
    fn errors_name_the_destination() {
        let e = write(Path::new("/nonexistent-dir/x.npy"), b"x").unwrap_err().to_string();
        assert!(e.starts_with("/nonexistent-dir/x.npy:"), "{e}");
    }
}
