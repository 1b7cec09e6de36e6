//! Figures, report.html, `suspgpu plot` and `suspgpu road`: the files exist, parse, carry the
//! study's data, and the report is one self-contained page.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use suspgpu::config::RoadConfig;
use suspgpu::model::road::{Harmonics, PsdConvention};
use suspgpu::model::{Model, Objective, RoadClass, RoadProfile, RoadPsd, RoadSet};
use suspgpu::output::figures::{self, Stroke};
use suspgpu::output::files::StudyOutput;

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
    for f in SVGS {
        check_svg(&dir.join(f));
    }
    // No MR run: neither Fig. 5 nor Fig. 6.
    assert!(!dir.join("j_mr.svg").exists());
    assert!(!dir.join("j1_j2_mr.svg").exists());

    // Fig. 3: the k_s* line has one marker per speed, at the study's optima.
    let fig = figures::ks_opt_figure(&out).unwrap();
    let panel = &fig.panels[0];
    let line = panel
        .series
        .iter()
        .find(|s| s.label.starts_with("k_s*, linear"))
        .unwrap();
    assert_eq!(line.stroke, Stroke::Dashed, "linear is dashed");
    let speeds = &out.runs[0].speeds;
    assert_eq!(line.points.len(), 3);
    for (p, s) in line.points.iter().zip(speeds) {
        assert_eq!(*p, (s.speed, s.optimum.ks));
    }
    let svg = read(&dir.join("ks_opt.svg"));
    assert_eq!(markers(&svg, &figures::color_hex(line.color)), 3);
    assert!(svg.contains("speed v [m/s]") && svg.contains("k_s [N/m]"));
    // The frequency domain has no realisations: no interval.
    assert!(panel.bands.is_empty());

    // Fig. 4: optimum and classic J per speed, no error bars (no realisations).
    let fig = figures::j_figure(&out, Model::Linear).unwrap();
    assert_eq!(fig.panels.len(), 1);
    let s = &fig.panels[0].series;
    assert_eq!(s.len(), 2);
    let opt = s.iter().find(|x| x.label.contains("optimum")).unwrap();
    let classic = s.iter().find(|x| x.label.contains("classic")).unwrap();
    for (i, sp) in speeds.iter().enumerate() {
        assert_eq!(opt.points[i], (sp.speed, sp.opt.j));
        assert_eq!(classic.points[i], (sp.speed, sp.classic.j));
        assert!(opt.points[i].1 <= classic.points[i].1 + 1e-9);
    }
    assert!(opt.errors.iter().all(|&e| e == 0.0));
    let svg = read(&dir.join("j_linear.svg"));
    assert_eq!(markers(&svg, &figures::color_hex(opt.color)), 3);
    assert!(svg.contains("J [N]"));

    // Convergence: one panel per run, a best and a mean line per speed, every generation.
    let fig = figures::convergence_figure(&out).unwrap();
    assert_eq!(fig.panels.len(), out.runs.len());
    let named: Vec<_> = fig.panels[0]
        .series
        .iter()
        .filter(|s| s.label.starts_with("v = "))
        .collect();
    assert_eq!(named.len(), 3);
    for (s, sp) in named.iter().zip(speeds) {
        assert_eq!(s.points.len(), sp.history.len());
        let last = sp
            .history
            .iter()
            .map(|h| h.best)
            .fold(f64::INFINITY, f64::min);
        assert!(
            s.points.iter().all(|p| p.1 >= -1e-9),
            "best never below the final best"
        );
        assert!(
            (s.points.last().unwrap().1 - 100.0 * (sp.history.last().unwrap().best / last - 1.0))
                .abs()
                < 1e-12
        );
    }
}

#[test]
fn mr_study_draws_intervals_and_single_objective_figures() {
    let dir = mr_dir();
    let out = results(dir);
    for f in SVGS
        .iter()
        .filter(|f| **f != "j_linear.svg")
        .chain(&["j_mr.svg", "j1_j2_mr.svg"])
    {
        check_svg(&dir.join(f));
    }
    assert!(!dir.join("j_linear.svg").exists());

    // Fig. 3: MR solid, two markers per run, a shaded interval from ks_ci.
    let fig = figures::ks_opt_figure(&out).unwrap();
    let p = &fig.panels[0];
    let mixed = p
        .series
        .iter()
        .find(|s| s.label.starts_with("k_s*, mr mixed"))
        .unwrap();
    assert_eq!(mixed.stroke, Stroke::Solid);
    assert_eq!(mixed.points.len(), 2);
    let svg = read(&dir.join("ks_opt.svg"));
    assert_eq!(markers(&svg, &figures::color_hex(mixed.color)), 2);
    let run = out
        .runs
        .iter()
        .find(|r| r.objective == Objective::Mixed)
        .unwrap();
    let band = p
        .bands
        .iter()
        .find(|b| b.label.ends_with("mr mixed"))
        .unwrap();
    for (b, s) in band.points.iter().zip(&run.speeds) {
        let ci = s.ks_ci.unwrap();
        assert_eq!(*b, (s.speed, ci[0], ci[1]));
    }
    assert!(svg.contains("<polygon"), "the interval is a filled polygon");

    // Fig. 5: one panel per objective, error bars from J_stderr (2 realisations).
    let fig = figures::j_figure(&out, Model::Mr).unwrap();
    assert_eq!(fig.panels.len(), 3);
    let opt = fig.panels[0]
        .series
        .iter()
        .find(|s| s.label.contains("optimum"))
        .unwrap();
    for (e, s) in opt.errors.iter().zip(&run.speeds) {
        assert_eq!(*e, s.opt.j_stderr);
    }

    // Fig. 6: (a) J1 of the comfort run, (b) J2 of the tyre run.
    let fig = figures::j1_j2_figure(&out).unwrap();
    assert_eq!(fig.panels.len(), 2);
    let comfort = out
        .runs
        .iter()
        .find(|r| r.objective == Objective::Comfort)
        .unwrap();
    let tyre = out
        .runs
        .iter()
        .find(|r| r.objective == Objective::Tyre)
        .unwrap();
    for (panel, run, f) in [
        (
            &fig.panels[0],
            comfort,
            (|s: &suspgpu::model::objective::Summary| s.j1) as fn(&_) -> f64,
        ),
        (&fig.panels[1], tyre, |s| s.j2),
    ] {
        let opt = panel
            .series
            .iter()
            .find(|s| s.label.contains("optimum"))
            .unwrap();
        let classic = panel
            .series
            .iter()
            .find(|s| s.label.contains("classic"))
            .unwrap();
        for (i, s) in run.speeds.iter().enumerate() {
            assert_eq!(opt.points[i], (s.speed, f(&s.opt)));
            assert_eq!(classic.points[i], (s.speed, f(&s.classic)));
        }
        assert!(classic
            .label
            .contains(&format!("{}", run.speeds[0].ks_classic)));
    }
    let svg = read(&dir.join("j1_j2_mr.svg"));
    assert!(svg.contains("J1 [N]") && svg.contains("J2 [N]"));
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
    let set = RoadSet::random(&psd, &h, 1, 7).unwrap();
    let points: Vec<(f64, f64)> = (0..=80_000)
        .map(|j| {
            let x = j as f64 * 0.005;
            (x, set.profiles[0].at(x))
        })
        .collect();
    let measured = RoadProfile::from_measured(&points).unwrap();
    let est = figures::psd_estimate(std::slice::from_ref(&measured), None);
    assert!(est.method.starts_with("Welch"));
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
        .unwrap();
        let (t_end, _) = *s.points.last().unwrap();
        assert!((t_end - road.length / figures::PAPER_FIG2_SPEED).abs() < 1e-12);
        for &(t, z) in s.points.iter().step_by(97) {
            assert!((z - 1e3 * set.profiles[0].at(figures::PAPER_FIG2_SPEED * t)).abs() < 1e-9);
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
            assert!(html.contains(&format!("<td>{:.0}</td>", s.optimum.ks)));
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
    let set = RoadSet::random(&road.spectrum(), &road.harmonics, 1, road.seed).unwrap();
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r[1], 10.0 * r[0], "x = v t");
        assert!((r[0] - k as f64 * 1e-3).abs() < 1e-12);
        if k % 250 == 0 {
            assert_eq!(r[2], set.profiles[0].at(r[1]), "the study's realisation 0");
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
