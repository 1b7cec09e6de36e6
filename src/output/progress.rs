//! Progress on stderr (indicatif): one line per stage with the elapsed time and an upper bound on
//! the time left (a GA may stop early on stall), a spinner for the stages without a known length
//! (bootstrap scan, half-step check), cleared when done; drawn only on a terminal.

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
        if self.visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        }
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
