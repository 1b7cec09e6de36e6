//! What a drive prints and writes: the table on stdout, drive.csv (per realisation and summary
//! rows) and the trace of the stiffness.

use super::compare::Gain;
use super::course::DriveSetup;
use super::DriveReport;
use crate::model::objective::Summary;
use crate::model::Metrics;
use serde::Serialize;

/// Which stiffness a row of drive.csv drove.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DriveDesign {
    /// k_s from the schedule through the actuator.
    Scheduled,
    /// The fixed k_s of lowest mean J over the drive.
    BestFixed,
    /// The objective's classic k_s.
    Classic,
}

impl DriveDesign {
    fn label(self) -> &'static str {
        match self {
            DriveDesign::Scheduled => "scheduled",
            DriveDesign::BestFixed => "best fixed",
            DriveDesign::Classic => "classic",
        }
    }
}

/// One row of drive.csv: a design on one realisation, or (realisation empty) the means over
/// them, where a fixed design's row also carries the schedule's gain over it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DriveRow {
    pub design: DriveDesign,
    pub realisation: Option<usize>,
    /// Empty for the scheduled drive (its k_s changes).
    pub ks_n_per_m: Option<f64>,
    #[serde(rename = "J_n")]
    pub j_n: f64,
    #[serde(rename = "J1_n")]
    pub j1_n: f64,
    #[serde(rename = "J2_n")]
    pub j2_n: f64,
    /// Standard error of J over the realisations (summary rows).
    #[serde(rename = "J_stderr_n")]
    pub j_stderr_n: Option<f64>,
    pub travel_rms_m: f64,
    pub travel_peak_m: f64,
    pub lift_off_fraction: f64,
    /// Realisations that failed (excluded from the means).
    pub failed: usize,
    pub gain_pct: Option<f64>,
    pub gain_stderr_pct: Option<f64>,
    pub gain_ci_low_pct: Option<f64>,
    pub gain_ci_high_pct: Option<f64>,
}

/// One of the three drives of a report.
struct Entry<'a> {
    design: DriveDesign,
    /// The fixed k_s, N/m (None: scheduled).
    ks: Option<f64>,
    metrics: &'a [Metrics],
    /// The schedule's gain over this drive (None: the schedule itself).
    gain: Option<Gain>,
}

fn drives(r: &DriveReport) -> [Entry<'_>; 3] {
    [
        Entry {
            design: DriveDesign::Scheduled,
            ks: None,
            metrics: &r.scheduled,
            gain: None,
        },
        Entry {
            design: DriveDesign::BestFixed,
            ks: Some(r.best_fixed.ks),
            metrics: &r.best_fixed.metrics,
            gain: Some(r.gain_over_best),
        },
        Entry {
            design: DriveDesign::Classic,
            ks: Some(r.classic.ks),
            metrics: &r.classic.metrics,
            gain: Some(r.gain_over_classic),
        },
    ]
}

/// Every row of drive.csv: per design, its realisations, then its summary.
pub fn drive_rows(r: &DriveReport) -> Vec<DriveRow> {
    let mut rows = Vec::new();
    for Entry {
        design,
        ks,
        metrics,
        gain,
    } in drives(r)
    {
        for (i, m) in metrics.iter().enumerate() {
            rows.push(DriveRow {
                design,
                realisation: Some(i),
                ks_n_per_m: ks,
                j_n: r.weights.of(m),
                j1_n: r.weights.j1(m),
                j2_n: m.j2,
                j_stderr_n: None,
                travel_rms_m: m.travel_rms,
                travel_peak_m: m.travel_peak,
                lift_off_fraction: m.lift_off_fraction,
                failed: usize::from(m.failed),
                gain_pct: None,
                gain_stderr_pct: None,
                gain_ci_low_pct: None,
                gain_ci_high_pct: None,
            });
        }
        let s = Summary::of(metrics, &r.weights);
        rows.push(DriveRow {
            design,
            realisation: None,
            ks_n_per_m: ks,
            j_n: s.j,
            j1_n: s.j1,
            j2_n: s.j2,
            j_stderr_n: Some(s.j_stderr),
            travel_rms_m: s.travel_rms,
            travel_peak_m: s.travel_peak,
            lift_off_fraction: s.lift_off_fraction,
            failed: s.failed,
            gain_pct: gain.map(|g| g.pct),
            gain_stderr_pct: gain.and_then(|g| g.stderr_pct),
            gain_ci_low_pct: gain.and_then(|g| g.ci_pct).map(|c| c[0]),
            gain_ci_high_pct: gain.and_then(|g| g.ci_pct).map(|c| c[1]),
        });
    }
    rows
}

/// A gain as text: value, standard error and interval where they exist.
fn gain_text(g: &Gain) -> String {
    match (g.stderr_pct, g.ci_pct) {
        (Some(se), Some([lo, hi])) => {
            format!(
                "{:.4} % (SE {se:.4} %, 95 % interval {lo:.4} .. {hi:.4} %)",
                g.pct
            )
        }
        _ => format!("{:.4} % (no interval: one road, or a road failed)", g.pct),
    }
}

/// The table on stdout.
pub fn table(setup: &DriveSetup, r: &DriveReport) -> String {
    let sc = &setup.scenario;
    let grid = &setup.course.grid;
    let w = &r.weights;
    let mut out = format!(
        "drive of {:.1} m in {:.3} s, {} model, {} objective (w1 {}, w2 {}), {} realisations, {} dt {:.4e} s, actuator tau {} s\n",
        setup.course.motion.total_distance(),
        grid.dt * grid.steps as f64,
        sc.model.name(),
        r.schedule.objective.name(),
        w.comfort,
        w.road_holding,
        sc.roads.len(),
        sc.integrator.name(),
        grid.dt,
        r.actuator_tau,
    );
    out += &format!(
        "{:<11}{:>11}{:>11}{:>10}{:>11}{:>11}{:>16}{:>17}{:>14}{:>8}\n",
        "design",
        "ks [N/m]",
        "J [N]",
        "SE J [N]",
        "J1 [N]",
        "J2 [N]",
        "travel RMS [mm]",
        "travel peak [mm]",
        "lift-off [%]",
        "failed"
    );
    for Entry {
        design,
        ks,
        metrics,
        ..
    } in drives(r)
    {
        let s = Summary::of(metrics, w);
        let ks = ks.map_or("schedule".to_string(), |k| format!("{k:.1}"));
        out += &format!(
            "{:<11}{:>11}{:>11.4}{:>10.4}{:>11.4}{:>11.4}{:>16.4}{:>17.4}{:>14.4}{:>8}\n",
            design.label(),
            ks,
            s.j,
            s.j_stderr,
            s.j1,
            s.j2,
            s.travel_rms * 1e3,
            s.travel_peak * 1e3,
            s.lift_off_fraction * 100.0,
            s.failed
        );
    }
    out += &format!(
        "gain of the schedule over the best fixed k_s: {}\n",
        gain_text(&r.gain_over_best)
    );
    out += &format!(
        "gain of the schedule over the classic k_s:    {}\n",
        gain_text(&r.gain_over_classic)
    );
    out
}
