//! Readable tables for stdout.

use crate::model::Model;
use crate::study::single::{AccuracyCheck, SpeedResult};
use serde::Serialize;
use std::fmt::Write;

/// What `suspgpu eval` reports; its JSON form is the command's `--json` output.
#[derive(Debug, Serialize)]
pub struct EvalReport {
    pub model: Model,
    pub backend: String,
    pub device: String,
    pub results: Vec<SpeedResult>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<AccuracyCheck>,
}

/// The eval report as an aligned table with units.
pub fn eval_table(r: &EvalReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model {}, {} ({})", r.model.name(), r.backend, r.device);
    let _ = writeln!(
        s,
        "{:>7} {:>9} {:>10} {:>10} {:>10} {:>9} {:>10} {:>9} {:>9} {:>9} {:>8}",
        "v [m/s]",
        "ks [N/m]",
        "J [N]",
        "J1 [N]",
        "J2 [N]",
        "SE J [N]",
        "x rms[mm]",
        "x pk[mm]",
        "lift [%]",
        "dt [s]",
        "failed"
    );
    for x in &r.results {
        let m = &x.summary;
        let _ = writeln!(
            s,
            "{:>7.2} {:>9.1} {:>10.4} {:>10.4} {:>10.4} {:>9.4} {:>10.4} {:>9.3} {:>9.4} {:>9} {:>8}",
            x.speed,
            x.ks,
            m.j,
            m.j1,
            m.j2,
            m.j_stderr,
            m.travel_rms * 1e3,
            m.travel_peak * 1e3,
            m.lift_off_fraction * 100.0,
            x.dt.map_or("-".into(), |d| format!("{d:.2e}")),
            m.failed
        );
    }
    if let Some(a) = &r.accuracy {
        let _ = writeln!(
            s,
            "accuracy check: {} trajectories re-run at half the step: max relative change J1 {:.2e}, J2 {:.2e}; {} failed",
            a.trajectories, a.max_rel_change_j1, a.max_rel_change_j2, a.failed
        );
    }
    s
}
