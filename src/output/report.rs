//! report.html: one self-contained page per study — the run, the notes, the summary table,
//! every figure inlined as SVG text, and the configuration as TOML. No external resource (no
//! stylesheet, script, font or image file, nothing from the network); void elements are
//! self-closed, so the page is well-formed XML as well as HTML5.

use crate::error::Result;
use crate::model::iso2631::reaction_text;
use crate::output::figures::{self, Rendered};
use crate::output::files::{write_atomic, StudyOutput};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What [`write_figures_and_report`] wrote, and the figures it left out (with the reason).
#[derive(Debug, Default)]
pub struct Written {
    pub files: Vec<PathBuf>,
    pub skipped: Vec<String>,
}

/// Draws every figure of `out` into `dir` and writes report.html beside them.
pub fn write_figures_and_report(dir: &Path, out: &StudyOutput) -> Result<Written> {
    let (figs, skipped) = figures::study_figures(out);
    let drawn = figures::write_figures(dir, &figs)?;
    let rendered: Vec<Rendered> = drawn.iter().map(|(_, r)| r.clone()).collect();
    let mut files: Vec<PathBuf> = drawn.into_iter().map(|(p, _)| p).collect();
    let path = dir.join("report.html");
    write_atomic(&path, report_html(out, &rendered, &skipped).as_bytes())?;
    files.push(path);
    Ok(Written { files, skipped })
}

/// Escapes text for HTML content and attribute values.
pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            '\'' => s.push_str("&#39;"),
            c => s.push(c),
        }
    }
    s
}

/// `v` with `digits` significant digits (integers in full), "inf"/"NaN" as such.
fn sig(v: f64, digits: i32) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let decimals = (digits - 1 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// The SVG element of a figure, without any XML declaration or doctype before it.
fn inline_svg(svg: &str) -> &str {
    svg.find("<svg").map_or(svg, |i| &svg[i..]).trim_end()
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em auto;max-width:1600px;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;font-size:0.9em}th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}\
th{background:#f2f2f2}td.t{text-align:left}figure{margin:1.5em 0}figcaption{font-weight:bold;margin-bottom:0.4em}\
svg{max-width:100%;height:auto}pre{background:#f7f7f7;padding:1em;overflow:auto}";

/// The page.
pub fn report_html(out: &StudyOutput, figs: &[Rendered], skipped: &[String]) -> String {
    let mut h = String::new();
    let title = format!(
        "{} {}: suspension stiffness vs speed ({})",
        out.tool,
        out.version,
        out.runs
            .iter()
            .map(|r| r.label())
            .collect::<Vec<_>>()
            .join(", ")
    );
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\" />\n");
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\" />\n");
    let _ = writeln!(h, "<title>{}</title>", escape(&title));
    let _ = writeln!(h, "<style>{STYLE}</style>\n</head>\n<body>");
    let _ = writeln!(h, "<h1>{}</h1>", escape(&title));

    // The run.
    h.push_str("<table>\n");
    let speeds = out.config.speeds.values.len();
    for (k, v) in [
        ("backend", format!("{} ({})", out.backend, out.adapter)),
        ("backend choice", out.backend_reason.clone()),
        ("road realisations", out.realisations.to_string()),
        (
            "speeds",
            format!(
                "{} ({} speed{})",
                out.config.speeds.text,
                speeds,
                if speeds == 1 { "" } else { "s" }
            ),
        ),
        ("wall time", format!("{} s", sig(out.wall_s, 3))),
    ] {
        let _ = writeln!(
            h,
            "<tr><th class=\"t\">{}</th><td class=\"t\">{}</td></tr>",
            escape(k),
            escape(&v)
        );
    }
    h.push_str("</table>\n");

    // Notes.
    h.push_str("<h2>Notes</h2>\n");
    if out.notes.is_empty() && skipped.is_empty() {
        h.push_str("<p>No notes.</p>\n");
    } else {
        h.push_str("<ul>\n");
        for n in out.notes.iter().chain(skipped) {
            let _ = writeln!(h, "<li>{}</li>", escape(n));
        }
        h.push_str("</ul>\n");
    }

    // Summary; a study over several road classes gives each row its class.
    let classes = out
        .runs
        .iter()
        .flat_map(|r| &r.speeds)
        .any(|s| s.class.is_some());
    let text_columns = if classes { 4 } else { 3 };
    h.push_str("<h2>Summary</h2>\n<table>\n<tr>");
    let class_header = classes.then_some("road class");
    let half_car = out.config.vehicle_kind == crate::model::VehicleKind::HalfCar;
    let stiffness_headers: &[&str] = match half_car {
        false => &["k_s* [N/m]", "95 % interval of k_s* [N/m]"],
        true => &[
            "k_f* [N/m]",
            "k_r* [N/m]",
            "95 % interval of k_f* [N/m]",
            "95 % interval of k_r* [N/m]",
        ],
    };
    let body_headers: &[&str] = match half_car {
        false => &[],
        true => &[
            "heave* [m/s²]",
            "pitch* [rad/s²]",
            "f_f*, f_r* [Hz]",
            "f_r*/f_f* (Olley: 1.1–1.3)",
        ],
    };
    for c in ["model", "objective", "method"]
        .into_iter()
        .chain(class_header)
        .chain(["speed v [m/s]"])
        .chain(stiffness_headers.iter().copied())
        .chain([
            "J* [N]",
            "s.e. of J* [N]",
            "J1* [N]",
            "J2* [N]",
            "classic k_s [N/m]",
            "J classic [N]",
            "gain [%]",
            "resolved",
            "a_w* [m/s²] (ISO 2631-1)",
            "a_w classic [m/s²]",
            "feasible (active limits)",
        ])
        .chain(body_headers.iter().copied())
    {
        let _ = write!(h, "<th>{}</th>", escape(c));
    }
    h.push_str("</tr>\n");
    for r in &out.runs {
        for s in &r.speeds {
            let stiffness = s.stiffness();
            let ci = |c: Option<[f64; 2]>| {
                c.map_or("–".to_string(), |c| format!("{:.0} – {:.0}", c[0], c[1]))
            };
            let resolved = s.resolved.map_or("–", |b| if b { "yes" } else { "no" });
            let cells = [
                r.model.name().to_string(),
                r.objective.name().to_string(),
                r.method.name().to_string(),
            ]
            .into_iter()
            .chain(s.class.map(|c| format!("{c:?}")))
            .chain([format!("{}", s.speed)])
            .chain(stiffness.iter().map(|(k, _)| format!("{k:.0}")))
            .chain(stiffness.iter().map(|&(_, c)| ci(c)))
            .chain([
                sig(s.opt.j, 5),
                sig(s.opt.j_stderr, 3),
                sig(s.opt.j1, 5),
                sig(s.opt.j2, 5),
                format!("{}", s.ks_classic),
                sig(s.classic.j, 5),
                sig(s.improvement_pct, 3),
                resolved.to_string(),
                with_reaction(s.opt.a_w),
                with_reaction(s.classic.a_w),
                s.feasibility.as_ref().map_or("–".to_string(), |f| {
                    format!(
                        "{} ({})",
                        if f.feasible { "yes" } else { "NO" },
                        f.active_names()
                    )
                }),
            ])
            .chain(half_car_cells(s));
            h.push_str("<tr>");
            for (i, c) in cells.enumerate() {
                let class = if i < text_columns { " class=\"t\"" } else { "" };
                let _ = write!(h, "<td{class}>{}</td>", escape(&c));
            }
            h.push_str("</tr>\n");
        }
    }
    h.push_str("</table>\n");

    if let Some(laws) = &out.laws {
        h.push_str(&laws_section(&laws.optima));
    }

    // Pareto fronts.
    if !out.pareto.is_empty() {
        h.push_str("<h2>Pareto fronts</h2>\n<p>NSGA-II per speed, on the roads of the weighted study; pareto.csv holds every point.</p>\n<ul>\n");
        for line in crate::study::pareto::summary_lines(&out.pareto) {
            let _ = writeln!(h, "<li>{}</li>", escape(&line));
        }
        h.push_str("</ul>\n");
    }

    // Figures.
    h.push_str("<h2>Figures</h2>\n");
    for f in figs {
        let _ = writeln!(
            h,
            "<figure id=\"{}\">\n<figcaption>{} ({})</figcaption>\n{}\n</figure>",
            escape(f.file.trim_end_matches(".svg")),
            escape(&f.title),
            escape(&f.file),
            inline_svg(&f.svg)
        );
    }

    // Configuration.
    let toml = toml::to_string_pretty(&out.config)
        .unwrap_or_else(|e| format!("(the configuration does not serialise as TOML: {e})"));
    let _ = writeln!(
        h,
        "<h2>Configuration</h2>\n<pre>{}</pre>\n</body>\n</html>",
        escape(&toml)
    );
    h
}

/// Control laws: per law, objective and speed, the optimum's genes with their 95 % intervals,
/// J*, J1, J2 and the gain over the best passive design ± its paired standard error.
fn laws_section(optima: &[crate::study::laws::LawOptimum]) -> String {
    let mut h = String::from("<h2>Control laws</h2>\n<p>Each law optimised on the same roads (laws.csv); the gain is over the best passive design, with its paired standard error over the roads.</p>\n<table>\n<tr>");
    for c in [
        "law",
        "objective",
        "speed v [m/s]",
        "genes* [95 % interval]",
        "J* [N]",
        "J1* [N]",
        "J2* [N]",
        "gain over passive [%]",
        "paired s.e. [%]",
    ] {
        let _ = write!(h, "<th>{}</th>", escape(c));
    }
    h.push_str("</tr>\n");
    for o in optima {
        let genes: Vec<String> = o
            .genes
            .iter()
            .map(|g| {
                let ci = g.ci.map_or("–".to_string(), |c| {
                    format!("{} – {}", sig(c[0], 4), sig(c[1], 4))
                });
                format!(
                    "{} {} [{ci}]",
                    g.parameter.name(),
                    sig(o.optimum.get(g.parameter), 4)
                )
            })
            .collect();
        let cells = [
            o.law.name().to_string(),
            o.objective.name().to_string(),
            format!("{}", o.speed),
            genes.join("; "),
            sig(o.opt.j, 5),
            sig(o.opt.j1, 5),
            sig(o.opt.j2, 5),
            sig(o.gain_pct, 3),
            o.gain_stderr_pct.map_or("–".to_string(), |e| sig(e, 2)),
        ];
        h.push_str("<tr>");
        for (i, c) in cells.iter().enumerate() {
            let class = if i < 2 || i == 3 { " class=\"t\"" } else { "" };
            let _ = write!(h, "<td{class}>{}</td>", escape(c));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}

/// a_w (m/s²) with its ISO 2631-1 comfort reaction, e.g. "0.412 (a little uncomfortable)".
fn with_reaction(a_w: f64) -> String {
    format!("{} ({})", sig(a_w, 3), reaction_text(a_w))
}

/// The half car's cells beyond the quarter car's: heave and pitch RMS, the ride frequencies
/// and their ratio; none for the quarter car.
fn half_car_cells(s: &crate::study::results::SpeedOptimum) -> Vec<String> {
    let (Some(body), Some([f, r])) = (&s.opt.body, s.ride_frequencies_hz) else {
        return Vec::new();
    };
    vec![
        sig(body.heave_rms, 4),
        sig(body.pitch_rms, 4),
        format!("{}, {}", sig(f, 3), sig(r, 3)),
        sig(r / f, 3),
    ]
}
