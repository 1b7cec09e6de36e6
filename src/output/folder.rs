//! A command's output folder, written as a set: the result files go to a uniquely named staging
//! folder inside it and are renamed into place only once all of them are written, so a failed
//! or killed run never leaves a partial result set. A folder that holds another run's files is
//! refused unless the user forces it, which replaces those files.
//!
//! A folder has one writer at a time: the lock file in it, an OS file lock (released when the
//! process ends, however it ends) holding the writer's pid, is held from the first check of the
//! folder to the last rename. A run, resume, merge, drive or plot into a held folder is refused
//! at once, naming the holder.

use super::checkpoint::CHECKPOINT_FILE;
use super::files::write_error;
use crate::error::{Error, Result};
use std::fs::{File, TryLockError};
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};

/// Files and extensions a study writes (what `--force` replaces).
const RESULT_NAMES: &[&str] = &["results.json", "report.html", CHECKPOINT_FILE];
const RESULT_EXTENSIONS: &[&str] = &["csv", "svg"];

/// The folder's lock file. It stays: removing it would let a process that opened it before the
/// removal and one that creates it afresh both hold "the" lock.
pub const LOCK_FILE: &str = ".suspgpu.lock";

/// Prefix of the staging folders.
const STAGING_PREFIX: &str = ".suspgpu-staging-";

fn extension(name: &str) -> Option<&str> {
    Path::new(name).extension().and_then(|e| e.to_str())
}

fn is_result_file(name: &str) -> bool {
    RESULT_NAMES.contains(&name) || extension(name).is_some_and(|e| RESULT_EXTENSIONS.contains(&e))
}

/// What a commit replaces in the folder.
#[derive(Clone, Copy)]
enum Replaces {
    /// A whole result set (run, merge, drive); a checkpoint stays until the run removes it.
    Results,
    /// The figures and report drawn from the folder's own results.json (plot).
    Figures,
}

impl Replaces {
    fn covers(self, name: &str) -> bool {
        match self {
            Replaces::Results => is_result_file(name) && name != CHECKPOINT_FILE,
            Replaces::Figures => name == "report.html" || extension(name) == Some("svg"),
        }
    }
}

/// The output folder of one command, its lock, and the staging folder its results are written
/// to.
pub struct RunFolder {
    target: PathBuf,
    staging: tempfile::TempDir,
    replaces: Replaces,
    /// Held while this value lives: through the commit and what the command does after it
    /// (a finished run removes its checkpoint).
    _lock: File,
}

impl RunFolder {
    /// Makes `target` (or takes it when it is empty, holds only this study's checkpoint when
    /// `resuming`, or `force` is given), locks it and makes a staging folder in it: proof that
    /// it is writable, before anything is computed.
    pub fn open(target: &Path, resuming: bool, force: bool) -> Result<Self> {
        match std::fs::symlink_metadata(target) {
            Ok(m) if !m.is_dir() => return Err(not_a_folder(target)),
            Ok(_) => {}
            Err(_) => std::fs::create_dir_all(target).map_err(write_error(target))?,
        }
        let lock = lock(target)?;
        refuse_other_runs(target, resuming, force)?;
        Self::stage(target, lock, Replaces::Results)
    }

    /// An earlier run's folder, locked, to redraw its figures and report from its results.
    pub fn redraw(target: &Path) -> Result<Self> {
        if !std::fs::symlink_metadata(target).is_ok_and(|m| m.is_dir()) {
            return Err(not_a_folder(target));
        }
        let lock = lock(target)?;
        Self::stage(target, lock, Replaces::Figures)
    }

    /// Under the lock every staging folder in `target` is a dead run's: they go, and this
    /// command's is made.
    fn stage(target: &Path, lock: File, replaces: Replaces) -> Result<Self> {
        remove_dead_staging(target);
        let staging = tempfile::Builder::new()
            .prefix(STAGING_PREFIX)
            .tempdir_in(target)
            .map_err(write_error(target))?;
        Ok(RunFolder {
            target: target.to_path_buf(),
            staging,
            replaces,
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

    /// Replaces the earlier files this command writes with the staged ones; returns their final
    /// paths. The folder stays locked until `self` is dropped.
    pub fn commit(&self) -> Result<Vec<PathBuf>> {
        for old in result_files(&self.target)? {
            if old
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| self.replaces.covers(n))
            {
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

fn not_a_folder(target: &Path) -> Error {
    Error::invalid(
        "out",
        target.display(),
        "is not a folder (a file or a link): give a folder path",
    )
}

/// Takes `target`'s lock and writes this process's id into it, or names the process that
/// holds it.
fn lock(target: &Path) -> Result<File> {
    let path = target.join(LOCK_FILE);
    if std::fs::symlink_metadata(&path).is_ok_and(|m| !m.is_file()) {
        return Err(Error::invalid(
            "lock file",
            path.display(),
            "is not a regular file (a link, a folder): remove it",
        ));
    }
    let mut file = File::options()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(write_error(&path))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            return Err(Error::invalid(
                "out",
                target.display(),
                &format!(
                    "is in use by {}: wait until it ends, or give another folder",
                    holder(&path)
                ),
            ))
        }
        Err(TryLockError::Error(e)) => return Err(write_error(&path)(e)),
    }
    // In place and of one width, so that a reader never sees two pids mixed.
    let pid = format!("{:>10}\n", std::process::id());
    file.write_all(pid.as_bytes())
        .and_then(|()| file.set_len(pid.len() as u64))
        .map_err(write_error(&path))?;
    Ok(file)
}

/// The process the lock file at `path` names. Its holder writes its pid just after it takes the
/// lock: a new file is read again for a moment until it holds one.
fn holder(path: &Path) -> String {
    let read = || {
        let mut text = String::new();
        File::open(path)
            .and_then(|f| f.take(32).read_to_string(&mut text))
            .ok()
            .and_then(|_| text.trim().parse::<u32>().ok())
    };
    let pid = (0..100).find_map(|_| {
        read().or_else(|| {
            std::thread::sleep(std::time::Duration::from_millis(2));
            None
        })
    });
    pid.map_or("another suspgpu process".into(), |p| {
        format!("suspgpu process {p}")
    })
}

/// Removes the staging folders in `target` (left by runs killed outright): best effort, a
/// folder that cannot be removed stays and is ignored as before.
fn remove_dead_staging(target: &Path) {
    let Ok(entries) = std::fs::read_dir(target) else {
        return;
    };
    for dir in entries.filter_map(|e| e.ok()).filter(|e| {
        e.file_type().is_ok_and(|t| t.is_dir())
            && e.file_name().to_string_lossy().starts_with(STAGING_PREFIX)
    }) {
        let _ = std::fs::remove_dir_all(dir.path());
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

/// An existing folder may hold nothing, or (when resuming) this study's own files, its
/// checkpoint among them; with `force`, another run's result files, which the commit replaces.
/// Anything else stays, and is refused.
fn refuse_other_runs(target: &Path, resuming: bool, force: bool) -> Result<()> {
    let entries: Vec<String> = std::fs::read_dir(target)
        .map_err(write_error(target))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with(STAGING_PREFIX) && n != LOCK_FILE)
        .collect();
    let foreign: Vec<&String> = entries.iter().filter(|n| !is_result_file(n)).collect();
    if let Some(name) = foreign.first() {
        return Err(Error::invalid(
            "out",
            target.display(),
            &format!(
                "holds files that are not a study's ({}...): give an empty or new folder",
                crate::error::echo(name)
            ),
        ));
    }
    let checkpoint = entries.iter().any(|n| n == CHECKPOINT_FILE);
    if resuming && !checkpoint {
        return Err(Error::invalid(
            "resume",
            target.display(),
            "holds no checkpoint.json (any more): the study it held is complete",
        ));
    }
    if entries.is_empty() || resuming || force {
        return Ok(());
    }
    let why = if checkpoint {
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
    /// it. While a run holds the folder another is refused, naming its pid; once it ends the
    /// folder is free.
    #[test]
    fn dead_staging_is_removed_and_a_held_folder_refused() {
        let out = tempfile::tempdir().unwrap();
        let dead = out.path().join(format!("{STAGING_PREFIX}dead"));
        std::fs::create_dir(&dead).unwrap();
        std::fs::write(dead.join("results.csv"), "partial").unwrap();
        let live = RunFolder::open(out.path(), false, false).unwrap();
        assert!(!dead.exists(), "the dead run's staging folder stays");
        let Err(e) = RunFolder::open(out.path(), false, true) else {
            panic!("a held folder was opened twice");
        };
        let pid = format!("suspgpu process {}", std::process::id());
        assert!(e.to_string().contains(&pid), "{e}");
        assert!(RunFolder::redraw(out.path()).is_err());
        let staging = live.staging().to_path_buf();
        drop(live);
        assert!(!staging.exists());
        RunFolder::open(out.path(), false, false).unwrap();
    }
}
