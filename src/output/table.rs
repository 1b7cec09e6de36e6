//! Readable tables for stdout.

use crate::designs::single::SpeedResult;
use crate::model::iso2631::reaction_text;
use crate::model::{Model, Parameter};
use crate::study::objective::AccuracyCheck;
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
    /// MR model: the damper's static preload k1 x0, N (balanced at equilibrium).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damper_static_preload: Option<f64>,
}

/// The eval report as an aligned table with units.
pub fn eval_table(r: &EvalReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model {}, {} ({})", r.model.name(), r.backend, r.device);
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
        let extra = run.genes.get(1).map(|g| g.parameter);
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
                .map_or(String::new(), |e| format!(" {:>12}", e.name())),
            if adaptive { "  roads target" } else { "" },
            if constrained { "  feasible active" } else { "" },
        );
        for p in &run.speeds {
            let ci = p
                .ks_ci
                .map_or("-".to_string(), |c| format!("{:.0}..{:.0}", c[0], c[1]));
            let resolved = p.resolved.map_or("-", |r| if r { "yes" } else { "no" });
            let extra_v = match extra {
                Some(Parameter::DamperScale) => format!(" {:>12.4}", p.optimum.damper_scale),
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
                p.optimum.ks,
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
