//! What the commands compute, in layers: bulk objectives that score a population in one call
//! ([`objective`]), the executor that drives ask/tell optimisers over every speed ([`executor`]),
//! the pure post-processing of per-road metrics ([`crate::stats`]), the stages (the weighted
//! runs in [`weighted`], the comparison of laws in [`laws`], the fronts in [`pareto`]), and the
//! study's one entry point that plans and runs them ([`plan()`], [`run()`]).

pub mod executor;
pub mod journal;
pub mod laws;
pub mod merge;
pub mod objective;
pub mod pareto;
pub mod plan;
pub mod results;
pub mod weighted;

pub use plan::{plan, run, Outcome, Plan};

use results::ModelRun;

/// What a study says about its own answer: whether each schedule is resolved by its confidence
/// intervals, and where the optimum sits on a bound.
/// Over several road classes, each class of a run is said apart.
pub fn notes(runs: &[ModelRun], realisations: usize) -> Vec<String> {
    let mut notes = Vec::new();
    if realisations == 1 && runs.iter().any(|r| r.method == crate::config::Method::Time) {
        notes.push("one road realisation gives no confidence interval: no bootstrap, and no schedule is called resolved (use --roads, or several measured roads)".to_string());
    }
    let per_class = runs
        .iter()
        .flat_map(|whole| whole.by_class().into_iter().map(move |r| (whole, r)));
    for (whole, r) in per_class {
        let r = &r;
        let label = r.label();
        let realisations = realisations_text(r, realisations);
        let flags: Vec<bool> = r.speeds.iter().filter_map(|s| s.resolved).collect();
        let ks = match r.genes.iter().any(|g| g.axle.is_some()) {
            true => "kf* or kr*",
            false => "ks*",
        };
        if !flags.is_empty() {
            let ok = flags.iter().filter(|&&f| f).count();
            notes.push(if ok == flags.len() {
                format!("{label}: with {realisations} realisations every 95 % interval of {ks} is narrower than its change to the neighbouring speeds: the schedule is resolved")
            } else {
                format!("{label}: at {} of {} speeds a 95 % interval of {ks} is wider than its change to the neighbouring speeds: the schedule is NOT resolved with {realisations} realisations; use more (--roads)", flags.len() - ok, flags.len())
            });
        }
        notes.extend(olley_note(r, &label));
        // The half-step check covers every class of a run: said once, with its first class.
        let first_class =
            r.speeds.first().map(|s| s.class) == whole.speeds.first().map(|s| s.class);
        if let Some(a) = whole.accuracy.as_ref().filter(|_| first_class) {
            let label = whole.label();
            let worst = a.max_rel_change_j1.max(a.max_rel_change_j2);
            notes.push(format!(
                "{label}: the optima re-run at half the step change J1 by {:.1e} and J2 by {:.1e} at most ({} trajectories{}){}",
                a.max_rel_change_j1,
                a.max_rel_change_j2,
                a.trajectories,
                if a.failed > 0 { format!(", {} failed", a.failed) } else { String::new() },
                if worst > 1e-4 { ": above 1e-4, use a smaller --dt" } else { "" }
            ));
        }
        notes.extend(failure_note(r, &label));
        if let Some(note) = target_note(r, &label) {
            notes.push(note);
        }
        notes.extend(constraint_notes(r, &label));
        for gene in &r.genes {
            let at_bound: Vec<String> = r
                .speeds
                .iter()
                .filter(|s| gene.on_bound(s.optimum.get(gene)))
                .map(|s| format!("{}", s.speed))
                .collect();
            if !at_bound.is_empty() {
                notes.push(format!(
                    "{label}: {}* is on a bound of [{}, {}] at {} m/s: the optimum may lie beyond it (widen the search bounds)",
                    gene.name(),
                    gene.low,
                    gene.high,
                    at_bound.join(", ")
                ));
            }
        }
        let worse: Vec<String> = r
            .speeds
            .iter()
            .filter(|s| s.improvement_pct < 0.0)
            .map(|s| format!("{}", s.speed))
            .collect();
        if !worse.is_empty() {
            notes.push(format!(
                "{label}: the optimum is not better than the classic value at {} m/s",
                worse.join(", ")
            ));
        }
    }
    notes
}

/// The half car: at which speeds the optimum's rear-to-front ride-frequency ratio lies within
/// Olley's flat-ride band, below it or above it (a reference, not a constraint).
fn olley_note(r: &ModelRun, label: &str) -> Option<String> {
    use crate::model::half_car::OLLEY_BAND;
    let ratios: Vec<(f64, f64)> = (r.speeds.iter())
        .filter_map(|s| s.ride_frequencies_hz.map(|[f, r]| (s.speed, r / f)))
        .collect();
    if ratios.is_empty() {
        return None;
    }
    let at = |keep: &dyn Fn(f64) -> bool| -> Vec<String> {
        (ratios.iter())
            .filter(|(_, q)| keep(*q))
            .map(|(v, q)| format!("{v} ({q:.3})"))
            .collect()
    };
    let [lo, hi] = OLLEY_BAND;
    let parts: Vec<String> = [
        ("within", at(&|q| (lo..=hi).contains(&q))),
        ("below", at(&|q| q < lo)),
        ("above", at(&|q| q > hi)),
    ]
    .into_iter()
    .filter(|(_, speeds)| !speeds.is_empty())
    .map(|(where_, speeds)| format!("{where_} it at {} m/s", speeds.join(", ")))
    .collect();
    Some(format!(
        "{label}: the optimum's f_r/f_f against Olley's flat ride (rear {:.0}–{:.0} % above front, a reference): {}",
        100.0 * (lo - 1.0),
        100.0 * (hi - 1.0),
        parts.join("; ")
    ))
}

/// Where no design met the limits: one line per run naming the speeds, the least-violating
/// design reported in place of an optimum (per road class over several). Empty without
/// constraints or when all are feasible.
pub fn infeasible_notes(runs: &[ModelRun]) -> Vec<String> {
    runs.iter()
        .flat_map(ModelRun::by_class)
        .filter_map(|r| {
            let at: Vec<String> = r
                .speeds
                .iter()
                .filter_map(|s| {
                    let f = s.feasibility.as_ref()?;
                    (!f.feasible).then(|| format!("{} m/s (violation {:.3e})", s.speed, f.violation))
                })
                .collect();
            (!at.is_empty()).then(|| {
                format!(
                    "{}: NO feasible design at {}: the least-violating design found is reported instead of an optimum",
                    r.label(),
                    at.join(", ")
                )
            })
        })
        .collect()
}

/// Under constraints: which limits are active where, that the frequency domain's peak travel
/// and lift-off are Gaussian-tail estimates, and where no design is feasible.
fn constraint_notes(r: &ModelRun, label: &str) -> Vec<String> {
    use crate::model::constraints::{self, Constraint};
    let limits = r.constraints.limits();
    if limits.is_empty() {
        return Vec::new();
    }
    let mut notes = Vec::new();
    for (c, limit) in &limits {
        let at: Vec<String> = r
            .speeds
            .iter()
            .filter(|s| s.feasibility.as_ref().is_some_and(|f| f.active.contains(c)))
            .map(|s| format!("{}", s.speed))
            .collect();
        if !at.is_empty() {
            notes.push(format!(
                "{label}: the limit {} <= {limit} is active (within {} % of it, or exceeded) at {} m/s",
                c.name(),
                100.0 * constraints::ACTIVE_TOLERANCE,
                at.join(", ")
            ));
        }
    }
    let gaussian = limits
        .iter()
        .any(|(c, _)| matches!(c, Constraint::TravelPeak | Constraint::LiftOff));
    if r.method == crate::config::Method::Freq && gaussian {
        notes.push(format!(
            "{label}: in the frequency domain the peak travel and the lift-off fraction are Gaussian-tail estimates: the peak is {} × the RMS travel (|x| exceeds it 0.27 % of the time), lift-off is P(tyre load > static wheel load)",
            constraints::GAUSSIAN_PEAK_SIGMAS
        ));
    }
    notes.extend(infeasible_notes(std::slice::from_ref(r)));
    notes
}

/// "8" or, where the speeds used different numbers (`--target-ci`), "up to 512".
fn realisations_text(r: &ModelRun, fixed: usize) -> String {
    let counts = r.speeds.iter().map(|s| s.realisations);
    match (counts.clone().min(), counts.max()) {
        (Some(lo), Some(hi)) if lo != hi => format!("up to {hi}"),
        (Some(n), _) if n > 0 => n.to_string(),
        _ => fixed.to_string(),
    }
}

/// Where roads failed: at which speeds and how many, for the optimum and the classic design.
fn failure_note(r: &ModelRun, label: &str) -> Option<String> {
    let speeds: Vec<String> = (r.speeds.iter())
        .filter(|s| s.opt.failed + s.classic.failed > 0)
        .map(|s| {
            let n = s.realisations;
            let (o, c) = (s.opt.failed, s.classic.failed);
            format!(
                "{} m/s ({o} of {n} for the optimum, {c} of {n} for the classic)",
                s.speed
            )
        })
        .collect();
    (!speeds.is_empty()).then(|| format!(
        "{label}: roads failed (non-finite, or travel above {} m) at {}: they are left out of the means, and those speeds are not called resolved",
        crate::model::objective::TRAVEL_LIMIT,
        speeds.join(", ")
    ))
}

/// With `--target-ci`: per speed, the realisations used and whether the interval met the target.
fn target_note(r: &ModelRun, label: &str) -> Option<String> {
    let list = |met: bool| -> Vec<String> {
        r.speeds
            .iter()
            .filter(|s| s.target_met == Some(met))
            .map(|s| format!("{} m/s ({} roads)", s.speed, s.realisations))
            .collect()
    };
    let (met, unmet) = (list(true), list(false));
    if met.is_empty() && unmet.is_empty() {
        return None;
    }
    let mut note = format!("{label}: target interval");
    if !met.is_empty() {
        note.push_str(&format!(" met at {}", met.join(", ")));
    }
    if !unmet.is_empty() {
        note.push_str(&format!(
            "{} NOT met at {} (--max-roads reached)",
            if met.is_empty() { "" } else { ";" },
            unmet.join(", ")
        ));
    }
    Some(note)
}
