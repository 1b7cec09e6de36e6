//! pareto_<model>.svg: one Pareto front per speed (a line through its points, one colour per
//! speed), with the paper's weighted optimum (black circle) and the classic design (grey
//! circle) of each speed on the same axes.

use super::data::{num, ramp, Axis, Figure, Panel, Series, Stroke, BLACK, GREY};
use crate::model::objective::ParetoObjective;
use crate::output::files::StudyOutput;
use crate::study::results::{FrontPoint, ParetoRun};

/// One figure per model with fronts.
pub fn pareto_figures(out: &StudyOutput) -> Vec<Figure> {
    out.pareto.iter().map(pareto_figure).collect()
}

fn axis(objective: ParetoObjective) -> Axis {
    Axis::linear(match objective {
        ParetoObjective::J1 => "J1, RMS sprung-mass force [N]",
        ParetoObjective::J2 => "J2, RMS tyre dynamic load [N]",
        ParetoObjective::TravelRms => "RMS suspension travel [m]",
        ParetoObjective::AW => "a_w, ISO 2631-1 weighted RMS acceleration [m/s²]",
    })
}

fn pareto_figure(r: &ParetoRun) -> Figure {
    let [a, b] = r.objectives;
    let at = |p: &FrontPoint| (a.value(&p.summary), b.value(&p.summary));
    let n = r.speeds.len();
    let mut series: Vec<Series> = r
        .speeds
        .iter()
        .enumerate()
        .map(|(i, s)| {
            Series::line(
                format!("front, v = {} m/s", num(s.speed)),
                s.front.iter().map(at).collect(),
                ramp(i, n),
            )
        })
        .collect();
    let marked =
        |label: &str, pick: fn(&crate::study::results::SpeedFront) -> &FrontPoint, color| {
            Series::line(label, r.speeds.iter().map(|s| at(pick(s))).collect(), color)
                .stroke(Stroke::None)
                .markers()
        };
    series.push(marked(
        "weighted optimum (0.15 J1 + 0.85 J2)",
        |s| &s.weighted,
        BLACK,
    ));
    series.push(marked("classic design", |s| &s.classic, GREY));
    Figure::new(
        &format!("pareto_{}.svg", r.model.name()),
        format!(
            "Pareto fronts of {} vs {}, {} model ({} domain)",
            a.name(),
            b.name(),
            r.model.name(),
            r.method.name()
        ),
        vec![Panel {
            title: String::new(),
            x: axis(a),
            y: axis(b),
            bands: Vec::new(),
            series,
        }],
    )
}
