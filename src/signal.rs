//! SIGINT and SIGTERM as a request to stop: the command line registers them once
//! ([`register`]); the long loops look between their batches, blocks or roads ([`check`]) and
//! end with [`Error::Interrupted`], so that every stage stops within about a second, a study
//! with its checkpoint. Without `register` (the library in another program, the Python
//! package) nothing is ever raised.

use crate::error::{Error, Result};
use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock};

/// The number of the signal that asked to stop; 0 while none has.
static RAISED: LazyLock<Arc<AtomicUsize>> = LazyLock::new(|| Arc::new(AtomicUsize::new(0)));

/// From now on SIGINT and SIGTERM ask the work in progress to stop (instead of killing the
/// process).
pub fn register() -> Result<()> {
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register_usize(signal, RAISED.clone(), signal as usize).map_err(
            |source| Error::Write {
                path: "<signal handler>".into(),
                source,
            },
        )?;
    }
    Ok(())
}

/// Whether a signal asked to stop: work may skip what is left, and its caller then [`check`]s.
pub fn raised() -> bool {
    RAISED.load(Ordering::Relaxed) != 0
}

/// [`Error::Interrupted`] once a signal has asked to stop.
pub fn check() -> Result<()> {
    match RAISED.load(Ordering::Relaxed) {
        0 => Ok(()),
        signal => Err(Error::Interrupted {
            signal: signal as i32,
        }),
    }
}
