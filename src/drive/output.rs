//! What a drive prints and writes: the table on stdout, drive.csv (per realisation and summary
//! rows) and the trace of the stiffness.

use super::compare::{car_metrics, Gain};
use super::course::DriveSetup;
use super::{DriveReport, HalfCarDriveReport};
use crate::model::objective::Summary;
use crate::model::{HalfCarMetrics, Metrics, Weights};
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

/// One row of the half car's drive.csv: as the quarter car's, with the car's J, J1, J2 (MODEL.md
/// §14), each axle's terms, the body's heave and pitch and a_w at the seat.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HalfCarDriveRow {
    pub design: DriveDesign,
    pub realisation: Option<usize>,
    /// Empty for the scheduled drive (its k_f, k_r change).
    pub kf_n_per_m: Option<f64>,
    pub kr_n_per_m: Option<f64>,
    #[serde(rename = "J_n")]
    pub j_n: f64,
    #[serde(rename = "J1_n")]
    pub j1_n: f64,
    #[serde(rename = "J2_n")]
    pub j2_n: f64,
    #[serde(rename = "J_stderr_n")]
    pub j_stderr_n: Option<f64>,
    /// Each axle's J1 term m_i RMS(z̈_bi) (Wk-weighted under `--comfort wk`) and J2 term, N.
    #[serde(rename = "J1_front_n")]
    pub j1_front_n: f64,
    #[serde(rename = "J1_rear_n")]
    pub j1_rear_n: f64,
    #[serde(rename = "J2_front_n")]
    pub j2_front_n: f64,
    #[serde(rename = "J2_rear_n")]
    pub j2_rear_n: f64,
    pub travel_rms_front_m: f64,
    pub travel_rms_rear_m: f64,
    pub travel_peak_front_m: f64,
    pub travel_peak_rear_m: f64,
    pub lift_off_fraction_front: f64,
    pub lift_off_fraction_rear: f64,
    /// RMS heave acceleration of the centre of mass, m/s².
    pub heave_rms_m_s2: f64,
    /// RMS pitch acceleration, rad/s².
    pub pitch_rms_rad_s2: f64,
    /// ISO 2631-1 a_w at the seat, m/s².
    pub a_w_seat_m_s2: f64,
    pub failed: usize,
    pub gain_pct: Option<f64>,
    pub gain_stderr_pct: Option<f64>,
    pub gain_ci_low_pct: Option<f64>,
    pub gain_ci_high_pct: Option<f64>,
}

/// One of the half car's three drives.
struct AxleEntry<'a> {
    design: DriveDesign,
    /// The fixed k_f, k_r, N/m (None: scheduled).
    ks: Option<[f64; 2]>,
    metrics: &'a [HalfCarMetrics],
    gain: Option<Gain>,
}

fn axle_drives(r: &HalfCarDriveReport) -> [AxleEntry<'_>; 3] {
    [
        AxleEntry {
            design: DriveDesign::Scheduled,
            ks: None,
            metrics: &r.scheduled,
            gain: None,
        },
        AxleEntry {
            design: DriveDesign::BestFixed,
            ks: Some(r.best_fixed.ks),
            metrics: &r.best_fixed.metrics,
            gain: Some(r.gain_over_best),
        },
        AxleEntry {
            design: DriveDesign::Classic,
            ks: Some(r.classic.ks),
            metrics: &r.classic.metrics,
            gain: Some(r.gain_over_classic),
        },
    ]
}

/// The means over the roads of a half car's drive: the car's [`Summary`], and over the roads
/// where the car did not fail each axle's [`Summary`] (its J1, J2, travel, peak and lift-off) and
/// the body's RMS heave and pitch.
pub struct HalfCarDriveSummary {
    pub car: Summary,
    pub axles: [Summary; 2],
    pub heave_rms: f64,
    pub pitch_rms: f64,
}

impl HalfCarDriveSummary {
    pub fn of(metrics: &[HalfCarMetrics], weights: &Weights) -> Self {
        let ok: Vec<&HalfCarMetrics> = metrics.iter().filter(|m| !m.car.failed).collect();
        let mean = |f: fn(&HalfCarMetrics) -> f64| match ok.is_empty() {
            true => f64::NAN,
            false => crate::stats::mean(&ok.iter().map(|m| f(m)).collect::<Vec<_>>()),
        };
        HalfCarDriveSummary {
            car: Summary::of(&car_metrics(metrics), weights),
            axles: std::array::from_fn(|i| {
                Summary::of(&ok.iter().map(|m| m.axles[i]).collect::<Vec<_>>(), weights)
            }),
            heave_rms: mean(|m| m.heave_rms),
            pitch_rms: mean(|m| m.pitch_rms),
        }
    }
}

/// Every row of the half car's drive.csv: per design, its realisations, then its summary.
pub fn half_car_drive_rows(r: &HalfCarDriveReport) -> Vec<HalfCarDriveRow> {
    let w = &r.weights;
    let mut rows = Vec::new();
    for AxleEntry {
        design,
        ks,
        metrics,
        gain,
    } in axle_drives(r)
    {
        let [kf, kr] = [0, 1].map(|i| ks.map(|k| k[i]));
        for (i, m) in metrics.iter().enumerate() {
            let [front, rear] = &m.axles;
            rows.push(HalfCarDriveRow {
                design,
                realisation: Some(i),
                kf_n_per_m: kf,
                kr_n_per_m: kr,
                j_n: w.of(&m.car),
                j1_n: w.j1(&m.car),
                j2_n: m.car.j2,
                j_stderr_n: None,
                j1_front_n: w.j1(front),
                j1_rear_n: w.j1(rear),
                j2_front_n: front.j2,
                j2_rear_n: rear.j2,
                travel_rms_front_m: front.travel_rms,
                travel_rms_rear_m: rear.travel_rms,
                travel_peak_front_m: front.travel_peak,
                travel_peak_rear_m: rear.travel_peak,
                lift_off_fraction_front: front.lift_off_fraction,
                lift_off_fraction_rear: rear.lift_off_fraction,
                heave_rms_m_s2: m.heave_rms,
                pitch_rms_rad_s2: m.pitch_rms,
                a_w_seat_m_s2: m.car.a_w,
                failed: usize::from(m.car.failed),
                gain_pct: None,
                gain_stderr_pct: None,
                gain_ci_low_pct: None,
                gain_ci_high_pct: None,
            });
        }
        let s = HalfCarDriveSummary::of(metrics, w);
        let [front, rear] = &s.axles;
        rows.push(HalfCarDriveRow {
            design,
            realisation: None,
            kf_n_per_m: kf,
            kr_n_per_m: kr,
            j_n: s.car.j,
            j1_n: s.car.j1,
            j2_n: s.car.j2,
            j_stderr_n: Some(s.car.j_stderr),
            j1_front_n: front.j1,
            j1_rear_n: rear.j1,
            j2_front_n: front.j2,
            j2_rear_n: rear.j2,
            travel_rms_front_m: front.travel_rms,
            travel_rms_rear_m: rear.travel_rms,
            travel_peak_front_m: front.travel_peak,
            travel_peak_rear_m: rear.travel_peak,
            lift_off_fraction_front: front.lift_off_fraction,
            lift_off_fraction_rear: rear.lift_off_fraction,
            heave_rms_m_s2: s.heave_rms,
            pitch_rms_rad_s2: s.pitch_rms,
            a_w_seat_m_s2: s.car.a_w,
            failed: s.car.failed,
            gain_pct: gain.map(|g| g.pct),
            gain_stderr_pct: gain.and_then(|g| g.stderr_pct),
            gain_ci_low_pct: gain.and_then(|g| g.ci_pct).map(|c| c[0]),
            gain_ci_high_pct: gain.and_then(|g| g.ci_pct).map(|c| c[1]),
        });
    }
    rows
}

/// The half car's table on stdout: the car's J, J1, J2, the body's heave and pitch, a_w at the
/// seat, and each axle's travel, peak and lift-off (front / rear).
pub fn half_car_table(setup: &DriveSetup, r: &HalfCarDriveReport) -> String {
    let sc = &setup.scenario;
    let grid = &setup.course.grid;
    let w = &r.weights;
    let mut out = format!(
        "half car's drive of {:.1} m in {:.3} s, {} model, {} objective (w1 {}, w2 {}), {} realisations, {} dt {:.4e} s, actuator tau {} s at each axle\n",
        setup.course.motion.total_distance(),
        grid.dt * grid.steps as f64,
        sc.model.name(),
        r.schedules[0].objective.name(),
        w.comfort,
        w.road_holding,
        sc.roads.len(),
        sc.integrator.name(),
        grid.dt,
        r.actuator_tau,
    );
    out += &format!(
        "{:<11}{:>11}{:>11}{:>11}{:>10}{:>11}{:>11}{:>13}{:>14}{:>13}{:>22}{:>22}{:>18}{:>8}\n",
        "design",
        "kf [N/m]",
        "kr [N/m]",
        "J [N]",
        "SE J [N]",
        "J1 [N]",
        "J2 [N]",
        "heave [m/s2]",
        "pitch [r/s2]",
        "a_w [m/s2]",
        "travel RMS f/r [mm]",
        "travel peak f/r [mm]",
        "lift-off f/r [%]",
        "failed"
    );
    for AxleEntry {
        design,
        ks,
        metrics,
        ..
    } in axle_drives(r)
    {
        let s = HalfCarDriveSummary::of(metrics, w);
        let [kf, kr] =
            [0, 1].map(|i| ks.map_or("schedule".to_string(), |k| format!("{:.1}", k[i])));
        let pair = |f: fn(&Summary) -> f64, scale: f64| {
            format!(
                "{:.3} / {:.3}",
                f(&s.axles[0]) * scale,
                f(&s.axles[1]) * scale
            )
        };
        out += &format!(
            "{:<11}{:>11}{:>11}{:>11.4}{:>10.4}{:>11.4}{:>11.4}{:>13.4}{:>14.4}{:>13.4}{:>22}{:>22}{:>18}{:>8}\n",
            design.label(),
            kf,
            kr,
            s.car.j,
            s.car.j_stderr,
            s.car.j1,
            s.car.j2,
            s.heave_rms,
            s.pitch_rms,
            s.car.a_w,
            pair(|s| s.travel_rms, 1e3),
            pair(|s| s.travel_peak, 1e3),
            pair(|s| s.lift_off_fraction, 100.0),
            s.car.failed
        );
    }
    out += &format!(
        "gain of the schedule over the best fixed (kf, kr): {}\n",
        gain_text(&r.gain_over_best)
    );
    out += &format!(
        "gain of the schedule over the classic design:      {}\n",
        gain_text(&r.gain_over_classic)
    );
    out
}
