//! What the commands compute: one design evaluated per speed (`eval`), and the optimisation
//! study (`run`).

pub mod run;
pub mod single;

use run::ModelRun;

/// What a study says about its own answer: whether each schedule is resolved by its confidence
/// intervals, and where the optimum sits on a bound.
pub fn notes(runs: &[ModelRun], realisations: usize) -> Vec<String> {
    let mut notes = Vec::new();
    for r in runs {
        let label = format!("{} {}", r.model.name(), r.objective);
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
                .filter(|s| {
                    let v = run::gene_value(&s.optimum, &gene.name);
                    (v - gene.low).abs() < 1e-6 * gene.low
                        || (v - gene.high).abs() < 1e-6 * gene.high
                })
                .map(|s| format!("{}", s.speed))
                .collect();
            if !at_bound.is_empty() {
                notes.push(format!(
                    "{label}: {}* is on a bound of [{}, {}] at {} m/s: the optimum may lie beyond it (widen the search bounds)",
                    gene.name,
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
