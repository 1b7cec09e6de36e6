//! checkpoint.json: a study's journal with what is needed to continue it (`suspgpu run --resume
//! DIR`), written atomically every few generations of a search, after each complete run, and
//! when a signal asks the study to stop. The observer checks for that signal after every batch.

use super::files::write_atomic;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::optim::Fitness;
use crate::study::executor::{Observer, Stage};
use crate::study::journal::Journal;
use crate::study::run::ModelRun;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// The file's name in the output folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.json";

/// What checkpoint.json holds.
#[derive(Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    pub tool: String,
    pub version: String,
    pub command_line: Vec<String>,
    /// When the study first started, RFC 3339, UTC.
    pub started: String,
    pub config: Config,
    pub journal: Journal,
}

impl Checkpoint {
    /// Reads DIR/checkpoint.json, refusing one written by another version (its optimisers may
    /// differ).
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(CHECKPOINT_FILE);
        let text = crate::error::read_bounded(&path, crate::error::MAX_TABLE_INPUT_BYTES)?;
        let c: Checkpoint = serde_json::from_str(&text).map_err(|e| Error::Parse {
            path: path.clone(),
            line: e.line().max(1),
            message: format!("not a suspgpu checkpoint: {e}"),
        })?;
        if c.version != env!("CARGO_PKG_VERSION") {
            return Err(Error::invalid(
                "checkpoint version",
                &c.version,
                &format!(
                    "resume with the suspgpu that wrote it (this is {})",
                    env!("CARGO_PKG_VERSION")
                ),
            ));
        }
        Ok(c)
    }
}

/// Keeps checkpoint.json up to date and stops the study when `signal` is set (to the number
/// of the signal that asked).
pub struct Checkpointer {
    path: PathBuf,
    every: usize,
    pub checkpoint: Checkpoint,
    recording: bool,
    since_save: usize,
    signal: Arc<AtomicUsize>,
}

impl Checkpointer {
    /// Saves to DIR/checkpoint.json every `every` generations of a search.
    pub fn new(dir: &Path, checkpoint: Checkpoint, every: usize, signal: Arc<AtomicUsize>) -> Self {
        Checkpointer {
            path: dir.join(CHECKPOINT_FILE),
            every: every.max(1),
            checkpoint,
            recording: false,
            since_save: 0,
            signal,
        }
    }

    pub fn save(&self) -> Result<()> {
        let json = serde_json::to_string(&self.checkpoint).expect("a checkpoint serialises");
        write_atomic(&self.path, json.as_bytes())
    }

    /// The checkpoint's path, to remove once the study is complete.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A signal arrived: save, and stop the study.
    fn stop_if_signalled(&self) -> Result<()> {
        match self.signal.load(Ordering::SeqCst) {
            0 => Ok(()),
            s => {
                self.save()?;
                Err(Error::Interrupted { signal: s as i32 })
            }
        }
    }
}

impl Observer for Checkpointer {
    fn stage(&mut self, stage: Stage, _: &str, _: Option<usize>) {
        self.recording = stage == Stage::Search;
    }

    fn generation(&mut self, _: usize, _: &[f64], told: &[Vec<Fitness>]) -> Result<()> {
        if self.recording {
            self.checkpoint.journal.told(told);
            self.since_save += 1;
            if self.since_save >= self.every {
                self.save()?;
                self.since_save = 0;
            }
        }
        self.stop_if_signalled()
    }

    fn done(&mut self) {
        self.recording = false;
    }

    fn finished(&mut self, run: &ModelRun) -> Result<()> {
        self.checkpoint.journal.finished(run);
        self.since_save = 0;
        self.save()?;
        self.stop_if_signalled()
    }
}
