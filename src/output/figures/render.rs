//! Draws a [`Figure`] as SVG (plotters, SVG backend only: no fonts are loaded, the viewer
//! renders the text): one title over panels two per row, each a chart with its legend below
//! it, at sizes that stay readable on a slide.

use super::axis::{power_of_ten, Scale};
use super::data::{Band, Figure, Panel, Rendered, Rgb, Series, Stroke};
use crate::error::{Error, Result};
use crate::output::files::write_atomic;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Pixel width of a panel and height of its chart: two side by side, or one alone.
const PANEL_W: u32 = 900;
const CHART_H: u32 = 520;
const SOLO_W: u32 = 1400;
const SOLO_CHART_H: u32 = 760;
const FONT: &str = "sans-serif";
/// Font sizes as plotters takes them (the SVG gets 0.8 of them in px): about twice the usual
/// size, so that a figure shown on a slide at its width stays readable from the back.
const TITLE_PX: u32 = 34;
const PANEL_TITLE_PX: u32 = 28;
const AXIS_PX: u32 = 28;
const TICK_PX: u32 = 24;
const LEGEND_PX: u32 = 24;
/// Width of an average sans-serif character per unit of font size (the layout's estimate).
const CHAR_W: f64 = 0.44;
/// Longest line of a legend label, characters.
const LEGEND_CHARS: usize = 44;
/// Pixels of a legend entry's sample, and from its start to the label.
const SAMPLE_W: i32 = 40;
const LABEL_X: i32 = 52;
/// Ticks asked of a linear x axis, a linear y axis and a log axis.
const X_TICKS: usize = 8;
const Y_TICKS: usize = 7;
const LOG_TICKS: usize = 6;
/// Marker radius and error-bar cap half-width, px.
const MARKER_R: i32 = 5;
const CAP: i32 = 6;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawError<'a> = DrawingAreaErrorKind<<SVGBackend<'a> as DrawingBackend>::ErrorType>;
type DrawResult<'a> = std::result::Result<(), DrawError<'a>>;
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<Scale, Scale>>;

/// An axis maps plot units to pixels linearly and has exactly its scale's ticks (plotters' own
/// key-point search is what hangs on extreme ranges).
impl Ranged for Scale {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let f = (v - self.lo) / (self.hi - self.lo);
        limit.0 + (f * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        match hint.weight().allow_light_points() {
            true => Vec::new(),
            false => self.ticks.iter().map(|t| t.0).collect(),
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn font(px: u32) -> TextStyle<'static> {
    (FONT, px).into_font().color(&BLACK)
}

/// Characters of text `px` high that fit in `width` px.
fn chars_in(width: u32, px: u32) -> usize {
    (f64::from(width) / (f64::from(px) * CHAR_W)) as usize
}

/// Pixels that `chars` characters of text `px` high take.
fn text_w(chars: usize, px: u32) -> u32 {
    (chars as f64 * f64::from(px) * CHAR_W).ceil() as u32
}

/// `text` in lines of at most `width` characters, broken at spaces.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ') {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + word.chars().count() <= width => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

fn draw_err(file: &str, e: impl std::fmt::Display) -> Error {
    Error::Write {
        path: PathBuf::from(file),
        source: std::io::Error::other(format!("drawing the figure failed: {e}")),
    }
}

/// The sizes of a figure: panels of one width over charts of one height, every legend as tall
/// as the tallest, so that nothing is cut and the charts line up.
struct Page {
    cols: usize,
    rows: usize,
    panel_w: u32,
    panel_h: u32,
    legend_h: u32,
    title: Vec<String>,
    title_h: u32,
    legends: Vec<(Vec<LegendEntry>, LegendLayout)>,
}

impl Page {
    fn of(fig: &Figure) -> Self {
        let n = fig.panels.len().max(1);
        let (cols, panel_w, chart_h) = match n {
            1 => (1, SOLO_W, SOLO_CHART_H),
            _ => (2, PANEL_W, CHART_H),
        };
        let legends: Vec<_> = fig
            .panels
            .iter()
            .map(|p| {
                let entries = legend_entries(p);
                let layout = LegendLayout::of(&entries, panel_w);
                (entries, layout)
            })
            .collect();
        let legend_h = legends.iter().map(|l| l.1.height()).max().unwrap_or(0);
        let titled = fig.panels.iter().any(|p| !p.title.is_empty());
        let title = wrap(&fig.title, chars_in(cols as u32 * panel_w - 40, TITLE_PX));
        Page {
            cols,
            rows: n.div_ceil(cols),
            panel_w,
            panel_h: chart_h + legend_h + if titled { PANEL_TITLE_PX + 16 } else { 0 },
            legend_h,
            title_h: title.len() as u32 * (TITLE_PX + 8) + 20,
            title,
            legends,
        }
    }

    fn size(&self) -> (u32, u32) {
        (
            self.cols as u32 * self.panel_w,
            self.rows as u32 * self.panel_h + self.title_h,
        )
    }
}

/// Draws `fig` as SVG text.
pub fn render(fig: &Figure) -> Result<String> {
    let page = Page::of(fig);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, page.size()).into_drawing_area();
        draw_figure(&root, &page, &fig.panels).map_err(|e| draw_err(&fig.file, e))?;
    }
    Ok(svg)
}

fn draw_figure<'a>(root: &Area<'a>, page: &Page, panels: &[Panel]) -> DrawResult<'a> {
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(page.title_h);
    let centre = head.dim_in_pixel().0 as i32 / 2;
    for (i, line) in page.title.iter().enumerate() {
        let y = 14 + (i as u32 * (TITLE_PX + 8) + TITLE_PX / 2) as i32;
        head.draw(&Text::new(
            line.clone(),
            (centre, y),
            font(TITLE_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    let areas = body.split_evenly((page.rows, page.cols));
    for ((area, panel), legend) in areas.iter().zip(panels).zip(&page.legends) {
        draw_panel(area, panel, legend, page.legend_h)?;
    }
    root.present()
}

/// How a legend entry shows what it names.
enum Sample {
    /// A shaded swatch (a band).
    Swatch,
    Line(Stroke, u32),
}

struct LegendEntry {
    lines: Vec<String>,
    color: Rgb,
    sample: Sample,
}

fn legend_entries(p: &Panel) -> Vec<LegendEntry> {
    let bands = p.bands.iter().map(|b| (&b.label, b.color, Sample::Swatch));
    let series = p
        .series
        .iter()
        .map(|s| (&s.label, s.color, Sample::Line(s.stroke, s.width)));
    bands
        .chain(series)
        .filter(|(label, _, _)| !label.is_empty())
        .map(|(label, color, sample)| LegendEntry {
            lines: wrap(label, LEGEND_CHARS),
            color,
            sample,
        })
        .collect()
}

/// Where the legend's entries go under the chart: row-major in as many equal columns as fit.
struct LegendLayout {
    col_w: u32,
    cols: usize,
    /// Height of each row, px (the most lines of its entries).
    rows: Vec<u32>,
}

impl LegendLayout {
    const LINE_H: u32 = LEGEND_PX + 4;
    const GAP: u32 = 8;

    fn of(legend: &[LegendEntry], width: u32) -> Self {
        let longest = legend
            .iter()
            .flat_map(|l| l.lines.iter().map(|t| t.chars().count()))
            .max()
            .unwrap_or(0);
        let col_w = text_w(longest, LEGEND_PX) + LABEL_X as u32 + 24;
        let cols = ((width.saturating_sub(40) / col_w) as usize).clamp(1, legend.len().max(1));
        let rows = legend
            .chunks(cols)
            .map(|row| row.iter().map(|l| l.lines.len()).max().unwrap_or(1) as u32)
            .map(|lines| lines * Self::LINE_H + Self::GAP)
            .collect();
        LegendLayout { col_w, cols, rows }
    }

    fn height(&self) -> u32 {
        match self.rows.iter().sum::<u32>() {
            0 => 0,
            h => h + 12,
        }
    }
}

/// The scales of a panel's two axes, through every point, error bar and band.
struct Frame {
    x: Scale,
    y: Scale,
}

impl Frame {
    fn fit(p: &Panel) -> Option<Frame> {
        let xs = p
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.0))
            .chain(p.bands.iter().flat_map(|b| b.points.iter().map(|q| q.0)));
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
            );
        let x = Scale::fit(xs, p.x.log, if p.x.log { LOG_TICKS } else { X_TICKS })?;
        let y = Scale::fit(ys, p.y.log, if p.y.log { LOG_TICKS } else { Y_TICKS })?;
        Some(Frame { x, y })
    }

    /// A data point in plot units; None where an axis cannot show it.
    fn point(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        Some((self.x.to_plot(x)?, self.y.to_plot(y)?))
    }
}

/// One panel: its title, the chart, and its legend in the bottom `legend_h` px.
fn draw_panel<'a>(
    area: &Area<'a>,
    p: &Panel,
    (legend, layout): &(Vec<LegendEntry>, LegendLayout),
    legend_h: u32,
) -> DrawResult<'a> {
    let area = if p.title.is_empty() {
        area.clone()
    } else {
        area.titled(&p.title, font(PANEL_TITLE_PX))?
    };
    let h = area.dim_in_pixel().1;
    let (plot, below) = area.split_vertically(h.saturating_sub(legend_h));
    let Some(frame) = Frame::fit(p) else {
        return plot.draw(&Text::new("no data to draw", (40, 60), font(AXIS_PX)));
    };
    let mut chart = chart(&plot, p, &frame)?;
    for b in &p.bands {
        draw_band(&mut chart, &frame, b)?;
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
            .filter_map(|q| frame.point(q.0, q.1))
            .collect();
        draw_line(&mut chart, s, &pts)?;
        // Series with error bars side by side (8 px apart) so that none hides another.
        if let Some(k) = with_errors.iter().position(|&i| std::ptr::eq(i, s)) {
            let dx = 8 * k as i32 - 4 * (with_errors.len() as i32 - 1);
            draw_error_bars(&mut chart, &frame, s, dx)?;
        }
        if s.markers {
            let fill = rgb(s.color).filled();
            chart.draw_series(pts.iter().map(|&q| Circle::new(q, MARKER_R, fill)))?;
        }
    }
    draw_legend(&below, legend, layout)
}

/// An axis label with the power of ten its tick labels are in, if any.
fn axis_desc(label: &str, s: &Scale) -> String {
    match s.factor {
        Some(e) => format!("{label} (×{})", power_of_ten(f64::from(e))),
        None => label.into(),
    }
}

/// The chart of a panel with its mesh: the scales' ticks, labelled, and the axis labels.
fn chart<'a, 'b>(
    plot: &'a Area<'b>,
    p: &Panel,
    f: &Frame,
) -> std::result::Result<Chart<'a, 'b>, DrawError<'b>> {
    let longest_y =
        f.y.ticks
            .iter()
            .map(|t| t.1.chars().count())
            .max()
            .unwrap_or(1);
    let mut chart = ChartBuilder::on(plot)
        .margin(16)
        .x_label_area_size(TICK_PX + AXIS_PX + 36)
        .y_label_area_size(text_w(longest_y, TICK_PX) + AXIS_PX + 30)
        .build_cartesian_2d(f.x.clone(), f.y.clone())?;
    let xfmt = |u: &f64| f.x.label(*u);
    let yfmt = |u: &f64| f.y.label(*u);
    chart
        .configure_mesh()
        .x_desc(axis_desc(&p.x.label, &f.x))
        .y_desc(axis_desc(&p.y.label, &f.y))
        .x_labels(f.x.ticks.len())
        .y_labels(f.y.ticks.len())
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .axis_desc_style(font(AXIS_PX))
        .label_style(font(TICK_PX))
        .bold_line_style(BLACK.mix(0.15))
        .draw()?;
    Ok(chart)
}

/// A band as a filled polygon (a thick bar where it has one point).
fn draw_band<'b>(chart: &mut Chart<'_, 'b>, f: &Frame, b: &Band) -> DrawResult<'b> {
    let pts: Vec<(f64, f64, f64)> = b
        .points
        .iter()
        .filter_map(|q| Some((f.x.to_plot(q.0)?, f.y.to_plot(q.1)?, f.y.to_plot(q.2)?)))
        .collect();
    let fill = rgb(b.color).mix(0.18);
    if let [q] = pts[..] {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(q.0, q.1), (q.0, q.2)],
            fill.stroke_width(10),
        )))?;
    } else if pts.len() >= 2 {
        let poly: Vec<(f64, f64)> = pts
            .iter()
            .map(|q| (q.0, q.2))
            .chain(pts.iter().rev().map(|q| (q.0, q.1)))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(poly, fill.filled())))?;
    }
    Ok(())
}

fn draw_line<'b>(chart: &mut Chart<'_, 'b>, s: &Series, pts: &[(f64, f64)]) -> DrawResult<'b> {
    let style = rgb(s.color).stroke_width(s.width);
    let pts = pts.iter().copied();
    match s.stroke {
        Stroke::Solid => chart.draw_series(LineSeries::new(pts, style)).map(drop),
        Stroke::Dashed => chart
            .draw_series(DashedLineSeries::new(pts, 12, 6, style))
            .map(drop),
        Stroke::Dotted => chart
            .draw_series(DashedLineSeries::new(pts, 3, 5, style))
            .map(drop),
        Stroke::None => Ok(()),
    }
}

/// ± error bars with caps, shifted `dx` px right.
fn draw_error_bars<'b>(
    chart: &mut Chart<'_, 'b>,
    f: &Frame,
    s: &Series,
    dx: i32,
) -> DrawResult<'b> {
    let bar = rgb(s.color).stroke_width(2);
    for (q, &e) in s.points.iter().zip(&s.errors) {
        if e <= 0.0 {
            continue;
        }
        let (Some(lo), Some(hi)) = (f.point(q.0, q.1 - e), f.point(q.0, q.1 + e)) else {
            continue;
        };
        let h = chart.backend_coord(&hi).1 - chart.backend_coord(&lo).1;
        chart.draw_series(std::iter::once(
            EmptyElement::at(lo)
                + PathElement::new(vec![(dx, 0), (dx, h)], bar)
                + PathElement::new(vec![(dx - CAP, 0), (dx + CAP, 0)], bar)
                + PathElement::new(vec![(dx - CAP, h), (dx + CAP, h)], bar),
        ))?;
    }
    Ok(())
}

/// The legend under the chart: per entry a line sample (or a swatch for a band) and the label.
fn draw_legend<'a>(
    below: &Area<'a>,
    legend: &[LegendEntry],
    layout: &LegendLayout,
) -> DrawResult<'a> {
    let mut top = 4;
    for (row, &row_h) in legend.chunks(layout.cols).zip(&layout.rows) {
        for (i, entry) in row.iter().enumerate() {
            let x = 40 + (i as u32 * layout.col_w) as i32;
            draw_entry(below, entry, x, top + LegendLayout::LINE_H as i32 / 2)?;
        }
        top += row_h as i32;
    }
    Ok(())
}

/// One legend entry whose first line is centred at height `y`, starting at `x`.
fn draw_entry<'a>(area: &Area<'a>, entry: &LegendEntry, x: i32, y: i32) -> DrawResult<'a> {
    let color = rgb(entry.color);
    let sample = vec![(x, y), (x + SAMPLE_W, y)];
    match entry.sample {
        Sample::Swatch => area.draw(&Rectangle::new(
            [(x, y - 8), (x + SAMPLE_W, y + 8)],
            color.mix(0.18).filled(),
        ))?,
        Sample::Line(stroke, width) => {
            let style = color.stroke_width(width.max(2));
            match stroke {
                Stroke::Solid => area.draw(&PathElement::new(sample, style))?,
                Stroke::Dashed => area.draw(&DashedPathElement::new(sample, 9, 5, style))?,
                Stroke::Dotted => area.draw(&DashedPathElement::new(sample, 3, 4, style))?,
                Stroke::None => area.draw(&Circle::new(
                    (x + SAMPLE_W / 2, y),
                    MARKER_R,
                    color.filled(),
                ))?,
            }
        }
    }
    for (k, line) in entry.lines.iter().enumerate() {
        area.draw(&Text::new(
            line.clone(),
            (x + LABEL_X, y + (k as u32 * LegendLayout::LINE_H) as i32),
            font(LEGEND_PX).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// Draws `figs` into `dir` (created if needed), each written atomically.
pub fn write_figures(dir: &Path, figs: &[Figure]) -> Result<Vec<(PathBuf, Rendered)>> {
    std::fs::create_dir_all(dir).map_err(crate::output::files::write_error(dir))?;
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
