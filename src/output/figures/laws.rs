//! The figures of a comparison of control laws: J* against speed per law with the gain over the
//! best passive design, and the damper's force–velocity loops.

use super::data::{
    method_text, num, Axis, Figure, Panel, Rgb, Series, Stroke, BLUE, GREEN, GREY, ORANGE, RED,
};
use crate::model::{ControlLaw, Objective};
use crate::output::files::StudyOutput;
use crate::study::laws::{ForceLoop, LawOptimum};

/// Colour of a law, the same in every figure.
fn law_color(law: ControlLaw) -> Rgb {
    match law {
        ControlLaw::Passive => GREY,
        ControlLaw::Skyhook => BLUE,
        ControlLaw::SkyhookContinuous => GREEN,
        ControlLaw::Groundhook => RED,
        ControlLaw::Hybrid => ORANGE,
    }
}

/// The laws of `optima`, in their order, each once.
fn laws_of(optima: &[&LawOptimum]) -> Vec<ControlLaw> {
    let mut laws = Vec::new();
    for o in optima {
        if !laws.contains(&o.law) {
            laws.push(o.law);
        }
    }
    laws
}

/// laws_j_mr.svg: per objective, J* against speed, one curve per law ± 1 s.e. over the roads,
/// and beside it each law's gain over the best passive design ± 1 paired s.e. None without a
/// comparison of laws.
pub fn laws_j_figure(out: &StudyOutput) -> Option<Figure> {
    let optima = &out.laws.as_ref()?.optima;
    let mut objectives: Vec<Objective> = Vec::new();
    for o in optima {
        if !objectives.contains(&o.objective) {
            objectives.push(o.objective);
        }
    }
    let panels = objectives
        .iter()
        .flat_map(|&objective| {
            let of: Vec<&LawOptimum> = optima.iter().filter(|o| o.objective == objective).collect();
            objective_panels(objective, &of)
        })
        .collect();
    let method = out
        .runs
        .first()
        .map(|r| method_text(r.method, out.realisations))?;
    Some(Figure::new(
        "laws_j_mr.svg",
        format!("MR model ({method}): J* of each control law's optimum, and its gain over the best passive design"),
        panels,
    ))
}

/// J* per law, and the gain per law (the passive law's, 0 by definition, as the line of no gain).
fn objective_panels(objective: Objective, optima: &[&LawOptimum]) -> [Panel; 2] {
    let laws = laws_of(optima);
    let curve = |law: ControlLaw, value: fn(&LawOptimum) -> (f64, f64)| -> Vec<(f64, f64, f64)> {
        optima
            .iter()
            .filter(|o| o.law == law)
            .map(|o| {
                let (y, e) = value(o);
                (o.speed, y, e)
            })
            .collect()
    };
    let j = Panel {
        title: format!("{} objective: J* per law, ± 1 s.e.", objective.name()),
        x: Axis::linear("speed v [m/s]"),
        y: Axis::linear("J* [N]"),
        bands: Vec::new(),
        series: laws
            .iter()
            .map(|&l| {
                Series::with_errors(
                    l.name(),
                    curve(l, |o| (o.opt.j, o.opt.j_stderr)),
                    law_color(l),
                )
                .markers()
            })
            .collect(),
    };
    let gain = Panel {
        title: format!(
            "{} objective: gain over the best passive design, ± 1 paired s.e.",
            objective.name()
        ),
        x: Axis::linear("speed v [m/s]"),
        y: Axis::linear("gain (J_passive − J*) / J_passive [%]"),
        bands: Vec::new(),
        series: laws
            .iter()
            .map(|&l| {
                let series = Series::with_errors(
                    l.name(),
                    curve(l, |o| (o.gain_pct, o.gain_stderr_pct.unwrap_or(0.0))),
                    law_color(l),
                );
                match l {
                    ControlLaw::Passive => series.stroke(Stroke::Dotted).width(2),
                    _ => series.markers(),
                }
            })
            .collect(),
    };
    [j, gain]
}

/// force_velocity.svg: the damper force F against the stroke velocity ẋ over the last seconds
/// of one road at one speed, the best passive design's loop and the best law's overlaid. None
/// without the loops.
pub fn force_velocity_figure(out: &StudyOutput) -> Option<Figure> {
    let fv = out.laws.as_ref()?.force_velocity.as_ref()?;
    let series = fv.loops.iter().map(loop_series).collect();
    Some(Figure::new(
        "force_velocity.svg",
        format!(
            "Damper force against stroke velocity at {} m/s, road {}, last {} s",
            num(fv.speed),
            fv.road,
            num(fv.window)
        ),
        vec![Panel {
            title: String::new(),
            x: Axis::linear("stroke velocity ẋ = ż_s − ż_u [m/s]"),
            y: Axis::linear("damper force F [N]"),
            bands: Vec::new(),
            series,
        }],
    ))
}

/// One loop as a line through its nodes, labelled with its law and its k_s.
fn loop_series(l: &ForceLoop) -> Series {
    Series::line(
        format!("{}, k_s = {} N/m", l.law.name(), num(l.design.ks.round())),
        l.stroke_velocity
            .iter()
            .copied()
            .zip(l.force.iter().copied())
            .collect(),
        law_color(l.law),
    )
    .width(2)
}
