//! checkpoint.json: a study's journal with what is needed to continue it (`suspgpu run --resume
//! DIR`), written atomically every few generations of a search, after each complete run, and
//! when a signal asks the study to stop. The observer checks for that signal after every batch.
//!
//! The file carries a digest of what a resume runs from (the configuration and the journal): a
//! hand-edited road seed, say, would otherwise resume into results that match neither study, so
//! a checkpoint whose content no longer matches its digest is refused, and so is one without a
//! digest (written before checkpoints carried one, or with it deleted: the two cannot be told
//! apart, and a checkpoint is the scratch of one interrupted study, so starting it again costs
//! that study's time and never a wrong result).

use super::files::write_atomic;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::eval::select::Backend;
use crate::eval::Evaluator;
use crate::study::executor::{Observer, Stage, Told};
use crate::study::journal::Journal;
use crate::study::results::ModelRun;
use crate::study::results::ParetoRun;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
    /// What the study runs on; a resume continues there.
    #[serde(default)]
    pub backend: Option<RunOn>,
}

/// checkpoint.json as written: the checkpoint and the [`digest`] of its content.
#[derive(Serialize)]
struct Sealed<'a> {
    #[serde(flatten)]
    checkpoint: &'a Checkpoint,
    digest: String,
}

/// The digest a checkpoint.json holds, read apart from the rest.
#[derive(Deserialize)]
struct Seal {
    digest: Option<String>,
}

/// The digest of what a resume runs from: the configuration and the journal. The backend is
/// left out: it says where the study runs, and a resume opens it or refuses it by name, or
/// `--backend` moves the study on with a note.
fn digest(config: &Config, journal: &Journal) -> String {
    let content = serde_json::to_vec(&(config, journal)).expect("a checkpoint serialises");
    format!("fnv1a64:{:016x}", fnv1a64(&content))
}

/// FNV-1a, 64 bits: the same on every platform and Rust version (std's hasher is not), enough
/// to tell an edited or damaged file from the one written; not a defence against forgery.
fn fnv1a64(bytes: &[u8]) -> u64 {
    (bytes.iter()).fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The backend and adapter a study runs on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunOn {
    pub backend: Backend,
    /// The evaluator's description: an adapter's "name (type, API)", or the CPU's threads.
    pub device: String,
}

impl RunOn {
    pub fn of(evaluator: &dyn Evaluator) -> Self {
        RunOn {
            backend: evaluator.backend(),
            device: evaluator.device(),
        }
    }

    /// The adapter's name, to find it again: the description before its " (type, API)".
    pub fn adapter_name(&self) -> &str {
        self.device
            .rsplit_once(" (")
            .map_or(self.device.as_str(), |(name, _)| name)
    }
}

impl Checkpoint {
    /// Reads DIR/checkpoint.json, refusing one written by another version (its optimisers may
    /// differ) and one whose content does not match its digest.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(CHECKPOINT_FILE);
        let text = crate::error::read_bounded(&path, crate::error::MAX_TABLE_INPUT_BYTES)?;
        let not_one = |e: serde_json::Error| Error::Parse {
            path: path.clone(),
            line: e.line().max(1),
            message: format!("not a suspgpu checkpoint: {e}"),
        };
        let c: Checkpoint = serde_json::from_str(&text).map_err(not_one)?;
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
        let Seal { digest: written } = serde_json::from_str(&text).map_err(not_one)?;
        let why = match written {
            Some(d) if d == digest(&c.config, &c.journal) => return Ok(c),
            Some(_) => "was edited or damaged after the study wrote it: its configuration or journal no longer matches its digest, and a resume would match neither study",
            None => "has no digest (it was written before checkpoints carried one, or edited): a resume cannot tell it from an edited or damaged one",
        };
        Err(Error::invalid(
            "checkpoint",
            path.display(),
            &format!("{why}; resume an unedited copy, or run the study again with --force (the checkpoint's command_line)"),
        ))
    }
}

/// Keeps checkpoint.json up to date and stops the study once a signal asks
/// ([`crate::signal`]), with the checkpoint saved.
pub struct Checkpointer {
    path: PathBuf,
    every: usize,
    pub checkpoint: Checkpoint,
    /// The stage whose generations are journaled: a search or the fronts, while they run.
    recording: Option<Stage>,
    since_save: usize,
}

impl Checkpointer {
    /// Saves to DIR/checkpoint.json every `every` generations of a search.
    pub fn new(dir: &Path, checkpoint: Checkpoint, every: usize) -> Self {
        Checkpointer {
            path: dir.join(CHECKPOINT_FILE),
            every: every.max(1),
            checkpoint,
            recording: None,
            since_save: 0,
        }
    }

    pub fn save(&self) -> Result<()> {
        let c = &self.checkpoint;
        let sealed = Sealed {
            checkpoint: c,
            digest: digest(&c.config, &c.journal),
        };
        let json = serde_json::to_string(&sealed).expect("a checkpoint serialises");
        write_atomic(&self.path, json.as_bytes())
    }

    /// The checkpoint's path, to remove once the study is complete.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A run or a model's fronts are complete: saved at once.
    fn saved_at_the_end_of_a_part(&mut self) -> Result<()> {
        self.since_save = 0;
        self.save()?;
        self.stop_if_signalled()
    }

    /// A signal arrived: save, and stop the study.
    fn stop_if_signalled(&self) -> Result<()> {
        crate::signal::check().or_else(|e| {
            self.save()?;
            Err(e)
        })
    }
}

impl Observer for Checkpointer {
    fn stage(&mut self, stage: Stage, _: &str, _: Option<usize>) {
        self.recording = matches!(stage, Stage::Search | Stage::Fronts).then_some(stage);
    }

    fn generation(&mut self, _: usize, _: &[f64], told: Told<'_>) -> Result<()> {
        let journal = &mut self.checkpoint.journal;
        match (self.recording, told) {
            (Some(Stage::Search), Told::Costs(t)) => journal.told.push(t.to_vec()),
            (Some(Stage::Fronts), Told::Objectives(t)) => journal.fronts_told.push(t.to_vec()),
            _ => return self.stop_if_signalled(),
        }
        self.since_save += 1;
        if self.since_save >= self.every {
            self.save()?;
            self.since_save = 0;
        }
        self.stop_if_signalled()
    }

    fn done(&mut self) {
        self.recording = None;
    }

    fn finished(&mut self, run: &ModelRun) -> Result<()> {
        self.checkpoint.journal.finished(run);
        self.saved_at_the_end_of_a_part()
    }

    fn fronts_finished(&mut self, fronts: &ParetoRun) -> Result<()> {
        self.checkpoint.journal.fronts_finished(fronts);
        self.saved_at_the_end_of_a_part()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published FNV-1a 64 test vectors: a digest one build writes reads the same in
    /// another.
    #[test]
    fn fnv1a64_is_the_published_one() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }
}
