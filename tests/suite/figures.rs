//! Figures, report.html, `suspgpu plot` and `suspgpu road`: the files exist, parse, carry the
//! study's data, and the report is one self-contained page.

use crate::common::cli::run_within;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Duration;
use suspgpu::config::RoadConfig;
use suspgpu::model::objective::Summary;
use suspgpu::model::road::{psd_estimate, Harmonics, PsdConvention, PsdMethod};
use suspgpu::model::{Model, Objective, RoadClass, RoadProfile, RoadPsd, RoadSet};
use suspgpu::output::figures::{self, Axis, Figure, Panel, Series, Stroke};
use suspgpu::output::files::StudyOutput;
use suspgpu::study::results::{ModelRun, SpeedOptimum};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_suspgpu"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("figures-{}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn study(name: &str, args: &[&str]) -> PathBuf {
    let dir = tmp(name);
    ok(bin()
        .args(["run", "--backend", "cpu", "--quiet", "--out"])
        .arg(&dir)
        .args(args)
        .output()
        .unwrap());
    dir
}

/// Linear model, frequency domain, three speeds.
fn linear_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        study(
            "linear",
            &[
                "--model",
                "linear",
                "--speeds",
                "10,20,30",
                "--population",
                "10",
                "--generations",
                "5",
            ],
        )
    })
}

/// MR model, every objective (Fig. 6 needs the comfort and tyre runs), tiny.
fn mr_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        study(
            "mr",
            &[
                "--model",
                "mr",
                "--objective",
                "all",
                "--speeds",
                "20,30",
                "--roads",
                "2",
                "--length",
                "20",
                "--population",
                "6",
                "--generations",
                "2",
                "--bootstrap",
                "20",
            ],
        )
    })
}

fn results(dir: &Path) -> StudyOutput {
    suspgpu::cli::plot::read_results(&dir.join("results.json")).unwrap()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A small well-formedness check of XML: tags balance, attributes are quoted, text holds no
/// raw '<' and only known entities. Returns the root element's name.
fn check_xml(text: &str) -> Result<String, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut root = None;
    let mut rest = text;
    while let Some(i) = rest.find('<') {
        check_text(&rest[..i])?;
        rest = &rest[i..];
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->").ok_or("unclosed comment")? + 3..];
            continue;
        }
        if rest.starts_with("<?") || rest.starts_with("<!") {
            rest = &rest[rest.find('>').ok_or("unclosed declaration")? + 1..];
            continue;
        }
        let end = tag_end(rest)
            .ok_or_else(|| format!("unclosed tag at {:?}", &rest[..rest.len().min(40)]))?;
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack
                .pop()
                .ok_or_else(|| format!("</{name}> closes nothing"))?;
            if open != name.trim() {
                return Err(format!("<{open}> closed by </{name}>"));
            }
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name: String = body.chars().take_while(|c| !c.is_whitespace()).collect();
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_:".contains(c))
        {
            return Err(format!("bad tag name in <{tag}>"));
        }
        check_attributes(&body[name.len()..])?;
        if root.is_none() {
            root = Some(name.clone());
        } else if stack.is_empty() {
            return Err(format!("second root element <{name}>"));
        }
        if !self_closing {
            stack.push(name);
        }
    }
    check_text(rest)?;
    if let Some(open) = stack.pop() {
        return Err(format!("<{open}> never closed"));
    }
    root.ok_or_else(|| "no element".into())
}

/// Index of the '>' that ends the tag starting at text[0] == '<' (outside quotes).
fn tag_end(text: &str) -> Option<usize> {
    let mut quote = None;
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '>') => return Some(i),
            (None, '<') if i > 0 => return None,
            _ => {}
        }
    }
    None
}

fn check_attributes(mut s: &str) -> Result<(), String> {
    loop {
        s = s.trim_start();
        if s.is_empty() {
            return Ok(());
        }
        let eq = s
            .find('=')
            .ok_or_else(|| format!("attribute without value: {s:?}"))?;
        let name = s[..eq].trim();
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(format!("bad attribute name {name:?}"));
        }
        let v = s[eq + 1..].trim_start();
        let q = v.chars().next().ok_or("attribute without value")?;
        if q != '"' && q != '\'' {
            return Err(format!("unquoted attribute {name}"));
        }
        let close = v[1..].find(q).ok_or("unclosed attribute value")?;
        check_text(&v[1..1 + close])?;
        s = &v[close + 2..];
    }
}

fn check_text(t: &str) -> Result<(), String> {
    if t.contains('<') {
        return Err(format!("raw '<' in text {t:?}"));
    }
    let mut rest = t;
    while let Some(i) = rest.find('&') {
        let after = &rest[i + 1..];
        let semi = after
            .find(';')
            .ok_or_else(|| format!("bare '&' in {t:?}"))?;
        let ent = &after[..semi];
        let known = ["amp", "lt", "gt", "quot", "apos"].contains(&ent)
            || (ent.starts_with('#') && ent.len() > 1);
        if !known {
            return Err(format!("unknown entity &{ent};"));
        }
        rest = &after[semi + 1..];
    }
    Ok(())
}

fn check_svg(path: &Path) -> String {
    let text = read(path);
    let root =
        check_xml(&text).unwrap_or_else(|e| panic!("{} is not well-formed: {e}", path.display()));
    assert_eq!(root, "svg", "{}", path.display());
    text
}

/// Filled circles (the figures' markers) of colour `hex`.
fn markers(svg: &str, hex: &str) -> usize {
    let fill = format!("fill=\"{hex}\"");
    svg.split("<circle")
        .skip(1)
        .filter(|c| c[..c.find('>').unwrap()].contains(&fill))
        .count()
}

const SVGS: &[&str] = &[
    "road_profiles.svg",
    "road_psd.svg",
    "ks_opt.svg",
    "j_linear.svg",
    "convergence.svg",
];

/// The texts of an SVG in document order, trimmed and unescaped.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let body = &t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()];
            body.trim()
                .replace("&apos;", "'")
                .replace("&quot;", "\"")
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&amp;", "&")
        })
        .collect()
}

/// The SVG shows the figure's data: its title, every panel title, axis label and legend label,
/// and one filled circle per marker (and per marker-only legend entry) of each colour.
fn check_drawn(fig: &Figure, svg: &str) {
    let texts = svg_texts(svg);
    let joined = texts.join(" ");
    assert!(
        joined.contains(&fig.title),
        "{}: title {:?}",
        fig.file,
        fig.title
    );
    let mut colors = Vec::new();
    for p in &fig.panels {
        // Axis labels may carry the power of ten of their ticks: "k_s [N/m] (×10⁶)".
        for t in [&p.title, &p.x.label, &p.y.label] {
            let drawn = t.is_empty() || texts.iter().any(|d| d.starts_with(t.as_str()));
            assert!(drawn, "{}: {t:?} not drawn", fig.file);
        }
        let labels = p.series.iter().map(|s| &s.label);
        for l in labels
            .chain(p.bands.iter().map(|b| &b.label))
            .filter(|l| !l.is_empty())
        {
            assert!(
                joined.contains(l.as_str()),
                "{}: legend {l:?} not drawn",
                fig.file
            );
        }
        colors.extend(p.series.iter().map(|s| s.color));
    }
    colors.dedup();
    for c in colors {
        let expected: usize = fig
            .panels
            .iter()
            .flat_map(|p| &p.series)
            .filter(|s| s.color == c)
            .map(|s| {
                let legend = usize::from(s.stroke == Stroke::None && !s.label.is_empty());
                legend + if s.markers { s.points.len() } else { 0 }
            })
            .sum();
        let hex = figures::color_hex(c);
        assert_eq!(
            markers(svg, &hex),
            expected,
            "{}: circles of {hex}",
            fig.file
        );
    }
}

/// Every figure of the study in `dir`: its file is well-formed and draws its data.
fn check_study_figures(dir: &Path, out: &StudyOutput) {
    let (figs, skipped) = figures::study_figures(out);
    assert!(skipped.is_empty(), "{skipped:?}");
    for fig in &figs {
        check_drawn(fig, &check_svg(&dir.join(&fig.file)));
    }
}

/// A mean computed here, apart from the crate's statistics.
fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// The gain of the optimum over the classic design (%) and its standard error from the paired
/// per-road differences, from the per-road J of the study output.
fn paired_gain(s: &SpeedOptimum) -> (f64, f64) {
    let road = |v: &[Option<f64>]| -> Vec<f64> { v.iter().map(|j| j.unwrap()).collect() };
    let (opt, classic) = (road(&s.opt_j_per_road), road(&s.classic_j_per_road));
    let d: Vec<f64> = classic.iter().zip(&opt).map(|(c, o)| c - o).collect();
    let n = d.len() as f64;
    let var = d.iter().map(|x| (x - mean(&d)).powi(2)).sum::<f64>() / (n - 1.0);
    let jc = mean(&classic);
    (
        (jc - mean(&opt)) / jc * 100.0,
        (var / n).sqrt() / jc * 100.0,
    )
}

fn series<'a>(p: &'a Panel, label: &str) -> &'a Series {
    p.series
        .iter()
        .find(|s| s.label.contains(label))
        .unwrap_or_else(|| panic!("no series {label:?} in {:?}", p.title))
}

/// A run's two panels: `quantity` at the optimum and at the classic k_s (± the J standard
/// error), and the gain (± its paired standard error), all as the study output has them.
fn check_run_panels(j: &Panel, gain: &Panel, run: &ModelRun, quantity: fn(&Summary) -> f64) {
    let (opt, classic) = (series(j, "optimum"), series(j, "classic"));
    assert!(classic
        .label
        .contains(&format!("{}", run.speeds[0].ks_classic)));
    let g = series(gain, "gain of k_s*");
    assert_eq!(g.points.len(), run.speeds.len());
    for (i, s) in run.speeds.iter().enumerate() {
        assert_eq!(opt.points[i], (s.speed, quantity(&s.opt)));
        assert_eq!(classic.points[i], (s.speed, quantity(&s.classic)));
        assert_eq!(opt.errors[i], s.opt.j_stderr);
        assert_eq!(classic.errors[i], s.classic.j_stderr);
        assert_eq!(g.points[i], (s.speed, s.improvement_pct));
        assert_eq!(g.errors[i], s.improvement_stderr_pct.unwrap_or(0.0));
        // The gain is the one of the quantity drawn beside it.
        let (o, c) = (quantity(&s.opt), quantity(&s.classic));
        assert!((g.points[i].1 - (c - o) / c * 100.0).abs() < 1e-9);
    }
    assert!(gain.y.label.starts_with("gain"));
    let zero = series(gain, "no gain");
    assert!(zero.points.iter().all(|p| p.1 == 0.0));
}

/// The convergence panels: per speed, the best J's excess over the final best where it is
/// above it (solid), and a marker at the panel's floor where it reaches it, computed here from
/// the history.
fn check_convergence(out: &StudyOutput) {
    let fig = figures::convergence_figure(out).unwrap();
    assert_eq!(fig.panels.len(), out.runs.len());
    for (panel, run) in fig.panels.iter().zip(&out.runs) {
        assert!(panel.y.log);
        let excess = |s: &SpeedOptimum, mean: bool| -> Vec<(f64, f64)> {
            let last = s
                .history
                .iter()
                .map(|h| h.best)
                .fold(f64::INFINITY, f64::min);
            let j = |h: &suspgpu::optim::GenerationRecord| if mean { h.mean } else { h.best };
            let e = |h| 100.0 * (j(h) / last - 1.0);
            s.history
                .iter()
                .map(|h| (h.generation as f64, e(h)))
                .collect()
        };
        let low = run
            .speeds
            .iter()
            .flat_map(|s| excess(s, false).into_iter().chain(excess(s, true)))
            .map(|p| p.1)
            .filter(|&y| y > 0.0)
            .fold(f64::INFINITY, f64::min);
        let floor = 10f64.powf(low.log10().floor() - 1.0);
        for s in &run.speeds {
            let color = series(panel, &format!("v = {} m/s", s.speed)).color;
            let of = |stroke: Stroke| {
                let mine = panel.series.iter().filter(move |q| q.color == color);
                mine.filter(move |q| q.stroke == stroke)
                    .flat_map(|q| q.points.clone())
            };
            let best = excess(s, false);
            let above: Vec<_> = best.iter().copied().filter(|p| p.1 > 0.0).collect();
            assert_eq!(of(Stroke::Solid).collect::<Vec<_>>(), above);
            let reached: Vec<(f64, f64)> = (0..best.len())
                .filter(|&i| best[i].1 <= 0.0 && (i == 0 || best[i - 1].1 > 0.0))
                .map(|i| (best[i].0, floor))
                .collect();
            assert!(!reached.is_empty(), "the final best is reached");
            let drawn: Vec<_> = of(Stroke::None).collect();
            assert_eq!(drawn.len(), reached.len());
            for (d, r) in drawn.iter().zip(&reached) {
                assert_eq!(d.0, r.0);
                assert!((d.1 / r.1 - 1.0).abs() < 1e-12, "floor {} vs {}", d.1, r.1);
            }
            let mean_above = excess(s, true).into_iter().filter(|p| p.1 > 0.0);
            assert_eq!(
                of(Stroke::Dashed).collect::<Vec<_>>(),
                mean_above.collect::<Vec<_>>()
            );
        }
    }
}

#[test]
fn xml_checker_catches_broken_markup() {
    assert!(check_xml("<svg a=\"1\"><g><text>x &amp; y</text></g></svg>").is_ok());
    assert!(check_xml("<svg><g></svg>").is_err());
    assert!(check_xml("<svg a=1></svg>").is_err());
    assert!(check_xml("<svg>a & b</svg>").is_err());
    assert!(check_xml("<svg></svg><svg></svg>").is_err());
}

#[test]
fn linear_study_draws_its_figures() {
    let dir = linear_dir();
    let out = results(dir);
    check_study_figures(dir, &out);
    for f in SVGS {
        assert!(dir.join(f).exists(), "{f}");
    }
    // No MR run: neither Fig. 5 nor Fig. 6.
    assert!(!dir.join("j_mr.svg").exists());
    assert!(!dir.join("j1_j2_mr.svg").exists());

    // Fig. 3: the k_s* line has one marker per speed, at the study's optima.
    let fig = figures::ks_opt_figure(&out).unwrap();
    assert_eq!(fig.panels.len(), 1);
    assert!(fig.panels[0].title.is_empty(), "one title per figure");
    let panel = &fig.panels[0];
    let line = series(panel, "k_s*, linear");
    assert_eq!(line.stroke, Stroke::Dashed, "linear is dashed");
    let speeds = &out.runs[0].speeds;
    assert_eq!(line.points.len(), 3);
    for (p, s) in line.points.iter().zip(speeds) {
        assert_eq!(*p, (s.speed, s.optimum.corners()[0].ks));
    }
    // The frequency domain has no realisations: no interval.
    assert!(panel.bands.is_empty());

    // Fig. 4: J and the gain per speed, no error bars (no realisations), the optimum below
    // the classic design.
    let fig = figures::j_figure(&out, Model::Linear).unwrap();
    assert_eq!(fig.panels.len(), 2);
    check_run_panels(&fig.panels[0], &fig.panels[1], &out.runs[0], |s| s.j);
    for p in &fig.panels {
        assert!(p.series.iter().all(|s| s.errors.iter().all(|&e| e == 0.0)));
        assert!(!fig.title.contains(&p.title), "no panel repeats the title");
    }
    let gain = series(&fig.panels[1], "gain of k_s*");
    assert!(gain.points.iter().all(|p| p.1 >= -1e-9));

    check_convergence(&out);
}

#[test]
fn mr_study_draws_intervals_gains_and_single_objective_figures() {
    let dir = mr_dir();
    let out = results(dir);
    check_study_figures(dir, &out);
    assert!(!dir.join("j_linear.svg").exists());

    // Fig. 3: MR solid, two markers per run, a shaded interval from ks_ci.
    let fig = figures::ks_opt_figure(&out).unwrap();
    let p = &fig.panels[0];
    let mixed = series(p, "k_s*, mr mixed");
    assert_eq!(mixed.stroke, Stroke::Solid);
    assert_eq!(mixed.points.len(), 2);
    let svg = read(&dir.join("ks_opt.svg"));
    let run = |objective: Objective| out.runs.iter().find(|r| r.objective == objective).unwrap();
    let band = p
        .bands
        .iter()
        .find(|b| b.label.ends_with("mr mixed"))
        .unwrap();
    for (b, s) in band.points.iter().zip(&run(Objective::Mixed).speeds) {
        let ci = s.ks_ci.unwrap();
        assert_eq!(*b, (s.speed, ci[0], ci[1]));
    }
    assert!(svg.contains("<polygon"), "the interval is a filled polygon");

    // Fig. 5: a row per objective, J (± J_stderr) and the gain (± the paired standard error
    // of the per-road differences, recomputed here from the per-road J).
    let fig = figures::j_figure(&out, Model::Mr).unwrap();
    assert_eq!(fig.panels.len(), 6);
    let objectives = [Objective::Mixed, Objective::Comfort, Objective::Tyre];
    let quantities: [fn(&Summary) -> f64; 3] = [|s| s.j, |s| s.j1, |s| s.j2];
    for (k, (o, q)) in objectives.into_iter().zip(quantities).enumerate() {
        let r = run(o);
        check_run_panels(&fig.panels[2 * k], &fig.panels[2 * k + 1], r, q);
        let gain = series(&fig.panels[2 * k + 1], "gain of k_s*");
        for (point, (s, e)) in gain.points.iter().zip(r.speeds.iter().zip(&gain.errors)) {
            let (g, se) = paired_gain(s);
            assert!((point.1 - g).abs() < 1e-9, "gain {} vs {g}", point.1);
            assert!(se > 0.0 && (e / se - 1.0).abs() < 1e-9, "s.e. {e} vs {se}");
        }
    }

    // Fig. 6: (a, b) J1 of the comfort run, (c, d) J2 of the tyre run.
    let fig = figures::j1_j2_figure(&out).unwrap();
    assert_eq!(fig.panels.len(), 4);
    check_run_panels(
        &fig.panels[0],
        &fig.panels[1],
        run(Objective::Comfort),
        |s| s.j1,
    );
    check_run_panels(&fig.panels[2], &fig.panels[3], run(Objective::Tyre), |s| {
        s.j2
    });
    assert_eq!(fig.panels[0].y.label, "J1 [N]");
    assert_eq!(fig.panels[2].y.label, "J2 [N]");
    assert!(
        fig.panels.iter().all(|p| p.title.starts_with('(')),
        "lettered panels"
    );

    check_convergence(&out);
}

/// Runs `f` on another thread; a hang past `limit` or a panic fails the test.
fn within<T: Send + 'static>(limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(limit) {
        Ok(v) => v,
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => panic!("still running after {limit:?}"),
        Err(e) => panic!("panicked: {e}"),
    }
}

/// A panel of one series through `points` as given (no filtering), with `errors` and a band.
fn raw_panel(points: &[(f64, f64)], errors: &[f64], log: (bool, bool)) -> Panel {
    let axis = |log: bool, label: &str| {
        if log {
            Axis::log(label)
        } else {
            Axis::linear(label)
        }
    };
    Panel {
        title: "degenerate".into(),
        x: axis(log.0, "x [1]"),
        y: axis(log.1, "y [1]"),
        bands: vec![figures::Band {
            label: "band".into(),
            points: points.iter().map(|p| (p.0, p.1, p.1 * 2.0)).collect(),
            color: [1, 2, 3],
        }],
        series: vec![Series {
            points: points.to_vec(),
            errors: errors.to_vec(),
            markers: true,
            ..Series::line("raw", Vec::new(), [4, 5, 6])
        }],
    }
}

#[test]
fn figures_of_degenerate_data_draw_within_a_second() {
    let (max, tiny, nan, inf) = (f64::MAX, 5e-324, f64::NAN, f64::INFINITY);
    let sets: Vec<Vec<(f64, f64)>> = vec![
        vec![(1.0, 1.0)],
        vec![(0.0, 0.0), (0.0, 0.0)],
        vec![(3.0, -7.0), (4.0, -7.0), (5.0, -7.0)],
        vec![(1e308, 1e308), (-1e308, -1e308)],
        vec![(max, max), (0.0, 370.0)],
        vec![(1.7e308, 1.7e308), (10.0, 370.0)],
        vec![(1e-308, 1e-308), (2e-308, 3e-308)],
        vec![(tiny, tiny), (0.0, tiny)],
        vec![(1.0, 1.0 + 1e-15), (1.0 + 1e-15, 1.0)],
        vec![(nan, 1.0), (inf, 2.0), (1.0, -inf), (2.0, nan), (3.0, 4.0)],
        vec![(nan, nan), (inf, -inf)],
        vec![],
    ];
    let figs: Vec<Figure> = sets
        .iter()
        .enumerate()
        .flat_map(|(case, points)| {
            let errors: Vec<f64> = [1e308, inf, nan, -1.0, 0.5]
                .into_iter()
                .cycle()
                .take(points.len())
                .collect();
            [(false, false), (true, false), (false, true), (true, true)].map(|log| {
                Figure::new(
                    "degenerate.svg",
                    format!("case {case}, log axes {log:?}"),
                    vec![raw_panel(points, &errors, log)],
                )
            })
        })
        .collect();
    let n = figs.len();
    let svgs = within(Duration::from_secs(20), move || {
        figs.iter()
            .map(|f| figures::render(f).unwrap())
            .collect::<Vec<_>>()
    });
    assert_eq!(svgs.len(), n);
    for svg in &svgs {
        assert_eq!(check_xml(svg).unwrap(), "svg");
        assert!(
            !svg.contains("NaN") && !svg.contains("inf"),
            "{}",
            &svg[..svg.len().min(2000)]
        );
    }
}

#[test]
fn road_at_extreme_speeds_finishes_with_a_figure_or_an_error() {
    // Issue 14: `road --speeds 1e-308` hung in the plot's axis code.
    for speed in ["1e-308", "5e-324", "1e308", "1.7976931348623157e308"] {
        let dir = tmp(&format!("road-{speed}"));
        let csv = dir.join("road.csv");
        let out = run_within(
            Duration::from_secs(30),
            bin().args(["road", "--speeds", speed, "--out"]).arg(&csv),
        );
        if out.status.success() {
            check_svg(&dir.join("road.svg"));
        } else {
            assert!(
                !String::from_utf8_lossy(&out.stderr).is_empty(),
                "{speed}: a message"
            );
        }
    }
}

/// Sets a field of a results.json to a value.
type Poke = fn(&mut serde_json::Value, f64);

#[test]
fn plot_of_extreme_results_finishes() {
    // Issue 14: `plot` hung on results holding 1e308.
    let text = read(&linear_dir().join("results.json"));
    let fields: [(&str, Poke); 6] = [
        ("classic J", |v, x| {
            v["runs"][0]["speeds"][0]["classic"]["J"] = x.into()
        }),
        ("ks*", |v, x| {
            v["runs"][0]["speeds"][1]["optimum"]["ks"] = x.into()
        }),
        ("speed", |v, x| {
            v["runs"][0]["speeds"][2]["speed"] = x.into()
        }),
        ("gain", |v, x| {
            v["runs"][0]["speeds"][0]["improvement_pct"] = x.into()
        }),
        ("history", |v, x| {
            v["runs"][0]["speeds"][0]["history"][0]["mean"] = x.into()
        }),
        ("all ks", |v, x| {
            for s in v["runs"][0]["speeds"].as_array_mut().unwrap() {
                s["ks_classic"] = x.into();
                s["optimum"]["ks"] = x.into();
            }
        }),
    ];
    for (name, set) in fields {
        for x in [1e308, -1e308, 1.7e308, f64::MAX, 1e-308, 5e-324, 0.0] {
            let dir = tmp(&format!("extreme-{}-{x:e}", name.replace(' ', "_")));
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            set(&mut v, x);
            std::fs::write(dir.join("results.json"), serde_json::to_string(&v).unwrap()).unwrap();
            let out = run_within(Duration::from_secs(30), bin().arg("plot").arg(&dir));
            assert!(
                out.status.success(),
                "{name} = {x:e}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            for f in SVGS {
                check_svg(&dir.join(f));
            }
        }
    }
}

#[test]
fn psd_figure_draws_the_target_at_its_frequencies() {
    let road = RoadConfig {
        realisations: 3,
        ..RoadConfig::default()
    };
    let roads = road.build().unwrap();
    let fig = figures::road_psd_figure(&road, &roads);
    let p = &fig.panels[0];
    assert!(p.x.log && p.y.log);
    assert_eq!(p.x.label, "spatial frequency Ω [cycles/m]");
    assert_eq!(p.y.label, "S(Ω) [m³]");
    let (est, target) = (&p.series[0], &p.series[1]);
    let psd = road.spectrum();
    assert_eq!(target.points.len(), road.harmonics.count);
    for (i, (&(o, s), &(ot, st))) in est.points.iter().zip(&target.points).enumerate() {
        assert_eq!(o, ot);
        assert!((o - (i + 1) as f64 * road.harmonics.d_omega).abs() < 1e-12);
        assert_eq!(st, psd.at(o), "target is RoadPsd::at");
        // The periodogram over one period recovers the harmonics' amplitudes.
        assert!((s / st - 1.0).abs() < 1e-3, "Ω = {o}: {s} vs {st}");
    }
}

#[test]
fn welch_estimate_of_a_measured_road_follows_the_target() {
    // A harmonic road put on a 5 mm grid as if measured (no phases): Welch over 400 m.
    let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::C);
    let h = Harmonics::default();
    let set = RoadSet::random(&psd, &h, 1, 7).unwrap().profiles(0, 1);
    let points: Vec<(f64, f64)> = (0..=80_000)
        .map(|j| {
            let x = j as f64 * 0.005;
            (x, set[0].at(x))
        })
        .collect();
    let measured = RoadProfile::from_measured(&points).unwrap();
    let est = psd_estimate(std::slice::from_ref(&measured), None);
    assert!(matches!(est.method, PsdMethod::Welch { .. }));
    // Mean of log(S_est / S) over 0.1..2 cycles/m, a band of many bins.
    let logs: Vec<f64> = est
        .omega
        .iter()
        .zip(&est.psd)
        .filter(|(o, _)| (0.1..2.0).contains(*o))
        .map(|(&o, &s)| (s / psd.at(o)).ln())
        .collect();
    assert!(logs.len() > 50);
    let mean = logs.iter().sum::<f64>() / logs.len() as f64;
    assert!(mean.abs() < 0.35, "mean log ratio {mean}");
}

#[test]
fn road_profiles_are_class_a_and_c_at_10_m_s() {
    let road = RoadConfig::default();
    let fig = figures::road_profiles_figure(&road).unwrap();
    let p = &fig.panels[0];
    assert_eq!(p.x.label, "time t [s]");
    assert_eq!(p.y.label, "z_r [mm]");
    for class in [RoadClass::A, RoadClass::C] {
        let s = p
            .series
            .iter()
            .find(|s| s.label.starts_with(&format!("class {class:?}")))
            .unwrap();
        let set = RoadSet::random(
            &RoadPsd::new(PsdConvention::Paper, class),
            &road.harmonics,
            1,
            road.seed,
        )
        .unwrap()
        .profiles(0, 1);
        let (t_end, _) = *s.points.last().unwrap();
        assert!((t_end - road.length / figures::PAPER_FIG2_SPEED).abs() < 1e-12);
        for &(t, z) in s.points.iter().step_by(97) {
            assert!((z - 1e3 * set[0].at(figures::PAPER_FIG2_SPEED * t)).abs() < 1e-9);
        }
    }
}

fn check_report(dir: &Path) {
    let html = read(&dir.join("report.html"));
    assert!(html.starts_with("<!DOCTYPE html>"));
    for t in [
        "<html", "<head>", "</head>", "<body>", "</body>", "</html>", "<title>",
    ] {
        assert_eq!(html.matches(t).count(), 1, "{t}");
    }
    assert!(html.contains("<meta charset=\"utf-8\""));
    // Void elements are self-closed: the page is well-formed XML too.
    assert_eq!(check_xml(&html).unwrap(), "html");
    // Every figure of the folder, inline.
    let svgs = std::fs::read_dir(dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert!(svgs >= 5);
    assert_eq!(html.matches("<svg").count(), svgs);
    // Nothing external.
    let lower = html.to_lowercase();
    for bad in ["src=", "url(", "<link", "<script", "<img", "@import"] {
        assert!(!lower.contains(bad), "report holds {bad}");
    }
    for (i, _) in lower.match_indices("href=") {
        let v = &lower[i + 5..];
        assert!(
            v.starts_with("\"#") || v.starts_with("'#"),
            "external href at {}",
            &v[..40.min(v.len())]
        );
    }
    // The summary: every speed of every run, and the notes.
    let out = results(dir);
    for r in &out.runs {
        for s in &r.speeds {
            assert!(html.contains(&format!("<td>{:.0}</td>", s.optimum.corners()[0].ks)));
        }
    }
    for n in &out.notes {
        assert!(html.contains(&suspgpu::output::report::escape(n)));
    }
    assert!(html.contains("[search.ga]"), "the configuration as TOML");
}

#[test]
fn report_is_one_self_contained_page() {
    check_report(linear_dir());
    check_report(mr_dir());
}

#[test]
fn plot_redraws_from_results_json() {
    let src = linear_dir();
    let dir = tmp("replot");
    std::fs::copy(src.join("results.json"), dir.join("results.json")).unwrap();
    let out = ok(bin().arg("plot").arg(&dir).output().unwrap());
    let stdout = String::from_utf8_lossy(&out.stdout);
    for f in SVGS.iter().chain(&["report.html"]) {
        assert!(stdout.contains(f), "{f} listed");
        // The same study draws the same files.
        assert_eq!(read(&dir.join(f)), read(&src.join(f)), "{f}");
    }
}

#[test]
fn plot_reads_null_as_infinity() {
    // serde_json writes +inf (every realisation failed) as null.
    let dir = tmp("nulls");
    let text = read(&linear_dir().join("results.json"));
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let sp = &mut v["runs"][0]["speeds"][0];
    sp["classic"]["J"] = serde_json::Value::Null;
    sp["improvement_pct"] = serde_json::Value::Null;
    sp["history"][0]["mean"] = serde_json::Value::Null;
    std::fs::write(dir.join("results.json"), serde_json::to_string(&v).unwrap()).unwrap();
    let out = suspgpu::cli::plot::read_results(&dir.join("results.json")).unwrap();
    let s = &out.runs[0].speeds[0];
    assert_eq!(s.classic.j, f64::INFINITY);
    assert!(s.improvement_pct.is_nan());
    assert_eq!(s.history[0].mean, f64::INFINITY);
    ok(bin().arg("plot").arg(&dir).output().unwrap());
    check_svg(&dir.join("j_linear.svg"));
}

#[test]
fn plot_without_results_exits_2_naming_the_file() {
    let dir = tmp("empty");
    let out = bin().arg("plot").arg(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(&dir.join("results.json").display().to_string()),
        "{err}"
    );

    std::fs::write(
        dir.join("results.json"),
        "{\"tool\": \"suspgpu\",\n \"runs\": 3}",
    )
    .unwrap();
    let out = bin().arg("plot").arg(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("results.json"), "{err}");
    std::fs::write(dir.join("results.json"), "not json").unwrap();
    let out = bin().arg("plot").arg(&dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not valid JSON"));
}

#[test]
fn road_exports_one_realisation_at_one_speed() {
    let dir = tmp("road");
    let csv = dir.join("tmp").join("road.csv");
    ok(bin()
        .args(["road", "--class", "A", "--speeds", "10", "--out"])
        .arg(&csv)
        .output()
        .unwrap());
    let text = read(&csv);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t_s,x_m,z_m"));
    let rows: Vec<[f64; 3]> = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    // 100 m at 10 m/s on the default 1 ms grid.
    assert_eq!(rows.len(), 10_001);
    let road = RoadConfig::default();
    let set = RoadSet::random(&road.spectrum(), &road.harmonics, 1, road.seed)
        .unwrap()
        .profiles(0, 1);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[1], 10.0 * r[0], "x = v t");
        assert!((r[0] - k as f64 * 1e-3).abs() < 1e-12);
        if k % 250 == 0 {
            assert_eq!(r[2], set[0].at(r[1]), "the study's realisation 0");
        }
    }
    assert!((rows.last().unwrap()[1] - road.length).abs() < 1e-9);
    let svg = check_svg(&dir.join("tmp").join("road.svg"));
    assert!(svg.contains("S(Ω) [m³]") && svg.contains("z_r [mm]"));
}

#[test]
fn road_refuses_several_speeds() {
    let dir = tmp("road2");
    for speeds in [&["--speeds", "10,20"][..], &[]] {
        let out = bin()
            .arg("road")
            .args(speeds)
            .arg("--out")
            .arg(dir.join("road.csv"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains("exactly one speed"));
    }
    assert!(!dir.join("road.csv").exists());
}
