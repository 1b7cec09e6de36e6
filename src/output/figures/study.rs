//! The study's figures, from its output alone (so `suspgpu plot` redraws them from
//! results.json): the optimal k_s per speed (the paper's Fig. 3), J at the optimum and at the
//! classic k_s with the gain (Fig. 4, 5, 6) and the optimiser's convergence.

use super::axis::power_of_ten;
use super::data::{
    method_text, num, ramp, run_color, sig4, span, speed_span, Axis, Band, Figure, Panel, Rgb,
    Series, Stroke, BLACK, BLUE, GREY, ORANGE,
};
use super::road::{psd_name, road_profiles_figure, road_psd_figure};
use crate::config::Method;
use crate::model::objective::Summary;
use crate::model::{Model, Objective, VehicleKind};
use crate::optim::{GenerationRecord, OptimizerKind};
use crate::output::files::StudyOutput;
use crate::study::results::{ModelRun, SpeedOptimum};

/// Every figure of a study, in the order of the report, and why any was left out.
pub fn study_figures(out: &StudyOutput) -> (Vec<Figure>, Vec<String>) {
    let mut figs = Vec::new();
    let mut skipped = Vec::new();
    match road_profiles_figure(&out.config.road) {
        Ok(f) => figs.push(f),
        Err(e) => skipped.push(format!("road_profiles.svg not drawn: {e}")),
    }
    match out.config.road.build() {
        Ok(roads) => figs.push(road_psd_figure(&out.config.road, &roads)),
        Err(e) => skipped.push(format!(
            "road_psd.svg not drawn: the study's roads could not be rebuilt: {e}"
        )),
    }
    // Over several road classes, a curve (and a panel) per class of each run.
    let per_class = StudyOutput {
        runs: out.runs.iter().flat_map(ModelRun::by_class).collect(),
        ..out.clone()
    };
    figs.extend(ks_opt_figure(&per_class));
    if out.config.vehicle_kind == VehicleKind::HalfCar {
        figs.extend(super::half_car::olley_figure(&per_class));
        figs.extend(super::half_car::wheelbase_filter_figure(
            &out.config.half_car,
            &out.config.speeds.values,
        ));
    }
    figs.extend(j_figure(&per_class, Model::Linear));
    figs.extend(j_figure(&per_class, Model::Mr));
    figs.extend(j1_j2_figure(&per_class));
    figs.extend(convergence_figure(&per_class));
    figs.extend(super::pareto_figures(out));
    figs.extend(super::laws::laws_j_figure(out));
    figs.extend(super::laws::force_velocity_figure(out));
    (figs, skipped)
}

/// The paper's Fig. 3: optimal k_s against speed per run (linear dashed, MR solid, markers at
/// the speeds), the 95 % bootstrap interval shaded, the classic k_s dotted. The runs of one
/// road class of several ([`ModelRun::by_class`]) are coloured by class.
pub fn ks_opt_figure(out: &StudyOutput) -> Option<Figure> {
    if out.runs.iter().all(|r| r.speeds.is_empty()) {
        return None;
    }
    let classes = out.config.classes();
    let title = match classes.len() {
        1 => format!(
            "{} road realisations, {}",
            out.realisations,
            psd_name(&out.config.road)
        ),
        _ => format!(
            "{} road realisations at classes {} (the same phases scaled)",
            out.realisations,
            classes
                .iter()
                .map(|c| format!("{c:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    if out.config.vehicle_kind == VehicleKind::HalfCar {
        return Some(super::half_car::axle_ks_figure(out, title));
    }
    let mut bands = Vec::new();
    let mut series = Vec::new();
    let mut classic_done: Vec<(Objective, f64)> = Vec::new();
    for r in &out.runs {
        let color = match r.class() {
            Some(c) => ramp(
                classes.iter().position(|&k| k == c).unwrap_or(0),
                classes.len(),
            ),
            None => run_color(r.model, r.objective),
        };
        bands.extend(ks_interval(r, color));
        series.push(
            Series::line(
                format!("k_s*, {} ({})", r.label(), r.method.name()),
                r.speeds
                    .iter()
                    .map(|s| (s.speed, s.stiffness()[0].0))
                    .collect(),
                color,
            )
            .stroke(match r.model {
                Model::Linear => Stroke::Dashed,
                Model::Mr => Stroke::Solid,
            })
            .markers(),
        );
        let Some(ks) = r.speeds.first().map(|s| s.ks_classic) else {
            continue;
        };
        if !classic_done.contains(&(r.objective, ks)) {
            classic_done.push((r.objective, ks));
            let shared = out
                .runs
                .iter()
                .filter(|q| q.objective == r.objective)
                .count()
                > 1;
            series.push(classic_line(
                out,
                r.objective,
                ks,
                if shared { GREY } else { color },
            ));
        }
    }
    Some(Figure::new(
        "ks_opt.svg",
        "Optimal k_s* vs speed (linear dashed, MR solid)".into(),
        vec![Panel {
            title,
            x: Axis::linear("speed v [m/s]"),
            y: Axis::linear("k_s [N/m]"),
            bands,
            series,
        }],
    ))
}

/// The 95 % bootstrap interval of a run's k_s*, where it has one.
fn ks_interval(r: &ModelRun, color: Rgb) -> Option<Band> {
    let ci: Vec<(f64, f64, f64)> = r
        .speeds
        .iter()
        .filter_map(|s| s.ks_ci.map(|c| (s.speed, c[0], c[1])))
        .collect();
    (!ci.is_empty()).then(|| Band {
        label: format!("95 % interval of k_s*, {}", r.label()),
        points: ci,
        color,
    })
}

/// The classic k_s of `objective` across the study's speeds.
fn classic_line(out: &StudyOutput, objective: Objective, ks: f64, color: Rgb) -> Series {
    let (v_lo, v_hi) = speed_span(&out.runs);
    Series::line(
        format!("classic k_s = {} N/m ({})", num(ks), objective.name()),
        vec![(v_lo, ks), (v_hi, ks)],
        color,
    )
    .stroke(Stroke::Dotted)
    .width(2)
}

/// What a run's J panels show: the objective's J, which for a single objective is the one
/// term it minimises (J = J1 or J = J2), named so.
#[derive(Clone, Copy)]
struct Measure {
    symbol: &'static str,
    get: fn(&Summary) -> f64,
}

fn measure(objective: Objective) -> Measure {
    match objective {
        Objective::Mixed | Objective::Custom => Measure {
            symbol: "J",
            get: |s| s.j,
        },
        Objective::Comfort => Measure {
            symbol: "J1",
            get: |s| s.j1,
        },
        Objective::Tyre => Measure {
            symbol: "J2",
            get: |s| s.j2,
        },
    }
}

/// What a run minimises (under which control law), for a panel title.
fn objective_text(r: &ModelRun) -> String {
    let law = r
        .law
        .map_or(String::new(), |l| format!("{} control, ", l.name()));
    law + &match r.objective {
        Objective::Mixed | Objective::Custom => format!(
            "{} objective, J = {} J1 + {} J2",
            r.objective.name(),
            num(r.weights.comfort),
            num(r.weights.road_holding)
        ),
        Objective::Comfort => "comfort objective: RMS sprung-mass force J1".into(),
        Objective::Tyre => "tyre objective: RMS tyre dynamic load J2".into(),
    }
}

/// A run's J (or its single term) at the optimum and at the classic k_s against speed, ± 1
/// standard error over the roads, and beside it the gain of the optimum: the paper's figure,
/// and the difference it is about on an axis of its own.
fn run_panels(r: &ModelRun) -> [Panel; 2] {
    let m = measure(r.objective);
    let ks_classic = r.speeds.first().map_or(f64::NAN, |s| s.ks_classic);
    let at = |summary: fn(&SpeedOptimum) -> &Summary| -> Vec<(f64, f64, f64)> {
        r.speeds
            .iter()
            .map(|s| (s.speed, (m.get)(summary(s)), summary(s).j_stderr))
            .collect()
    };
    let j = Panel {
        title: objective_text(r),
        x: Axis::linear("speed v [m/s]"),
        y: Axis::linear(&format!("{} [N]", m.symbol)),
        bands: Vec::new(),
        series: vec![
            Series::with_errors(
                format!("at the classic k_s = {} N/m", num(ks_classic)),
                at(|s| &s.classic),
                ORANGE,
            )
            .stroke(Stroke::Dashed)
            .markers(),
            Series::with_errors("at the optimum k_s*", at(|s| &s.opt), BLUE).markers(),
        ],
    };
    [j, gain_panel(r, m)]
}

/// The gain (J_classic − J_opt) / J_classic of a run against speed, ± 1 paired standard error
/// (both designs drive the same roads), over the line of no gain.
fn gain_panel(r: &ModelRun, m: Measure) -> Panel {
    let (v_lo, v_hi) = speed_span([r]);
    let j = m.symbol;
    Panel {
        title: format!(
            "{} objective: gain of k_s* over the classic k_s",
            r.objective.name()
        ),
        x: Axis::linear("speed v [m/s]"),
        y: Axis::linear(&format!("gain ({j}_cl − {j}*) / {j}_cl [%]")),
        bands: Vec::new(),
        series: vec![
            Series::line("no gain", vec![(v_lo, 0.0), (v_hi, 0.0)], GREY)
                .stroke(Stroke::Dotted)
                .width(2),
            Series::with_errors(
                "gain of k_s*, ± 1 paired s.e.",
                r.speeds
                    .iter()
                    .map(|s| {
                        let e = s.improvement_stderr_pct.unwrap_or(0.0);
                        (s.speed, s.improvement_pct, e)
                    })
                    .collect(),
                BLUE,
            )
            .markers(),
        ],
    }
}

/// The paper's Fig. 4 (linear) and 5 (MR): J at the optimum and at the classic value against
/// speed, and the gain, for each objective of `model` (one row each).
pub fn j_figure(out: &StudyOutput, model: Model) -> Option<Figure> {
    let runs: Vec<&ModelRun> = out
        .runs
        .iter()
        .filter(|r| r.model == model && !r.speeds.is_empty())
        .collect();
    let first = runs.first()?;
    let (name, file) = match model {
        Model::Linear => ("Linear", "j_linear.svg"),
        Model::Mr => ("MR", "j_mr.svg"),
    };
    Some(Figure::new(
        file,
        format!(
            "{name} model ({}): J at k_s* and at the classic k_s, and the gain (± 1 s.e.)",
            method_text(first.method, out.realisations)
        ),
        runs.iter().flat_map(|r| run_panels(r)).collect(),
    ))
}

/// The paper's Fig. 6: the MR model's single-objective runs, J1 of the comfort run and J2 of
/// the tyre run, at the optimum and at the classic value, and their gains. None without those
/// runs.
pub fn j1_j2_figure(out: &StudyOutput) -> Option<Figure> {
    let panels: Vec<Panel> = [Objective::Comfort, Objective::Tyre]
        .iter()
        .filter_map(|&objective| {
            out.runs
                .iter()
                .find(|r| r.model == Model::Mr && r.objective == objective && !r.speeds.is_empty())
        })
        .flat_map(run_panels)
        .collect();
    (!panels.is_empty()).then(|| {
        Figure::new(
            "j1_j2_mr.svg",
            format!(
                "MR model, single objectives ({}): J1, J2 at k_s* and at the classic k_s, and \
                 the gain (± 1 s.e.)",
                method_text(Method::Time, out.realisations)
            ),
            panels,
        )
    })
}

/// The lowest finite best J of a speed's history: where its search ended, N.
fn final_best(s: &SpeedOptimum) -> Option<f64> {
    s.history
        .iter()
        .map(|h| h.best)
        .filter(|b| b.is_finite())
        .reduce(f64::min)
}

/// Excess of J over the speed's final best J*, 100 (J / J* − 1) %, per generation; empty
/// without a positive J*.
fn excess(s: &SpeedOptimum, of: fn(&GenerationRecord) -> f64) -> Vec<(f64, f64)> {
    let Some(last) = final_best(s).filter(|&b| b > 0.0) else {
        return Vec::new();
    };
    s.history
        .iter()
        .map(|h| (h.generation as f64, 100.0 * (of(h) / last - 1.0)))
        .filter(|p| p.1.is_finite())
        .collect()
}

/// The stretches of `points` a log axis can show (y > 0), split where y ≤ 0.
fn positive_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    points
        .split(|p| p.1 <= 0.0)
        .filter(|run| !run.is_empty())
        .map(<[_]>::to_vec)
        .collect()
}

/// The generations where `points` reach y ≤ 0 (J at the final best) from above or at the
/// start: drawn as markers at the panel's floor, as a log axis has no 0.
fn reached(points: &[(f64, f64)], floor: f64) -> Vec<(f64, f64)> {
    points
        .iter()
        .enumerate()
        .filter(|&(i, p)| p.1 <= 0.0 && (i == 0 || points[i - 1].1 > 0.0))
        .map(|(_, p)| (p.0, floor))
        .collect()
}

/// A decade below the smallest positive excess of the panel, %: where excess 0 is drawn.
fn floor_of<'a>(excesses: impl Iterator<Item = &'a Vec<(f64, f64)>>) -> f64 {
    let low = excesses
        .flatten()
        .map(|p| p.1)
        .filter(|&y| y > 0.0)
        .fold(f64::INFINITY, f64::min);
    if low.is_finite() {
        10f64.powf(low.log10().floor() - 1.0).max(f64::MIN_POSITIVE)
    } else {
        1e-3
    }
}

/// The lines of one speed: its best J (solid, labelled `label`) and mean J (dashed) as
/// excess over the final best, and markers at `floor` where the best reaches it.
fn speed_lines(
    best: &[(f64, f64)],
    mean: &[(f64, f64)],
    label: String,
    color: Rgb,
    floor: f64,
) -> Vec<Series> {
    // The legend entry stands apart: a speed at its final best from the start has no line.
    let mut lines = vec![Series::line(label, Vec::new(), color)];
    for run in positive_runs(best) {
        lines.push(Series::line("", run, color));
    }
    for run in positive_runs(mean) {
        lines.push(Series::line("", run, color).stroke(Stroke::Dashed).width(2));
    }
    lines.push(
        Series::line("", reached(best, floor), color)
            .stroke(Stroke::None)
            .markers(),
    );
    lines
}

/// One run's convergence: a colour per speed (at most 12 named in the legend).
fn convergence_panel(r: &ModelRun) -> Panel {
    let n = r.speeds.len();
    let every = n.div_ceil(12).max(1);
    let best: Vec<_> = r.speeds.iter().map(|s| excess(s, |h| h.best)).collect();
    let mean: Vec<_> = r.speeds.iter().map(|s| excess(s, |h| h.mean)).collect();
    let floor = floor_of(best.iter().chain(&mean));
    let mut series = vec![
        Series::line("best J", Vec::new(), BLACK),
        Series::line("mean J of the generation", Vec::new(), BLACK)
            .stroke(Stroke::Dashed)
            .width(2),
        Series::line(
            format!("J = J*, drawn at {} %", power_of_ten(floor.log10().round())),
            Vec::new(),
            BLACK,
        )
        .stroke(Stroke::None)
        .markers(),
    ];
    for (i, s) in r.speeds.iter().enumerate() {
        let label = if i % every == 0 || i + 1 == n {
            format!("v = {} m/s", num(s.speed))
        } else {
            String::new()
        };
        series.extend(speed_lines(&best[i], &mean[i], label, ramp(i, n), floor));
    }
    let (lo, hi) = span(r.speeds.iter().filter_map(final_best));
    Panel {
        title: format!(
            "{} ({}), J* from {} to {} N",
            r.label(),
            r.method.name(),
            sig4(lo),
            sig4(hi)
        ),
        x: Axis::linear("generation"),
        y: Axis::log("J / J* − 1 [%]"),
        bands: Vec::new(),
        series,
    }
}

/// The optimiser's convergence: best (solid) and population-mean (dashed) J per generation, one
/// colour per speed, one panel per run, as the excess over the speed's final best J* on a log
/// axis, so that speeds whose J differ by far more than their convergence share one axis and
/// the last per mille of the search stays visible.
pub fn convergence_figure(out: &StudyOutput) -> Option<Figure> {
    let panels: Vec<Panel> = out
        .runs
        .iter()
        .filter(|r| r.speeds.iter().any(|s| !s.history.is_empty()))
        .map(convergence_panel)
        .collect();
    let optimizer = match out.config.search.optimizer {
        OptimizerKind::Ga => "genetic algorithm",
        OptimizerKind::Brent => "Brent search",
    };
    (!panels.is_empty()).then(|| {
        Figure::new(
            "convergence.svg",
            format!("Convergence of the {optimizer}: excess of J over each speed's final best J*"),
            panels,
        )
    })
}
