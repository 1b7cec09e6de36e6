//! Progress on stderr (indicatif): one line per stage with the elapsed time and an upper bound on
//! the time left (a GA may stop early on stall), a spinner for the stages without a known length
//! (bootstrap scan, half-step check), cleared when done; and a bar over a count (the designs of
//! `eval --designs`, the drives of `drive`); drawn only on a terminal.

use crate::error::Result;
use crate::study::executor::{Observer, Stage, Told};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::Duration;

/// The study's progress line.
pub struct ProgressLine {
    visible: bool,
    /// What the lowest cost held is, in the stage drawn.
    lowest: &'static str,
    bar: Option<ProgressBar>,
}

impl ProgressLine {
    /// Drawn on stderr when it is a terminal, unless `quiet`.
    pub fn new(quiet: bool) -> Self {
        ProgressLine {
            visible: !quiet,
            lowest: "best J",
            bar: None,
        }
    }

    fn target(&self) -> ProgressDrawTarget {
        target(!self.visible)
    }
}

/// Stderr (which indicatif draws on only when it is a terminal), or nothing when `quiet`.
fn target(quiet: bool) -> ProgressDrawTarget {
    if quiet {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    }
}

/// A bar over a count told as (done, total), cleared when dropped.
pub struct CountBar {
    bar: ProgressBar,
}

impl CountBar {
    /// The designs of a table: their number is known, so is the time left.
    pub fn designs(quiet: bool) -> Self {
        Self::new(
            quiet,
            "[designs {pos}/{len}] [{bar:20}] {elapsed} elapsed, about {eta} left",
        )
    }

    /// The drives of `drive`: Brent's steps join the total as they are taken, so the time left
    /// is a lower bound until the search ends.
    pub fn drives(quiet: bool) -> Self {
        Self::new(
            quiet,
            "[drive {pos}/{len}] [{bar:20}] {elapsed} elapsed, at least {eta} left",
        )
    }

    fn new(quiet: bool, template: &str) -> Self {
        let style = ProgressStyle::with_template(template)
            .expect("valid template")
            .progress_chars("=> ");
        CountBar {
            bar: ProgressBar::with_draw_target(None, target(quiet)).with_style(style),
        }
    }

    /// `done` of `total` are done.
    pub fn tell(&mut self, done: usize, total: usize) {
        self.bar.set_length(total as u64);
        self.bar.set_position(done as u64);
    }
}

impl Drop for CountBar {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for ProgressLine {
    fn stage(&mut self, stage: Stage, label: &str, limit: Option<usize>) {
        self.done();
        self.lowest = match stage {
            Stage::Fronts => "lowest first objective on the fronts",
            _ => "best J",
        };
        let bar = match limit {
            Some(n) => ProgressBar::with_draw_target(Some(n as u64), self.target()).with_style(
                ProgressStyle::with_template(
                    "{prefix} [{bar:24}] generation {pos}/{len}, {msg}, {elapsed} elapsed, at most {eta} left",
                )
                .expect("valid template")
                .progress_chars("=> "),
            ),
            None => {
                let bar = ProgressBar::with_draw_target(None, self.target()).with_style(
                    ProgressStyle::with_template("{prefix} {spinner} {elapsed}")
                        .expect("valid template"),
                );
                bar.enable_steady_tick(Duration::from_millis(200));
                bar
            }
        };
        bar.set_prefix(format!("[{label}]"));
        self.bar = Some(bar);
    }

    fn generation(&mut self, step: usize, lowest: &[f64], _: Told<'_>) -> Result<()> {
        if let Some(bar) = &self.bar {
            let lo = lowest.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = lowest.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            bar.set_position(step as u64);
            bar.set_message(format!("{} over speeds {lo:.2}..{hi:.2} N", self.lowest));
        }
        Ok(())
    }

    fn done(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}
