//! What the commands compute, in layers: bulk objectives that score a population in one call
//! ([`objective`]), the executor that drives ask/tell optimisers over every speed ([`executor`]),
//! the pure post-processing of per-road metrics ([`analysis`]), and the study that composes them
//! ([`run`]); one design evaluated per speed for `eval` ([`single`]).

pub mod analysis;
pub mod executor;
pub mod objective;
pub mod run;
pub mod single;
pub mod space;

use run::ModelRun;

/// What a study says about its own answer: whether each schedule is resolved by its confidence
/// intervals, and where the optimum sits on a bound.
pub fn notes(runs: &[ModelRun], realisations: usize) -> Vec<String> {
    let mut notes = Vec::new();
    if realisations == 1 && runs.iter().any(|r| r.method == crate::config::Method::Time) {
        notes.push("one road realisation gives no confidence interval: no bootstrap, and no schedule is called resolved (use --roads, or several measured roads)".to_string());
    }
    for r in runs {
        let label = r.label();
        let flags: Vec<bool> = r.speeds.iter().filter_map(|s| s.resolved).collect();
        if !flags.is_empty() {
            let ok = flags.iter().filter(|&&f| f).count();
            notes.push(if ok == flags.len() {
                format!("{label}: with {realisations} realisations every 95 % interval of ks* is narrower than the change of ks* to the neighbouring speeds: the schedule is resolved")
            } else {
                format!("{label}: at {} of {} speeds the 95 % interval of ks* is wider than the change of ks* to the neighbouring speeds: the schedule is NOT resolved with {realisations} realisations; use more (--roads)", flags.len() - ok, flags.len())
            });
        }
        if let Some(a) = &r.accuracy {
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
        for gene in &r.genes {
            let at_bound: Vec<String> = r
                .speeds
                .iter()
                .filter(|s| gene.on_bound(s.optimum.get(gene.parameter)))
                .map(|s| format!("{}", s.speed))
                .collect();
            if !at_bound.is_empty() {
                notes.push(format!(
                    "{label}: {}* is on a bound of [{}, {}] at {} m/s: the optimum may lie beyond it (widen the search bounds)",
                    gene.parameter.name(),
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
