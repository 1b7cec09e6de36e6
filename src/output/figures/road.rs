//! The road figures: the paper's Fig. 2 (profiles of class A and C), the PSD of the study's
//! roads against the target, and `suspgpu road`'s profile with its PSD.

use super::data::{num, sig4, Axis, Figure, Panel, Series, Stroke, BLUE, ORANGE};
use crate::config::RoadConfig;
use crate::error::Result;
use crate::model::road::{psd_estimate, Harmonics, PsdConvention};
use crate::model::{RoadClass, RoadProfile, RoadPsd, RoadSet};

/// The speed of the paper's Fig. 2, m/s.
pub const PAPER_FIG2_SPEED: f64 = 10.0;
/// The road classes of the paper's Fig. 2 (S(Ω0) = 16e-6 and 256e-6 m³, paper PSD).
pub const PAPER_FIG2_CLASSES: [RoadClass; 2] = [RoadClass::A, RoadClass::C];

/// Samples per shortest road wavelength in the drawn profiles (a drawing resolution).
const SAMPLES_PER_WAVELENGTH: f64 = 8.0;
/// Most points a drawn profile holds (the SVG stays small; a panel is ~700 px wide).
const MAX_PROFILE_POINTS: usize = 4000;
/// Most realisations the study's PSD figure averages: more change nothing visible, and a
/// study of 10^6 roads would rebuild them all (0.5 ms each) for every plot.
pub const PSD_FIGURE_REALISATIONS: usize = 64;

/// z_r [mm] against time t [s] at `speed` over x in [0, length], sampled every `dx` m (at most
/// `MAX_PROFILE_POINTS` points).
pub fn profile_series(profile: &RoadProfile, speed: f64, length: f64, dx: f64) -> Vec<(f64, f64)> {
    let n = ((length / dx).ceil() as usize).clamp(1, MAX_PROFILE_POINTS - 1);
    (0..=n)
        .map(|j| {
            let x = length * j as f64 / n as f64;
            (x / speed, profile.at(x) * 1e3)
        })
        .collect()
}

/// The paper's Fig. 2: realisation 0 of class A and class C (paper PSD, the configured
/// harmonics and seed) against time at 10 m/s over the configured road length.
pub fn road_profiles_figure(road: &RoadConfig) -> Result<Figure> {
    road.harmonics.validate()?;
    let speed = PAPER_FIG2_SPEED;
    let dx = 1.0 / (SAMPLES_PER_WAVELENGTH * road.harmonics.max_omega());
    let mut series = Vec::new();
    for (class, color) in PAPER_FIG2_CLASSES.iter().rev().zip([ORANGE, BLUE]) {
        let psd = RoadPsd::new(PsdConvention::Paper, *class);
        let set = RoadSet::random(&psd, &road.harmonics, 1, road.seed)?;
        series.push(
            Series::line(
                format!("class {class:?}, S(Ω0) = {:.0} × 10⁻⁶ m³", psd.s0 * 1e6),
                profile_series(
                    &set.profile(0).expect("a set of one realisation"),
                    speed,
                    road.length,
                    dx,
                ),
                color,
            )
            .width(1),
        );
    }
    Ok(Figure::new(
        "road_profiles.svg",
        format!(
            "Road profiles of class A and C (paper PSD) at v = {speed} m/s: realisation 0 of {} \
             harmonics, ΔΩ = {} cycles/m, seed {}",
            road.harmonics.count,
            num(road.harmonics.d_omega),
            road.seed
        ),
        vec![Panel {
            title: String::new(),
            x: Axis::linear("time t [s]"),
            y: Axis::linear("z_r [mm]"),
            bands: Vec::new(),
            series,
        }],
    ))
}

/// Describes a PSD for a title.
pub(super) fn psd_name(road: &RoadConfig) -> String {
    match road.custom {
        Some(c) => format!(
            "custom: S(Ω0) = {:.3e} m³, Ω0 = {} cycles/m, n1 = {}, n2 = {}",
            c.s0,
            sig4(c.omega0),
            num(c.n1),
            num(c.n2)
        ),
        None => format!(
            "{}, class {:?}",
            match road.psd {
                PsdConvention::Paper => "paper",
                PsdConvention::Iso8608 => "ISO 8608",
            },
            road.class
        ),
    }
}

/// A PSD panel titled `title`: the estimate of `profiles` and the target `road.spectrum()` at
/// the same frequencies, log-log.
pub fn psd_panel(
    title: String,
    road: &RoadConfig,
    profiles: &[RoadProfile],
    harmonics: Option<&Harmonics>,
) -> Panel {
    let est = psd_estimate(profiles, harmonics);
    let target = road.spectrum();
    let points: Vec<(f64, f64)> = est
        .omega
        .iter()
        .zip(&est.psd)
        .map(|(&o, &s)| (o, s))
        .filter(|&(o, s)| o > 0.0 && s > 0.0)
        .collect();
    let target_points: Vec<(f64, f64)> = points.iter().map(|&(o, _)| (o, target.at(o))).collect();
    Panel {
        title,
        x: Axis::log("spatial frequency Ω [cycles/m]"),
        y: Axis::log("S(Ω) [m³]"),
        bands: Vec::new(),
        series: vec![
            Series::line(format!("generated: {}", est.method), points, BLUE)
                .stroke(Stroke::None)
                .markers(),
            Series::line("target S(Ω)", target_points, ORANGE)
                .stroke(Stroke::Dashed)
                .width(3),
        ],
    }
}

/// The harmonics the roads were generated from; None for a measured road.
fn harmonics_of(road: &RoadConfig, roads: &RoadSet) -> Option<Harmonics> {
    roads.harmonics().map(|_| road.harmonics_used(roads))
}

/// The study's roads: the PSD of the first [`PSD_FIGURE_REALISATIONS`] against the configured
/// spectrum (only those are built).
pub fn road_psd_figure(road: &RoadConfig, roads: &RoadSet) -> Figure {
    let shown = roads.profiles(0, PSD_FIGURE_REALISATIONS);
    let which = match shown.len() == roads.len() {
        true => format!(
            "the study's {} road realisation{}",
            roads.len(),
            if roads.len() == 1 { "" } else { "s" }
        ),
        false => format!(
            "the first {} of the study's {} road realisations",
            shown.len(),
            roads.len()
        ),
    };
    Figure::new(
        "road_psd.svg",
        format!("PSD of {which} against the target"),
        vec![psd_panel(
            psd_name(road),
            road,
            &shown,
            harmonics_of(road, roads).as_ref(),
        )],
    )
}

/// `suspgpu road`'s figure: the exported profile against time, and its PSD; `index` is a
/// realisation of `roads`.
pub fn road_export_figure(
    file: &str,
    road: &RoadConfig,
    roads: &RoadSet,
    index: usize,
    speed: f64,
    length: f64,
) -> Figure {
    let profile = roads
        .profile(index)
        .expect("a realisation of the set (road_trace checked the index)");
    let harmonics = harmonics_of(road, roads);
    let dx = match &harmonics {
        Some(h) => 1.0 / (SAMPLES_PER_WAVELENGTH * h.max_omega()),
        None => profile.spacing(),
    };
    Figure::new(
        file,
        format!(
            "Road realisation {index} ({}), v = {} m/s",
            psd_name(road),
            num(speed)
        ),
        vec![
            Panel {
                title: format!("profile over {} m", num(length)),
                x: Axis::linear("time t [s]"),
                y: Axis::linear("z_r [mm]"),
                bands: Vec::new(),
                series: vec![Series::line(
                    format!("realisation {index}"),
                    profile_series(&profile, speed, length, dx),
                    BLUE,
                )
                .width(1)],
            },
            psd_panel(
                "its PSD against the target".into(),
                road,
                std::slice::from_ref(&*profile),
                harmonics.as_ref(),
            ),
        ],
    )
}
