//! A figure as plain data: panels of series, bands and error bars over axes that name their
//! quantity and unit. The builders of the figures produce it and the tests read it; only
//! [`render`](super::render) turns it into SVG.

use crate::model::objective::Method;
use crate::model::{Model, Objective};
use crate::study::results::ModelRun;

/// Colours (RGB).
pub type Rgb = [u8; 3];
pub(super) const BLACK: Rgb = [0, 0, 0];
pub(super) const BLUE: Rgb = [31, 119, 180];
pub(super) const ORANGE: Rgb = [255, 127, 14];
pub(super) const GREEN: Rgb = [44, 160, 44];
pub(super) const RED: Rgb = [214, 39, 40];
pub(super) const PURPLE: Rgb = [148, 103, 189];
pub(super) const OLIVE: Rgb = [128, 128, 0];
pub(super) const CYAN: Rgb = [23, 160, 180];
pub(super) const BROWN: Rgb = [140, 86, 75];
pub(super) const GREY: Rgb = [90, 90, 90];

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
            width: 3,
            markers: false,
            errors: Vec::new(),
        }
    }

    /// Points with ± errors (dropped together with non-finite points; a non-finite or
    /// negative error draws no bar).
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

    pub fn stroke(mut self, stroke: Stroke) -> Self {
        self.stroke = stroke;
        self
    }

    pub fn width(mut self, width: u32) -> Self {
        self.width = width;
        self
    }

    pub fn markers(mut self) -> Self {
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
    /// What tells this panel from its neighbours ("(b) gain ..."); empty in a figure of one
    /// panel, whose title says it all.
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

/// Whether |v| reads well written out (else e-notation: 1e-308 takes 6 characters, not 300).
fn plain(v: f64) -> bool {
    v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&v.abs())
}

/// A number for a title or legend, as Rust writes it (the shortest that reads back).
pub(super) fn num(v: f64) -> String {
    if plain(v) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` with 4 significant digits.
pub(super) fn sig4(v: f64) -> String {
    if !plain(v) {
        return format!("{v:.3e}");
    }
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let decimals = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// `#RRGGBB`, as the SVG backend writes colours.
pub fn color_hex(c: Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c[0], c[1], c[2])
}

/// Colour of a run (model and objective), the same in every figure.
pub(super) fn run_color(model: Model, objective: Objective) -> Rgb {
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
pub(super) fn ramp(i: usize, n: usize) -> Rgb {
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

impl Figure {
    /// A figure of `panels`, whose titles say what tells them apart: a single panel's goes into
    /// the figure title (one title per figure), several are lettered (a), (b), ...
    pub fn new(file: &str, title: String, mut panels: Vec<Panel>) -> Self {
        let title = match panels.as_mut_slice() {
            [only] if !only.title.is_empty() => {
                format!("{title}: {}", std::mem::take(&mut only.title))
            }
            [_] | [] => title,
            many => {
                for (p, letter) in many.iter_mut().zip('a'..='z') {
                    p.title = format!("({letter}) {}", p.title);
                }
                title
            }
        };
        Figure {
            file: file.into(),
            title,
            panels,
        }
    }
}

/// How the runs of a study were evaluated, for a title.
pub(super) fn method_text(method: Method, realisations: usize) -> String {
    match method {
        Method::Freq => "frequency domain".into(),
        Method::Time => format!("time domain, {realisations} roads"),
    }
}

/// The lowest and highest of `values` (inf, -inf for none).
pub(super) fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    })
}

/// The lowest and highest speed of `runs`, m/s.
pub(super) fn speed_span<'a>(runs: impl IntoIterator<Item = &'a ModelRun>) -> (f64, f64) {
    span(
        runs.into_iter()
            .flat_map(|r| r.speeds.iter().map(|s| s.speed)),
    )
}
