//! What the commands share about output: error messages, and files that appear complete or
//! not at all.
//!
//! * [`error_message`]: an error and its causes as one line, each cause once. The core's errors
//!   carry their cause in their own message (`path: No such file or directory`) *and* as their
//!   `source()`, so printing the chain naively repeats the OS error.
//! * [`Staging`]: a command that writes several files (directory mode of `frontend` and
//!   `ground`, `label --write-intermediate`) writes each under a temporary name and renames them
//!   all only when every input has succeeded; on an error nothing is left behind — no file, and
//!   no folder the command created.

use std::path::{Path, PathBuf};

use anyhow::Context;

/// `error: cause: cause …` with a cause left out when the message so far already ends with it.
pub fn error_message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// Files written under temporary names, renamed onto their destinations by
/// [`commit`](Self::commit); dropped uncommitted, it removes them and the folders it created.
#[derive(Debug, Default)]
pub struct Staging {
    pending: Vec<(PathBuf, PathBuf)>,
    created_dirs: Vec<PathBuf>,
    committed: bool,
}

impl Staging {
    /// Nothing staged yet.
    pub fn new() -> Self {
        Staging::default()
    }

    /// Create `dir` (and its parents); the topmost folder that did not exist is removed again if
    /// the staging is dropped uncommitted.
    pub fn create_dir_all(&mut self, dir: &Path) -> anyhow::Result<()> {
        let mut first_missing = None;
        for ancestor in dir.ancestors() {
            if ancestor.as_os_str().is_empty() || ancestor.exists() {
                break;
            }
            first_missing = Some(ancestor.to_path_buf());
        }
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        if let Some(d) = first_missing {
            self.created_dirs.push(d);
        }
        Ok(())
    }

    /// The temporary path to write `dest` to (in `dest`'s folder).
    pub fn stage(&mut self, dest: &Path) -> PathBuf {
        let temp = radar_ogm::atomic::temp_path(dest);
        self.pending.push((temp.clone(), dest.to_path_buf()));
        temp
    }

    /// Number of files staged.
    pub fn len(&self) -> usize {
        self.pending.len()
    }

    /// Whether nothing is staged.
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    /// Rename every staged file onto its destination.
    pub fn commit(mut self) -> anyhow::Result<()> {
        for (temp, dest) in std::mem::take(&mut self.pending) {
            std::fs::rename(&temp, &dest).with_context(|| format!("writing {}", dest.display()))?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if self.committed {
            return;
        }
        // Best effort: these files and folders are ours and incomplete.
        for (temp, _) in &self.pending {
            let _ = std::fs::remove_file(temp);
        }
        for dir in self.created_dirs.iter().rev() {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_already_in_the_message_are_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory (os error 2)");
        let core = radar_ogm::Error::Io { path: "/x/a.npy".into(), source: io };
        let e = anyhow::Error::new(core).context("reading the cube");
        assert_eq!(error_message(&e), "reading the cube: /x/a.npy: No such file or directory (os error 2)");
    }

    #[test]
    fn dropped_staging_leaves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let out = root.path().join("new/out");
        let mut s = Staging::new();
        s.create_dir_all(&out).unwrap();
        std::fs::write(s.stage(&out.join("a.npy")), b"a").unwrap();
        drop(s);
        assert!(!root.path().join("new").exists());
        let mut s = Staging::new();
        s.create_dir_all(&out).unwrap();
        std::fs::write(s.stage(&out.join("a.npy")), b"a").unwrap();
        s.commit().unwrap();
        assert_eq!(std::fs::read(out.join("a.npy")).unwrap(), b"a");
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
    }
}
