//! The study's figures as SVG (plotters, SVG backend only: no fonts are loaded, the viewer
//! renders the text).
//!
//! Each figure is first built as plain data ([`Figure`]: panels of series, bands and error bars,
//! with the quantities and units of the axes) by a pure function of the study output or of the
//! road model, then drawn by [`render`]. Every number drawn comes from the study output or from
//! the road model; the tests check the data of a figure against the model, and the SVG against
//! the data.
//!
//! | file | what | paper |
//! | --- | --- | --- |
//! | road_profiles.svg | z_r(t) of one realisation of class A and class C at 10 m/s | Fig. 2 |
//! | road_psd.svg | periodogram of the study's realisations against the target PSD | |
//! | ks_opt.svg | optimal k_s vs speed, linear dashed, MR solid, 95 % interval shaded | Fig. 3 |
//! | j_linear.svg, j_mr.svg | J at the optimum and at the classic k_s vs speed, ± 1 s.e. | Fig. 4, 5 |
//! | j1_j2_mr.svg | J1 of the comfort run and J2 of the tyre run, MR model | Fig. 6 |
//! | convergence.svg | best and mean J per generation, one line per speed, one panel per run | |

use crate::config::RoadConfig;
use crate::error::{Error, Result};
use crate::model::road::{Harmonics, PsdConvention};
use crate::model::{Model, Objective, RoadClass, RoadProfile, RoadPsd, RoadSet};
use crate::output::files::{write_atomic, StudyOutput};
use crate::study::run::ModelRun;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use rustfft::num_complex::Complex;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// The speed of the paper's Fig. 2, m/s.
pub const PAPER_FIG2_SPEED: f64 = 10.0;
/// The road classes of the paper's Fig. 2 (S(Ω0) = 16e-6 and 256e-6 m³, paper PSD).
pub const PAPER_FIG2_CLASSES: [RoadClass; 2] = [RoadClass::A, RoadClass::C];

/// Samples per shortest road wavelength in the drawn profiles (a drawing resolution).
const SAMPLES_PER_WAVELENGTH: f64 = 8.0;
/// Most points a drawn profile holds (the SVG stays small; a panel is ~600 px wide).
const MAX_PROFILE_POINTS: usize = 4000;

/// Pixel size of one panel, and of the figure title.
const PANEL_W: u32 = 760;
const PANEL_H: u32 = 440;
const TITLE_H: u32 = 36;
const FONT: &str = "sans-serif";
/// Longest line of a legend label, characters.
const LEGEND_CHARS: usize = 34;

/// Colours (RGB).
pub type Rgb = [u8; 3];
const BLACK_RGB: Rgb = [0, 0, 0];
const BLUE: Rgb = [31, 119, 180];
const ORANGE: Rgb = [255, 127, 14];
const GREEN: Rgb = [44, 160, 44];
const RED: Rgb = [214, 39, 40];
const PURPLE: Rgb = [148, 103, 189];
const OLIVE: Rgb = [128, 128, 0];
const CYAN: Rgb = [23, 160, 180];
const BROWN: Rgb = [140, 86, 75];
const GREY: Rgb = [90, 90, 90];

/// How a series' line is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    Solid,
    Dashed,
    Dotted,
    /// Markers only.
    None,
}

/// A line (and/or markers) through data points, with optional vertical error bars.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; empty: not in the legend.
    pub label: String,
    /// (x, y) in the units of the axes; only finite points are kept.
    pub points: Vec<(f64, f64)>,
    pub color: Rgb,
    pub stroke: Stroke,
    pub width: u32,
    /// A filled circle at every point.
    pub markers: bool,
    /// Half-width of the error bar at each point (same length as `points`, or empty); bars of
    /// zero width are not drawn.
    pub errors: Vec<f64>,
}

impl Series {
    /// A line through the finite points of `points`.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: Rgb) -> Self {
        Series {
            label: label.into(),
            points: points
                .into_iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect(),
            color,
            stroke: Stroke::Solid,
            width: 2,
            markers: false,
            errors: Vec::new(),
        }
    }

    /// Points with ± errors (dropped together with non-finite points).
    pub fn with_errors(label: impl Into<String>, points: Vec<(f64, f64, f64)>, color: Rgb) -> Self {
        let kept: Vec<(f64, f64, f64)> = points
            .into_iter()
            .filter(|(x, y, _)| x.is_finite() && y.is_finite())
            .collect();
        Series {
            errors: kept
                .iter()
                .map(|p| if p.2.is_finite() { p.2.max(0.0) } else { 0.0 })
                .collect(),
            ..Series::line(label, kept.iter().map(|p| (p.0, p.1)).collect(), color)
        }
    }

    fn stroke(mut self, stroke: Stroke) -> Self {
        self.stroke = stroke;
        self
    }

    fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }

    fn markers(mut self) -> Self {
        self.markers = true;
        self
    }
}

/// A shaded interval [low, high] over x.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    pub label: String,
    /// (x, low, high).
    pub points: Vec<(f64, f64, f64)>,
    pub color: Rgb,
}

/// An axis: the quantity with its unit, and whether it is logarithmic.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub label: String,
    pub log: bool,
}

impl Axis {
    pub fn linear(label: &str) -> Self {
        Axis {
            label: label.into(),
            log: false,
        }
    }

    pub fn log(label: &str) -> Self {
        Axis {
            label: label.into(),
            log: true,
        }
    }
}

/// One chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub bands: Vec<Band>,
    pub series: Vec<Series>,
}

/// One SVG file: a title over one or more panels (two per row).
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// File name, e.g. "ks_opt.svg".
    pub file: String,
    pub title: String,
    pub panels: Vec<Panel>,
}

/// A drawn figure: its file name, title and SVG text.
#[derive(Clone, Debug)]
pub struct Rendered {
    pub file: String,
    pub title: String,
    pub svg: String,
}

/// `#RRGGBB`, as the SVG backend writes colours.
pub fn color_hex(c: Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

/// Colour of a run (model and objective), the same in every figure.
fn run_color(model: Model, objective: Objective) -> Rgb {
    match (model, objective) {
        (Model::Linear, Objective::Mixed) => BLUE,
        (Model::Mr, Objective::Mixed) => ORANGE,
        (Model::Linear, Objective::Comfort) => GREEN,
        (Model::Mr, Objective::Comfort) => OLIVE,
        (Model::Linear, Objective::Tyre) => RED,
        (Model::Mr, Objective::Tyre) => PURPLE,
        (Model::Linear, Objective::Custom) => CYAN,
        (Model::Mr, Objective::Custom) => BROWN,
    }
}

/// Colour `i` of `n` along a blue → red ramp (speeds, in order).
fn ramp(i: usize, n: usize) -> Rgb {
    let f = if n > 1 {
        i as f64 / (n - 1) as f64
    } else {
        0.0
    };
    // Hue 240° (blue) to 0° (red) at full saturation, value 0.8.
    let h = (1.0 - f) * 240.0 / 60.0;
    let v = 0.8;
    let x = v * (1.0 - ((h % 2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (v, x, 0.0),
        1 => (x, v, 0.0),
        2 => (0.0, v, x),
        3 => (0.0, x, v),
        _ => (x, 0.0, v),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

// ---------------------------------------------------------------------------------------------
// Roads
// ---------------------------------------------------------------------------------------------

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
                profile_series(&set.profiles[0], speed, road.length, dx),
                color,
            )
            .width(1),
        );
    }
    Ok(Figure {
        file: "road_profiles.svg".into(),
        title: format!(
            "Road profiles of class A and C (paper PSD), v = {speed} m/s, seed {}",
            road.seed
        ),
        panels: vec![Panel {
            title: format!(
                "realisation 0 of {} harmonics, ΔΩ = {} cycles/m",
                road.harmonics.count, road.harmonics.d_omega
            ),
            x: Axis::linear("time t [s]"),
            y: Axis::linear("z_r [mm]"),
            bands: Vec::new(),
            series,
        }],
    })
}

/// A PSD estimated from road profiles.
#[derive(Clone, Debug, PartialEq)]
pub struct PsdEstimate {
    /// Spatial frequencies Ω, cycles/m.
    pub omega: Vec<f64>,
    /// Mean estimate S(Ω) over the profiles, m³.
    pub psd: Vec<f64>,
    /// How it was estimated (for the legend).
    pub method: String,
}

/// The PSD of road profiles. Harmonic roads (`harmonics` given) are periodic with period
/// 1/ΔΩ: each is sampled over exactly one period and its periodogram S(Ω_k) = 2 |Z_k|² /
/// (M² ΔΩ) is read at the harmonics Ω_k = k ΔΩ, k = 1..N (exact for a sum of harmonics, so
/// this checks the generator). Other profiles (measured) get a Welch estimate over their
/// length: Hann-windowed segments of a power of two samples, half overlapping, at least four.
pub fn psd_estimate(profiles: &[RoadProfile], harmonics: Option<&Harmonics>) -> PsdEstimate {
    match harmonics {
        Some(h) => periodogram(profiles, h),
        None => welch(profiles),
    }
}

fn periodogram(profiles: &[RoadProfile], h: &Harmonics) -> PsdEstimate {
    let m = (8 * h.count).next_power_of_two().max(64);
    let bins = h.count.min(m / 2 - 1);
    let fft = rustfft::FftPlanner::new().plan_fft_forward(m);
    let mut sum = vec![0.0; bins];
    for p in profiles {
        let mut z: Vec<Complex<f64>> = (0..m)
            .map(|j| Complex::new(p.at(j as f64 / (m as f64 * h.d_omega)), 0.0))
            .collect();
        fft.process(&mut z);
        for (k, s) in sum.iter_mut().enumerate() {
            *s += 2.0 * z[k + 1].norm_sqr() / ((m * m) as f64 * h.d_omega);
        }
    }
    let n = profiles.len().max(1) as f64;
    PsdEstimate {
        omega: (1..=bins).map(|k| k as f64 * h.d_omega).collect(),
        psd: sum.iter().map(|s| s / n).collect(),
        method: format!(
            "periodogram over one period 1/ΔΩ, mean of {} realisation{}",
            profiles.len(),
            if profiles.len() == 1 { "" } else { "s" }
        ),
    }
}

fn welch(profiles: &[RoadProfile]) -> PsdEstimate {
    let empty = |why: &str| PsdEstimate {
        omega: Vec::new(),
        psd: Vec::new(),
        method: why.into(),
    };
    let Some(first) = profiles.first() else {
        return empty("no profile");
    };
    let spacing = first.spacing();
    let samples = profiles
        .iter()
        .map(|p| (p.length() / spacing).floor() as usize + 1)
        .min()
        .unwrap_or(0);
    // Largest power of two with at least four half-overlapping segments.
    let mut m = 16usize;
    while (2 * m) * 5 / 2 <= samples {
        m *= 2;
    }
    if m * 5 / 2 > samples {
        return empty("profile too short for a Welch estimate");
    }
    let window: Vec<f64> = (0..m)
        .map(|j| 0.5 * (1.0 - (2.0 * PI * j as f64 / m as f64).cos()))
        .collect();
    let u: f64 = window.iter().map(|w| w * w).sum();
    let fft = rustfft::FftPlanner::new().plan_fft_forward(m);
    let bins = m / 2 - 1;
    let mut sum = vec![0.0; bins];
    let mut segments = 0usize;
    for p in profiles {
        let z: Vec<f64> = (0..samples).map(|j| p.at(j as f64 * spacing)).collect();
        let mut start = 0;
        while start + m <= samples {
            let seg = &z[start..start + m];
            let mean = seg.iter().sum::<f64>() / m as f64;
            let mut buf: Vec<Complex<f64>> = seg
                .iter()
                .zip(&window)
                .map(|(v, w)| Complex::new((v - mean) * w, 0.0))
                .collect();
            fft.process(&mut buf);
            for (k, s) in sum.iter_mut().enumerate() {
                *s += 2.0 * buf[k + 1].norm_sqr() * spacing / u;
            }
            segments += 1;
            start += m / 2;
        }
    }
    PsdEstimate {
        omega: (1..=bins)
            .map(|k| k as f64 / (m as f64 * spacing))
            .collect(),
        psd: sum.iter().map(|s| s / segments as f64).collect(),
        method: format!(
            "Welch, {segments} Hann segments of {:.1} m",
            m as f64 * spacing
        ),
    }
}

/// Describes a PSD for a legend.
fn psd_name(road: &RoadConfig) -> String {
    match road.custom {
        Some(c) => format!(
            "custom: S(Ω0) = {:.3e} m³, Ω0 = {:.4} cycles/m, n1 = {}, n2 = {}",
            c.s0, c.omega0, c.n1, c.n2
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

/// The PSD panel: the estimate of `profiles` and the target `road.spectrum()` at the same
/// frequencies, log-log.
pub fn psd_panel(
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
        title: format!("target PSD: {}", psd_name(road)),
        x: Axis::log("spatial frequency Ω [cycles/m]"),
        y: Axis::log("S(Ω) [m³]"),
        bands: Vec::new(),
        series: vec![
            Series::line(format!("generated: {}", est.method), points, BLUE)
                .stroke(Stroke::None)
                .markers(),
            Series::line("target S(Ω)", target_points, ORANGE)
                .stroke(Stroke::Dashed)
                .width(2),
        ],
    }
}

/// The study's roads: their PSD against the configured spectrum.
pub fn road_psd_figure(road: &RoadConfig, roads: &RoadSet) -> Figure {
    let harmonics = (!roads.phases.is_empty()).then(|| road.harmonics_used(roads));
    Figure {
        file: "road_psd.svg".into(),
        title: format!(
            "PSD of the study's {} road realisation{} against the target",
            roads.len(),
            if roads.len() == 1 { "" } else { "s" }
        ),
        panels: vec![psd_panel(road, &roads.profiles, harmonics.as_ref())],
    }
}

/// `suspgpu road`'s figure: the exported profile against time, and its PSD.
pub fn road_export_figure(
    file: &str,
    road: &RoadConfig,
    roads: &RoadSet,
    index: usize,
    speed: f64,
    length: f64,
) -> Figure {
    let profile = &roads.profiles[index];
    let harmonics = (!roads.phases.is_empty()).then(|| road.harmonics_used(roads));
    let dx = match &harmonics {
        Some(h) => 1.0 / (SAMPLES_PER_WAVELENGTH * h.max_omega()),
        None => profile.spacing(),
    };
    Figure {
        file: file.into(),
        title: format!(
            "Road realisation {index} ({}), v = {speed} m/s",
            psd_name(road)
        ),
        panels: vec![
            Panel {
                title: format!("profile over {length} m"),
                x: Axis::linear("time t [s]"),
                y: Axis::linear("z_r [mm]"),
                bands: Vec::new(),
                series: vec![Series::line(
                    format!("realisation {index}"),
                    profile_series(profile, speed, length, dx),
                    BLUE,
                )
                .width(1)],
            },
            psd_panel(road, std::slice::from_ref(profile), harmonics.as_ref()),
        ],
    }
}

// ---------------------------------------------------------------------------------------------
// The study
// ---------------------------------------------------------------------------------------------

fn run_label(r: &ModelRun) -> String {
    r.label()
}

/// The paper's Fig. 3: optimal k_s against speed per run (linear dashed, MR solid, markers at
/// the speeds), the 95 % bootstrap interval shaded, the classic k_s dotted.
pub fn ks_opt_figure(out: &StudyOutput) -> Option<Figure> {
    if out.runs.iter().all(|r| r.speeds.is_empty()) {
        return None;
    }
    let mut bands = Vec::new();
    let mut series = Vec::new();
    let (v_lo, v_hi) = out
        .runs
        .iter()
        .flat_map(|r| r.speeds.iter().map(|s| s.speed))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let mut classic_done: Vec<(Objective, f64)> = Vec::new();
    for r in &out.runs {
        let color = run_color(r.model, r.objective);
        let ci: Vec<(f64, f64, f64)> = r
            .speeds
            .iter()
            .filter_map(|s| s.ks_ci.map(|c| (s.speed, c[0], c[1])))
            .collect();
        if !ci.is_empty() {
            bands.push(Band {
                label: format!("95 % interval of k_s*, {}", run_label(r)),
                points: ci,
                color,
            });
        }
        let stroke = match r.model {
            Model::Linear => Stroke::Dashed,
            Model::Mr => Stroke::Solid,
        };
        series.push(
            Series::line(
                format!("k_s*, {} ({})", run_label(r), r.method.name()),
                r.speeds.iter().map(|s| (s.speed, s.optimum.ks)).collect(),
                color,
            )
            .stroke(stroke)
            .markers(),
        );
        if let Some(ks) = r.speeds.first().map(|s| s.ks_classic) {
            if !classic_done
                .iter()
                .any(|(o, k)| *o == r.objective && *k == ks)
            {
                classic_done.push((r.objective, ks));
                series.push(
                    Series::line(
                        format!("classic k_s = {ks} N/m ({})", r.objective.name()),
                        vec![(v_lo, ks), (v_hi, ks)],
                        if out
                            .runs
                            .iter()
                            .filter(|q| q.objective == r.objective)
                            .count()
                            > 1
                        {
                            GREY
                        } else {
                            color
                        },
                    )
                    .stroke(Stroke::Dotted)
                    .width(1),
                );
            }
        }
    }
    Some(Figure {
        file: "ks_opt.svg".into(),
        title: "Optimal suspension stiffness k_s* vs speed (linear dashed, MR solid)".into(),
        panels: vec![Panel {
            title: format!(
                "{} road realisations, {}",
                out.realisations,
                psd_name(&out.config.road)
            ),
            x: Axis::linear("speed v [m/s]"),
            y: Axis::linear("k_s [N/m]"),
            bands,
            series,
        }],
    })
}

/// J at the optimum and at the classic k_s of one run, against speed, ± 1 standard error.
fn j_panel(
    r: &ModelRun,
    title: String,
    y: &str,
    f: fn(&crate::model::objective::Summary) -> f64,
) -> Panel {
    let ks_classic = r.speeds.first().map_or(f64::NAN, |s| s.ks_classic);
    Panel {
        title,
        x: Axis::linear("speed v [m/s]"),
        y: Axis::linear(y),
        bands: Vec::new(),
        series: vec![
            Series::with_errors(
                format!("at the classic k_s = {ks_classic} N/m"),
                r.speeds
                    .iter()
                    .map(|s| (s.speed, f(&s.classic), s.classic.j_stderr))
                    .collect(),
                ORANGE,
            )
            .stroke(Stroke::Dashed)
            .markers(),
            Series::with_errors(
                "at the optimum k_s*",
                r.speeds
                    .iter()
                    .map(|s| (s.speed, f(&s.opt), s.opt.j_stderr))
                    .collect(),
                BLUE,
            )
            .markers(),
        ],
    }
}

/// The paper's Fig. 4 (linear) and 5 (MR): J at the optimum and at the classic value against
/// speed, one panel per objective of `model`.
pub fn j_figure(out: &StudyOutput, model: Model) -> Option<Figure> {
    let runs: Vec<&ModelRun> = out
        .runs
        .iter()
        .filter(|r| r.model == model && !r.speeds.is_empty())
        .collect();
    if runs.is_empty() {
        return None;
    }
    let (name, fig) = match model {
        Model::Linear => ("linear", "j_linear.svg"),
        Model::Mr => ("MR", "j_mr.svg"),
    };
    Some(Figure {
        file: fig.into(),
        title: format!(
            "Objective J at the optimum and at the classic k_s, {name} model (± 1 s.e.)"
        ),
        panels: runs
            .iter()
            .map(|r| {
                j_panel(
                    r,
                    format!(
                        "{} objective, J = {} J1 + {} J2 ({})",
                        r.objective.name(),
                        r.weights.comfort,
                        r.weights.road_holding,
                        r.method.name()
                    ),
                    "J [N]",
                    |s| s.j,
                )
            })
            .collect(),
    })
}

/// The paper's Fig. 6: the MR model's single-objective runs, J1 of the comfort run and J2 of
/// the tyre run, at the optimum and at the classic value. None without those runs.
pub fn j1_j2_figure(out: &StudyOutput) -> Option<Figure> {
    let find = |objective: Objective| {
        out.runs
            .iter()
            .find(|r| r.model == Model::Mr && r.objective == objective && !r.speeds.is_empty())
    };
    let mut panels = Vec::new();
    if let Some(r) = find(Objective::Comfort) {
        panels.push(j_panel(
            r,
            "(a) comfort objective: RMS sprung-mass force J1".into(),
            "J1 [N]",
            |s| s.j1,
        ));
    }
    if let Some(r) = find(Objective::Tyre) {
        panels.push(j_panel(
            r,
            "(b) tyre objective: RMS tyre dynamic load J2".into(),
            "J2 [N]",
            |s| s.j2,
        ));
    }
    (!panels.is_empty()).then(|| Figure {
        file: "j1_j2_mr.svg".into(),
        title:
            "Single-objective runs of the MR model at the optimum and at the classic k_s (± 1 s.e.)"
                .into(),
        panels,
    })
}

/// The optimiser's convergence: best (solid) and population-mean (dashed) J per generation, one
/// colour per speed, one panel per run. J is drawn as its excess over the speed's final best,
/// 100 (J / J*_final - 1) %, so that speeds whose J differ by far more than their convergence
/// share one axis.
pub fn convergence_figure(out: &StudyOutput) -> Option<Figure> {
    let panels: Vec<Panel> = out
        .runs
        .iter()
        .filter(|r| r.speeds.iter().any(|s| !s.history.is_empty()))
        .map(|r| {
            let n = r.speeds.len();
            // At most 12 speeds named in the legend.
            let every = n.div_ceil(12).max(1);
            let mut series = vec![
                Series::line("best J", Vec::new(), BLACK_RGB),
                Series::line("mean J of the generation", Vec::new(), BLACK_RGB)
                    .stroke(Stroke::Dashed)
                    .width(1),
            ];
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (i, s) in r.speeds.iter().enumerate() {
                let color = ramp(i, n);
                let last = s
                    .history
                    .iter()
                    .map(|h| h.best)
                    .filter(|b| b.is_finite())
                    .fold(f64::INFINITY, f64::min);
                lo = lo.min(last);
                hi = hi.max(last);
                let excess = |j: f64| 100.0 * (j / last - 1.0);
                let label = if i % every == 0 || i + 1 == n {
                    format!("v = {} m/s", s.speed)
                } else {
                    String::new()
                };
                series.push(Series::line(
                    label,
                    s.history
                        .iter()
                        .map(|h| (h.generation as f64, excess(h.best)))
                        .collect(),
                    color,
                ));
                series.push(
                    Series::line(
                        "",
                        s.history
                            .iter()
                            .map(|h| (h.generation as f64, excess(h.mean)))
                            .collect(),
                        color,
                    )
                    .stroke(Stroke::Dashed)
                    .width(1),
                );
            }
            Panel {
                title: format!(
                    "{} ({}), final best J* {} .. {} N",
                    run_label(r),
                    r.method.name(),
                    short(lo),
                    short(hi)
                ),
                x: Axis::linear("generation"),
                y: Axis::linear("J / J*_final - 1 [%]"),
                bands: Vec::new(),
                series,
            }
        })
        .collect();
    let optimizer = match out.config.search.optimizer {
        crate::optim::OptimizerKind::Ga => "genetic algorithm",
        crate::optim::OptimizerKind::Brent => "Brent search",
    };
    (!panels.is_empty()).then(|| Figure {
        file: "convergence.svg".into(),
        title: format!(
            "Convergence of the {optimizer}: excess of J over the final best, per speed"
        ),
        panels,
    })
}

/// `v` with 4 significant digits.
fn short(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let decimals = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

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
    figs.extend(ks_opt_figure(out));
    figs.extend(j_figure(out, Model::Linear));
    figs.extend(j_figure(out, Model::Mr));
    figs.extend(j1_j2_figure(out));
    figs.extend(convergence_figure(out));
    (figs, skipped)
}

/// Draws `figs` into `dir` (created if needed), each written atomically.
pub fn write_figures(dir: &Path, figs: &[Figure]) -> Result<Vec<(PathBuf, Rendered)>> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    figs.iter()
        .map(|f| {
            let path = dir.join(&f.file);
            let svg = render(f)?;
            write_atomic(&path, svg.as_bytes())?;
            Ok((
                path,
                Rendered {
                    file: f.file.clone(),
                    title: f.title.clone(),
                    svg,
                },
            ))
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Drawing
// ---------------------------------------------------------------------------------------------

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Axis tick text: plain numbers with up to 4 decimals, trailing zeros trimmed, scientific for
/// large and small ones; on a log axis (`log_span`: decades shown) the tick value v stands for
/// 10^v, and only decades are labelled when two or more are shown.
fn tick(v: f64, log_span: Option<f64>) -> String {
    if let Some(span) = log_span {
        return if (v - v.round()).abs() < 1e-9 {
            format!("1e{}", v.round())
        } else if span >= 2.0 {
            String::new()
        } else {
            format!("{:.1e}", 10f64.powf(v))
        };
    }
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() >= 1e6 || v.abs() < 1e-3 {
        return format!("{v:.2e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// A legend label in lines of at most `LEGEND_CHARS` characters, broken at spaces.
fn wrap(label: &str) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in label.split(' ') {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + word.chars().count() <= LEGEND_CHARS => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

/// Data range of `values` padded by 4 % each side (a fixed span around a single value).
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return None;
    }
    let pad = if hi > lo {
        0.04 * (hi - lo)
    } else {
        (0.05 * lo.abs()).max(1e-9)
    };
    Some((lo - pad, hi + pad))
}

fn draw_err(file: &str, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: PathBuf::from(file),
        source: std::io::Error::other(format!("drawing the figure failed: {e}")),
    }
}

/// Draws `fig` as SVG text.
pub fn render(fig: &Figure) -> Result<String> {
    let n = fig.panels.len().max(1);
    let cols = if n > 1 { 2 } else { 1 };
    let rows = n.div_ceil(cols);
    let size = (cols as u32 * PANEL_W, rows as u32 * PANEL_H + TITLE_H);
    let err = |e: &dyn std::fmt::Display| draw_err(&fig.file, e);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let body = root
            .titled(&fig.title, (FONT, 20).into_font().color(&BLACK))
            .map_err(|e| err(&e))?;
        let areas = body.split_evenly((rows, cols));
        for (area, panel) in areas.iter().zip(&fig.panels) {
            draw_panel(area, panel).map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult<'a> =
    std::result::Result<(), DrawingAreaErrorKind<<SVGBackend<'a> as DrawingBackend>::ErrorType>>;

fn draw_panel<'a>(area: &Area<'a>, p: &Panel) -> DrawResult<'a> {
    let tx = |v: f64| if p.x.log { v.log10() } else { v };
    let ty = |v: f64| if p.y.log { v.log10() } else { v };
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);

    // Legend entries: (label lines, colour, stroke, width, is band).
    let legend: Vec<(Vec<String>, Rgb, Stroke, u32, bool)> = p
        .bands
        .iter()
        .filter(|b| !b.label.is_empty())
        .map(|b| (wrap(&b.label), b.color, Stroke::Solid, 0, true))
        .chain(
            p.series
                .iter()
                .filter(|s| !s.label.is_empty())
                .map(|s| (wrap(&s.label), s.color, s.stroke, s.width, false)),
        )
        .collect();
    let longest = legend
        .iter()
        .flat_map(|l| l.0.iter().map(|t| t.chars().count()))
        .max()
        .unwrap_or(0);
    let legend_w = if legend.is_empty() {
        0
    } else {
        (longest as u32 * 13 / 2 + 56).min(PANEL_W * 2 / 5)
    };
    let (plot, side) = area.split_horizontally(area.dim_in_pixel().0 - legend_w);

    let xs = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .chain(p.bands.iter().flat_map(|b| b.points.iter().map(|q| q.0)))
        .filter(|&v| ok(v, p.x.log))
        .map(tx);
    let ys = p
        .series
        .iter()
        .flat_map(|s| {
            s.points.iter().enumerate().flat_map(move |(i, q)| {
                let e = s.errors.get(i).copied().unwrap_or(0.0);
                [q.1, q.1 - e, q.1 + e]
            })
        })
        .chain(
            p.bands
                .iter()
                .flat_map(|b| b.points.iter().flat_map(|q| [q.1, q.2])),
        )
        .filter(|&v| ok(v, p.y.log))
        .map(ty);
    let (Some(xr), Some(yr)) = (range(xs), range(ys)) else {
        plot.draw(&Text::new(
            format!("{}: no data to draw", p.title),
            (20, 40),
            (FONT, 16).into_font().color(&BLACK),
        ))?;
        return Ok(());
    };

    let mut chart = ChartBuilder::on(&plot)
        .caption(&p.title, (FONT, 16).into_font().color(&BLACK))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    let xspan = p.x.log.then_some(xr.1 - xr.0);
    let yspan = p.y.log.then_some(yr.1 - yr.0);
    let xfmt = |v: &f64| tick(*v, xspan);
    let yfmt = |v: &f64| tick(*v, yspan);
    chart
        .configure_mesh()
        .x_desc(p.x.label.as_str())
        .y_desc(p.y.label.as_str())
        .x_labels(if p.x.log { 6 } else { 9 })
        .y_labels(if p.y.log { 6 } else { 8 })
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .axis_desc_style((FONT, 15).into_font().color(&BLACK))
        .label_style((FONT, 13).into_font().color(&BLACK))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.03))
        .max_light_lines(4)
        .draw()?;

    for b in &p.bands {
        let pts: Vec<(f64, f64, f64)> = b
            .points
            .iter()
            .filter(|q| ok(q.0, p.x.log) && ok(q.1, p.y.log) && ok(q.2, p.y.log))
            .map(|q| (tx(q.0), ty(q.1), ty(q.2)))
            .collect();
        let fill = rgb(b.color).mix(0.18);
        if pts.len() >= 2 {
            let poly: Vec<(f64, f64)> = pts
                .iter()
                .map(|q| (q.0, q.2))
                .chain(pts.iter().rev().map(|q| (q.0, q.1)))
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(poly, fill.filled())))?;
        } else if let Some(q) = pts.first() {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(q.0, q.1), (q.0, q.2)],
                fill.stroke_width(8),
            )))?;
        }
    }

    let with_errors: Vec<&Series> = p
        .series
        .iter()
        .filter(|s| s.errors.iter().any(|&e| e > 0.0))
        .collect();
    for s in &p.series {
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .filter(|q| ok(q.0, p.x.log) && ok(q.1, p.y.log))
            .map(|q| (tx(q.0), ty(q.1)))
            .collect();
        let color = rgb(s.color);
        let style = color.stroke_width(s.width);
        match s.stroke {
            Stroke::Solid => {
                chart.draw_series(LineSeries::new(pts.clone(), style))?;
            }
            Stroke::Dashed => {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 9, 5, style))?;
            }
            Stroke::Dotted => {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 2, 4, style))?;
            }
            Stroke::None => {}
        }
        // Error bars with 8 px caps, series side by side (3 px apart) so that none hides another.
        if let Some(k) = with_errors.iter().position(|&i| std::ptr::eq(i, s)) {
            let dx = 6 * k as i32 - 3 * (with_errors.len() as i32 - 1);
            let bar = color.stroke_width(1);
            for (q, &e) in s.points.iter().zip(&s.errors) {
                let (lo, hi) = (q.1 - e, q.1 + e);
                if e <= 0.0 || !(ok(q.0, p.x.log) && ok(lo, p.y.log) && ok(hi, p.y.log)) {
                    continue;
                }
                let (x, lo, hi) = (tx(q.0), ty(lo), ty(hi));
                let h = chart.backend_coord(&(x, hi)).1 - chart.backend_coord(&(x, lo)).1;
                chart.draw_series(std::iter::once(
                    EmptyElement::at((x, lo))
                        + PathElement::new(vec![(dx, 0), (dx, h)], bar)
                        + PathElement::new(vec![(dx - 4, 0), (dx + 4, 0)], bar)
                        + PathElement::new(vec![(dx - 4, h), (dx + 4, h)], bar),
                ))?;
            }
        }
        if s.markers {
            chart.draw_series(pts.iter().map(|&q| Circle::new(q, 3, color.filled())))?;
        }
    }

    // The legend, right of the chart: a line sample (or a swatch for a band) and the label.
    let mut y = 48;
    for (lines, c, stroke, width, band) in &legend {
        let color = rgb(*c);
        if *band {
            side.draw(&Rectangle::new(
                [(6, y - 6), (34, y + 6)],
                color.mix(0.18).filled(),
            ))?;
        } else {
            let style = color.stroke_width((*width).max(1));
            let pts = vec![(6, y), (34, y)];
            match stroke {
                Stroke::Solid => side.draw(&PathElement::new(pts, style))?,
                Stroke::Dashed => side.draw(&DashedPathElement::new(pts, 7, 4, style))?,
                Stroke::Dotted => side.draw(&DashedPathElement::new(pts, 2, 3, style))?,
                Stroke::None => side.draw(&Circle::new((20, y), 3, color.filled()))?,
            }
        }
        for line in lines {
            side.draw(&Text::new(
                line.clone(),
                (42, y),
                (FONT, 13)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
            y += 16;
        }
        y += 5;
    }
    Ok(())
}
