//! The half car's figures: the optimal stiffness per axle against speed, the ratio of the ride
//! frequencies against Olley's flat-ride band, and the wheelbase filter.

use super::data::{
    ramp, run_color, speed_span, Axis, Band, Figure, Panel, Rgb, Series, Stroke, BLUE, GREEN,
    ORANGE, RED,
};
use crate::model::half_car::{Position, FRONT, OLLEY_BAND, REAR};
use crate::model::{HalfCar, Model};
use crate::output::files::StudyOutput;
use crate::study::results::ModelRun;

/// The colour of an axle's curves: front blue, rear orange.
fn axle_color(axle: Position) -> Rgb {
    match axle {
        Position::Front => BLUE,
        Position::Rear => ORANGE,
    }
}

/// Linear dashed, MR solid, as in the quarter car's figures.
fn model_stroke(model: Model) -> Stroke {
    match model {
        Model::Linear => Stroke::Dashed,
        Model::Mr => Stroke::Solid,
    }
}

/// k_f* and k_r* against speed per run, each axle's 95 % bootstrap interval shaded, the classic
/// k_s dotted.
pub fn axle_ks_figure(out: &StudyOutput, title: String) -> Figure {
    let mut bands = Vec::new();
    let mut series = Vec::new();
    for r in &out.runs {
        for axle in Position::BOTH {
            let i = axle.index();
            let name = format!("k_{}*, {}", &axle.name()[..1], r.label());
            let ci: Vec<(f64, f64, f64)> = (r.speeds.iter())
                .filter_map(|s| s.axle_ks_ci.map(|c| (s.speed, c[i][0], c[i][1])))
                .collect();
            if !ci.is_empty() {
                bands.push(Band {
                    label: format!("95 % interval of {name}"),
                    points: ci,
                    color: axle_color(axle),
                });
            }
            let points = (r.speeds.iter())
                .map(|s| (s.speed, s.stiffness()[i].0))
                .collect();
            series.push(
                Series::line(
                    format!("{name} ({})", r.method.name()),
                    points,
                    axle_color(axle),
                )
                .stroke(model_stroke(r.model))
                .markers(),
            );
        }
    }
    let (lo, hi) = speed_span(&out.runs);
    let mut classic: Vec<f64> = out
        .runs
        .iter()
        .filter_map(|r| r.speeds.first())
        .map(|s| s.ks_classic)
        .collect();
    classic.dedup();
    for ks in classic {
        series.push(
            Series::line(
                format!("classic k_s = {ks} N/m at both axles"),
                vec![(lo, ks), (hi, ks)],
                GREEN,
            )
            .stroke(Stroke::Dotted)
            .width(2),
        );
    }
    Figure::new(
        "ks_opt.svg",
        "Optimal k_f* (front, blue) and k_r* (rear, orange) vs speed (linear dashed, MR solid)"
            .into(),
        vec![Panel {
            title,
            x: Axis::linear("speed v [m/s]"),
            y: Axis::linear("k [N/m]"),
            bands,
            series,
        }],
    )
}

/// The optimum's rear-to-front ride-frequency ratio f_r*/f_f* against speed per run, beside
/// Olley's flat-ride band (shaded) and the classic design's ratio (dotted). None without a
/// half-car run.
pub fn olley_figure(out: &StudyOutput) -> Option<Figure> {
    let ratio = |f: [f64; 2]| f[REAR] / f[FRONT];
    let runs: Vec<&ModelRun> = (out.runs.iter())
        .filter(|r| r.speeds.iter().any(|s| s.ride_frequencies_hz.is_some()))
        .collect();
    let (lo, hi) = speed_span(runs.iter().copied());
    if runs.is_empty() {
        return None;
    }
    let mut series: Vec<Series> = runs
        .iter()
        .map(|r| {
            let points = (r.speeds.iter())
                .filter_map(|s| Some((s.speed, ratio(s.ride_frequencies_hz?))))
                .collect();
            Series::line(
                format!("f_r*/f_f*, {}", r.label()),
                points,
                run_color(r.model, r.objective),
            )
            .stroke(model_stroke(r.model))
            .markers()
        })
        .collect();
    let mut classics: Vec<f64> = (runs.iter())
        .filter_map(|r| Some(r.speeds.first()?.ks_classic))
        .collect();
    classics.dedup();
    for ks in classics {
        let design = out.config.vehicle_design(ks);
        let classic = ratio(out.config.half_car.ride_frequencies(design.half_car()?));
        series.push(
            Series::line(
                format!("classic k_s = {ks} N/m at both axles ({classic:.3})"),
                vec![(lo, classic), (hi, classic)],
                RED,
            )
            .stroke(Stroke::Dotted)
            .width(2),
        );
    }
    Some(Figure::new(
        "ride_frequency_ratio.svg",
        "Rear-to-front ride frequency ratio of the optimum vs speed, beside Olley's flat ride (rear 10–30 % above front, shaded)".into(),
        vec![Panel {
            title: String::new(),
            x: Axis::linear("speed v [m/s]"),
            y: Axis::linear("f_r / f_f"),
            bands: vec![Band {
                label: format!("Olley's flat ride, {} to {}", OLLEY_BAND[0], OLLEY_BAND[1]),
                points: vec![(lo, OLLEY_BAND[0], OLLEY_BAND[1]), (hi, OLLEY_BAND[0], OLLEY_BAND[1])],
                color: GREEN,
            }],
            series,
        }],
    ))
}

/// The wheelbase filter at three speeds (the study's lowest, middle and highest): a road wave of
/// frequency f reaches the rear axle L/v after the front, so it excites heave by
/// |cos(π f L/v)| and pitch by |sin(π f L/v)| (MODEL.md §9), against f from 0.1 to 20 Hz.
pub fn wheelbase_filter_figure(car: &HalfCar, speeds: &[f64]) -> Option<Figure> {
    let chosen = three_speeds(speeds)?;
    let wheelbase = car.wheelbase();
    let frequencies: Vec<f64> = (0..=800)
        .map(|i| 0.1 * 200f64.powf(i as f64 / 800.0))
        .collect();
    let panel = |title: &str, gain: fn(f64) -> f64| Panel {
        title: title.into(),
        x: Axis::log("road input frequency f [Hz]"),
        y: Axis::linear("gain"),
        bands: Vec::new(),
        series: (chosen.iter().enumerate())
            .map(|(k, &v)| {
                let points = (frequencies.iter())
                    .map(|&f| (f, gain(std::f64::consts::PI * f * wheelbase / v)))
                    .collect();
                Series::line(format!("{v} m/s"), points, ramp(k, chosen.len()))
            })
            .collect(),
    };
    Some(Figure::new(
        "wheelbase_filter.svg",
        format!("The wheelbase filter, L = {wheelbase} m: the gain of a road wave's input to heave and to pitch"),
        vec![
            panel("heave |cos(π f L/v)|", |x| x.cos().abs()),
            panel("pitch |sin(π f L/v)|", |x| x.sin().abs()),
        ],
    ))
}

/// The lowest, middle and highest of `speeds` (fewer where there are fewer); None for none.
fn three_speeds(speeds: &[f64]) -> Option<Vec<f64>> {
    let mut sorted = speeds.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.dedup();
    let (first, last) = (*sorted.first()?, *sorted.last()?);
    let mut chosen = vec![first, sorted[sorted.len() / 2], last];
    chosen.dedup();
    Some(chosen)
}
