//! Readable tables for stdout.

use crate::designs::single::{HalfCarSpeedResult, SpeedResult};
use crate::model::half_car::{FRONT, REAR};
use crate::model::iso2631::reaction_text;
use crate::model::{Model, Parameter, VehicleKind};
use crate::study::objective::AccuracyCheck;
use serde::Serialize;
use std::fmt::Write;

/// What `suspgpu eval` reports, `R` the result of one speed (the quarter car's or the half
/// car's); its JSON form is the command's `--json` output.
#[derive(Debug, Serialize)]
pub struct EvalReport<R = SpeedResult> {
    /// Not written for the quarter car, whose report reads as before the half car.
    #[serde(skip_serializing_if = "is_quarter_car")]
    pub vehicle: VehicleKind,
    pub model: Model,
    pub backend: String,
    pub device: String,
    pub results: Vec<R>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<AccuracyCheck>,
    /// MR model: the damper's static preload k1 x0, N (balanced at equilibrium).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damper_static_preload: Option<f64>,
}

fn is_quarter_car(kind: &VehicleKind) -> bool {
    *kind == VehicleKind::QuarterCar
}

/// The first line of an eval table: what ran, and where.
fn eval_heading<R>(r: &EvalReport<R>) -> String {
    format!("model {}, {} ({})", r.model.name(), r.backend, r.device)
}

/// The eval report as an aligned table with units.
pub fn eval_table(r: &EvalReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", eval_heading(r));
    let _ = writeln!(
        s,
        "{:>7} {:>9} {:>10} {:>10} {:>10} {:>9} {:>10} {:>9} {:>9} {:>9} {:>8}  a_w [m/s²] (ISO 2631-1 reaction)",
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
            "{:>7.2} {:>9.1} {:>10.4} {:>10.4} {:>10.4} {:>9.4} {:>10.4} {:>9.3} {:>9.4} {:>9} {:>8}  {:.4} ({})",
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
            m.failed,
            m.a_w,
            reaction_text(m.a_w)
        );
    }
    if let Some(p) = r.damper_static_preload {
        let _ = writeln!(
            s,
            "MR damper static preload k1 x0 = {p:.2} N (balanced at equilibrium: no effect on the response)"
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

/// The half car's eval report as an aligned table with units: per speed the car's J, J1, J2 and
/// a_w at the seat, heave and pitch, and per axle (front/rear) the travel, lift-off and ride
/// frequency.
pub fn half_car_eval_table(r: &EvalReport<HalfCarSpeedResult>) -> String {
    const NAMES: [&str; 15] = [
        "v", "kf", "kr", "J", "J1", "J2", "a_w", "heave", "pitch", "x_f rms", "x_r rms", "lift_f",
        "lift_r", "f_ride_f", "f_ride_r",
    ];
    const UNITS: [&str; 15] = [
        "[m/s]",
        "[N/m]",
        "[N/m]",
        "[N]",
        "[N]",
        "[N]",
        "[m/s²]",
        "[m/s²]",
        "[rad/s²]",
        "[mm]",
        "[mm]",
        "[%]",
        "[%]",
        "[Hz]",
        "[Hz]",
    ];
    let mut s = String::new();
    let _ = writeln!(s, "half car, {}", eval_heading(r));
    for row in [NAMES, UNITS] {
        let cells: Vec<String> = row.iter().map(|c| format!("{c:>9}")).collect();
        let _ = writeln!(s, "{}", cells.join(" "));
    }
    for x in &r.results {
        let m = &x.summary;
        let (f, b) = (&x.axles[FRONT], &x.axles[REAR]);
        let _ = writeln!(
            s,
            "{:>9.2} {:>9.1} {:>9.1} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.3} {:>9.3}",
            x.speed,
            x.kf,
            x.kr,
            m.j,
            m.j1,
            m.j2,
            m.a_w,
            x.heave_rms,
            x.pitch_rms,
            f.summary.travel_rms * 1e3,
            b.summary.travel_rms * 1e3,
            f.summary.lift_off_fraction * 100.0,
            b.summary.lift_off_fraction * 100.0,
            f.ride_frequency_hz,
            b.ride_frequency_hz,
        );
    }
    s
}

/// The study's summary: one block per model and objective.
pub fn study_table(out: &crate::output::files::StudyOutput) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} realisations, backend {} ({}), {:.1} s",
        out.realisations, out.backend, out.adapter, out.wall_s
    );
    for run in &out.runs {
        let _ = writeln!(
            s,
            "\n{} model{}, {} objective (w1 {}, w2 {}, J1 {}), {} domain, {:.1} s",
            run.model.name(),
            run.law
                .map_or(String::new(), |l| format!(", {} control", l.name())),
            run.objective.name(),
            run.weights.comfort,
            run.weights.road_holding,
            run.weights.comfort_measure.name(),
            run.method.name(),
            run.wall_s
        );
        if run.genes.iter().any(|g| g.axle.is_some()) {
            s.push_str(&half_car_run_table(run));
            continue;
        }
        let extra = run.genes.get(1);
        // Realisations per speed, where --target-ci made them differ.
        let adaptive = run.speeds.iter().any(|p| p.target_met.is_some());
        let constrained = !run.constraints.is_empty();
        // The road class of each slot leads the row, in a study over several classes.
        let class_column = |c: Option<String>| c.map_or(String::new(), |c| format!("{c:>5} "));
        let classes = run.speeds.iter().any(|p| p.class.is_some());
        let _ = writeln!(
            s,
            "{}{:>7} {:>10} {:>19} {:>8} {:>10} {:>10} {:>10} {:>10} {:>8} {:>8} {:>8}{}{}  a_w* / a_w cl. [m/s²] (ISO 2631-1 reactions){}",
            class_column(classes.then(|| "class".to_string())),
            "v [m/s]",
            "ks* [N/m]",
            "95% CI ks* [N/m]",
            "resolved",
            "J* [N]",
            "SE J [N]",
            "J cl. [N]",
            "ks cl.",
            "gain [%]",
            "SE gain",
            "evals",
            extra
                .as_ref()
                .map_or(String::new(), |e| format!(" {:>12}", e.parameter.name())),
            if adaptive { "  roads target" } else { "" },
            if constrained { "  feasible active" } else { "" },
        );
        for p in &run.speeds {
            let ci = p
                .ks_ci
                .map_or("-".to_string(), |c| format!("{:.0}..{:.0}", c[0], c[1]));
            let resolved = p.resolved.map_or("-", |r| if r { "yes" } else { "no" });
            let extra_v = match extra {
                Some(g) if g.parameter == Parameter::DamperScale => {
                    format!(" {:>12.4}", p.optimum.get(g))
                }
                Some(g) => format!(" {:>12.1}", p.optimum.get(g)),
                None => String::new(),
            };
            let target_v = match (adaptive, p.target_met) {
                (true, Some(met)) => {
                    format!(
                        " {:>6} {:>6}",
                        p.realisations,
                        if met { "met" } else { "NOT" }
                    )
                }
                _ => String::new(),
            };
            let feasibility_v = p.feasibility.as_ref().map_or(String::new(), |f| {
                format!(
                    " {:>9} {}",
                    if f.feasible { "yes" } else { "NO" },
                    f.active_names()
                )
            });
            let _ = writeln!(
                s,
                "{}{:>7.2} {:>10.1} {:>19} {:>8} {:>10.4} {:>10.4} {:>10.4} {:>10.0} {:>8.4} {:>8} {:>8}{}{}  {:.4} / {:.4} ({} / {}){}{}",
                class_column(p.class.map(|c| format!("{c:?}"))),
                p.speed,
                p.stiffness()[0].0,
                ci,
                resolved,
                p.opt.j,
                p.opt.j_stderr,
                p.classic.j,
                p.ks_classic,
                p.improvement_pct,
                p.improvement_stderr_pct
                    .map_or("-".to_string(), |e| format!("{e:.4}")),
                p.evaluations,
                extra_v,
                target_v,
                p.opt.a_w,
                p.classic.a_w,
                reaction_text(p.opt.a_w),
                reaction_text(p.classic.a_w),
                feasibility_v,
                failed_text(p)
            );
        }
    }
    if let Some(laws) = &out.laws {
        s.push_str(&laws_table(&laws.optima));
    }
    for n in &out.notes {
        let _ = writeln!(s, "note: {n}");
    }
    s
}

/// A half-car run's rows: per speed k_f* and k_r* with their 95 % intervals, J* against the
/// classic design, the car's J1 and J2, the body's heave and pitch, a_w at the seat, the ride
/// frequencies and their ratio (Olley's flat ride: 1.1 to 1.3), the other genes per axle, and
/// the roads and target (`--target-ci`) and feasibility (constraints) where the study has them.
fn half_car_run_table(run: &crate::study::results::ModelRun) -> String {
    let others: Vec<_> = (run.genes.iter())
        .filter(|g| g.parameter != Parameter::Stiffness)
        .collect();
    let classes = run.speeds.iter().any(|p| p.class.is_some());
    let adaptive = run.speeds.iter().any(|p| p.target_met.is_some());
    let constrained = !run.constraints.is_empty();
    let mut header: Vec<String> = classes.then(|| "class".to_string()).into_iter().collect();
    header.extend(
        [
            "v [m/s]",
            "kf* [N/m]",
            "kr* [N/m]",
            "95% CI kf*",
            "95% CI kr*",
            "resolved",
            "J* [N]",
            "SE J [N]",
            "J cl. [N]",
            "gain [%]",
            "SE gain",
            "J1* [N]",
            "J2* [N]",
            "heave* [m/s²]",
            "pitch* [rad/s²]",
            "a_w* [m/s²]",
            "f_f* [Hz]",
            "f_r* [Hz]",
            "f_r/f_f",
        ]
        .map(String::from),
    );
    header.extend(others.iter().map(|g| g.name()));
    if adaptive {
        header.extend(["roads", "target"].map(String::from));
    }
    if constrained {
        header.extend(["feasible", "active"].map(String::from));
    }
    let rows: Vec<Vec<String>> = (run.speeds.iter())
        .map(|p| {
            let k = p.stiffness();
            let ci = |i: usize| {
                k[i].1
                    .map_or("-".to_string(), |c| format!("{:.0}..{:.0}", c[0], c[1]))
            };
            let body = p.opt.body.clone().unwrap_or_default();
            let [f_f, f_r] = p.ride_frequencies_hz.unwrap_or([f64::NAN; 2]);
            let mut row: Vec<String> = p.class.map(|c| format!("{c:?}")).into_iter().collect();
            row.extend([
                format!("{:.2}", p.speed),
                format!("{:.0}", k[FRONT].0),
                format!("{:.0}", k[REAR].0),
                ci(FRONT),
                ci(REAR),
                p.resolved
                    .map_or("-", |r| if r { "yes" } else { "no" })
                    .into(),
                format!("{:.4}", p.opt.j),
                format!("{:.4}", p.opt.j_stderr),
                format!("{:.4}", p.classic.j),
                format!("{:.4}", p.improvement_pct),
                p.improvement_stderr_pct
                    .map_or("-".to_string(), |e| format!("{e:.4}")),
                format!("{:.4}", p.opt.j1),
                format!("{:.4}", p.opt.j2),
                format!("{:.4}", body.heave_rms),
                format!("{:.4}", body.pitch_rms),
                format!("{:.3}", p.opt.a_w),
                format!("{f_f:.3}"),
                format!("{f_r:.3}"),
                format!("{:.3}", f_r / f_f),
            ]);
            row.extend(others.iter().map(|g| format!("{:.4}", p.optimum.get(g))));
            if adaptive {
                row.push(p.realisations.to_string());
                row.push(match p.target_met {
                    Some(true) => "met".into(),
                    Some(false) => "NOT".into(),
                    None => "-".into(),
                });
            }
            if let (true, Some(f)) = (constrained, &p.feasibility) {
                row.push(if f.feasible { "yes" } else { "NO" }.into());
                let active = f.active_names();
                row.push(if active.is_empty() {
                    "-".into()
                } else {
                    active
                });
            }
            row
        })
        .collect();
    let width = |c: usize| {
        (std::iter::once(&header).chain(&rows))
            .filter_map(|r| r.get(c))
            .map(|t| t.chars().count())
            .max()
            .unwrap_or(0)
    };
    let line = |cells: &[String]| -> String {
        let padded: Vec<String> = (cells.iter().enumerate())
            .map(|(c, t)| format!("{}{t}", " ".repeat(width(c) - t.chars().count())))
            .collect();
        padded.join(" ")
    };
    let mut s = line(&header) + "\n";
    for (row, p) in rows.iter().zip(&run.speeds) {
        s += &format!("{}{}\n", line(row), failed_text(p));
    }
    s
}

/// Per law, objective and speed: the optimum's genes with their 95 % intervals, J*, J1, J2 and
/// the gain over the best passive design ± its paired standard error.
fn laws_table(optima: &[crate::study::laws::LawOptimum]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\ncontrol laws against the best passive design (same roads)\n{:<19} {:<8} {:>7} {:>10} {:>10} {:>10} {:>9} {:>9}  genes* [95% CI]",
        "law", "J", "v [m/s]", "J* [N]", "J1* [N]", "J2* [N]", "gain [%]", "SE gain"
    );
    for o in optima {
        let genes: Vec<String> = o
            .genes
            .iter()
            .map(|g| {
                let ci =
                    g.ci.map_or("-".to_string(), |c| format!("{:.4}..{:.4}", c[0], c[1]));
                format!(
                    "{} {:.4} [{ci}]",
                    g.parameter.name(),
                    o.optimum.get(g.parameter)
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "{:<19} {:<8} {:>7.2} {:>10.4} {:>10.4} {:>10.4} {:>9.3} {:>9}  {}",
            o.law.name(),
            o.objective.name(),
            o.speed,
            o.opt.j,
            o.opt.j1,
            o.opt.j2,
            o.gain_pct,
            o.gain_stderr_pct
                .map_or("-".to_string(), |e| format!("{e:.3}")),
            genes.join(", ")
        );
    }
    s
}

/// "  (optimum: 2 of 8 roads failed; classic: 1 of 8 roads failed)" where roads failed, else "".
fn failed_text(p: &crate::study::results::SpeedOptimum) -> String {
    let parts: Vec<String> = [("optimum", &p.opt), ("classic", &p.classic)]
        .into_iter()
        .filter(|(_, s)| s.failed > 0)
        .map(|(name, s)| format!("{name}: {} of {} roads failed", s.failed, p.realisations))
        .collect();
    match parts.is_empty() {
        true => String::new(),
        false => format!("  ({})", parts.join("; ")),
    }
}
