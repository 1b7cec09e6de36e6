//! A study's output folder, written as a set: the result files go to a uniquely named staging
//! folder inside it and are renamed into place only once all of them are written, so a failed
//! or killed run never leaves a partial result set. A folder that holds another run's files is
//! refused unless the user forces it, which replaces those files.

use super::checkpoint::CHECKPOINT_FILE;
use super::files::write_error;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Files and extensions a study writes (what `--force` replaces).
const RESULT_NAMES: &[&str] = &["results.json", "report.html", CHECKPOINT_FILE];
const RESULT_EXTENSIONS: &[&str] = &["csv", "svg"];

fn is_result_file(name: &str) -> bool {
    RESULT_NAMES.contains(&name)
        || Path::new(name)
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| RESULT_EXTENSIONS.contains(&e))
}

/// The output folder of one study, and the staging folder its results are written to.
pub struct RunFolder {
    target: PathBuf,
    staging: tempfile::TempDir,
    /// Held locked while the run lives: a staging folder whose lock can be taken belongs to a
    /// run that died (killed outright), and the next run into the folder removes it.
    _lock: std::fs::File,
}

/// Prefix of the staging folders, and the lock file in each.
const STAGING_PREFIX: &str = ".suspgpu-staging-";
const STAGING_LOCK: &str = ".lock";

impl RunFolder {
    /// Makes `target` (or takes it when it is empty, holds only this study's checkpoint when
    /// `resuming`, or `force` is given) and a staging folder in it: proof that it is writable,
    /// before anything is computed.
    pub fn open(target: &Path, resuming: bool, force: bool) -> Result<Self> {
        match std::fs::symlink_metadata(target) {
            Ok(m) if !m.is_dir() => {
                return Err(Error::invalid(
                    "out",
                    target.display(),
                    "is not a folder: give a folder path for the study's files",
                ))
            }
            Ok(_) => refuse_other_runs(target, resuming, force)?,
            Err(_) => std::fs::create_dir_all(target).map_err(write_error(target))?,
        }
        remove_dead_staging(target);
        let staging = tempfile::Builder::new()
            .prefix(STAGING_PREFIX)
            .tempdir_in(target)
            .map_err(write_error(target))?;
        let lock_path = staging.path().join(STAGING_LOCK);
        let lock = std::fs::File::create(&lock_path).map_err(write_error(&lock_path))?;
        lock.lock().map_err(write_error(&lock_path))?;
        Ok(RunFolder {
            target: target.to_path_buf(),
            staging,
            _lock: lock,
        })
    }

    /// The output folder.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Where the result files are written before [`RunFolder::commit`].
    pub fn staging(&self) -> &Path {
        self.staging.path()
    }

    /// Replaces the earlier run's result files with the staged ones; returns their final paths.
    pub fn commit(self) -> Result<Vec<PathBuf>> {
        for old in result_files(&self.target)? {
            if old.file_name().is_some_and(|n| n != CHECKPOINT_FILE) {
                std::fs::remove_file(&old).map_err(write_error(&old))?;
            }
        }
        let mut moved = Vec::new();
        for staged in result_files(self.staging.path())? {
            let to = self.target.join(staged.file_name().expect("a file name"));
            std::fs::rename(&staged, &to).map_err(write_error(&to))?;
            moved.push(to);
        }
        moved.sort();
        Ok(moved)
    }
}

/// Removes the staging folders in `target` that no live run holds (left by a run killed
/// outright): best effort, a folder that cannot be removed stays and is ignored as before.
fn remove_dead_staging(target: &Path) {
    let Ok(entries) = std::fs::read_dir(target) else {
        return;
    };
    for dir in entries.filter_map(|e| e.ok()).filter(|e| {
        e.file_type().is_ok_and(|t| t.is_dir())
            && e.file_name().to_string_lossy().starts_with(STAGING_PREFIX)
    }) {
        let held =
            std::fs::File::open(dir.path().join(STAGING_LOCK)).is_ok_and(|f| f.try_lock().is_err());
        if !held {
            let _ = std::fs::remove_dir_all(dir.path());
        }
    }
}

/// The result files directly in `dir`.
fn result_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(write_error(dir))?;
    Ok(entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter(|e| e.file_name().to_str().is_some_and(is_result_file))
        .map(|e| e.path())
        .collect())
}

/// An existing folder may hold nothing, or (when resuming) this study's own files; with
/// `force`, another run's result files, which the commit replaces. Anything else stays, and is
/// refused.
fn refuse_other_runs(target: &Path, resuming: bool, force: bool) -> Result<()> {
    let entries: Vec<String> = std::fs::read_dir(target)
        .map_err(write_error(target))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with(STAGING_PREFIX))
        .collect();
    let foreign: Vec<&String> = entries.iter().filter(|n| !is_result_file(n)).collect();
    if let Some(name) = foreign.first() {
        return Err(Error::invalid(
            "out",
            target.display(),
            &format!("holds files that are not a study's ({name}...): give an empty or new folder"),
        ));
    }
    if entries.is_empty() || resuming || force {
        return Ok(());
    }
    let why = if entries.iter().any(|n| n == CHECKPOINT_FILE) {
        format!(
            "holds an unfinished run's checkpoint: use --resume {} to finish it, --force to start over, or another --out",
            target.display()
        )
    } else {
        "holds another run's results: use --force to replace them, or another --out".to_string()
    };
    Err(Error::invalid("out", target.display(), &why))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run killed outright leaves its staging folder; the next run into the folder removes
    /// it, and never a staging folder a live run holds.
    #[test]
    fn staging_of_dead_runs_is_removed_and_of_live_ones_kept() {
        let out = tempfile::tempdir().unwrap();
        let dead = out.path().join(format!("{STAGING_PREFIX}dead"));
        std::fs::create_dir(&dead).unwrap();
        std::fs::write(dead.join(STAGING_LOCK), "").unwrap();
        std::fs::write(dead.join("results.csv"), "partial").unwrap();
        let live = RunFolder::open(out.path(), false, false).unwrap();
        assert!(!dead.exists(), "the dead run's staging folder stays");
        let other = RunFolder::open(out.path(), false, true).unwrap();
        assert!(
            live.staging().is_dir(),
            "a live run's staging folder was removed"
        );
        assert_ne!(live.staging(), other.staging());
    }
}
