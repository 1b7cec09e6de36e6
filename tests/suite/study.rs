//! The study against independent computations: a dense scan of J(k_s), the other optimiser,
//! and its own files.

use suspgpu::config::{Config, Models, Speeds};
use suspgpu::model::frequency::frequency_domain_summary;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::{Design, QuarterCar};
use suspgpu::optim::OptimizerKind;
use suspgpu::output::files::ResultRow;
use suspgpu::stats::curve_minimum;
use suspgpu::study::results::ModelRun;

fn linear_config(optimizer: OptimizerKind) -> Config {
    let mut cfg = Config {
        speeds: Speeds::parse("10:40:10").unwrap(),
        ..Config::default()
    };
    cfg.study.models = Models::Linear;
    cfg.search.optimizer = optimizer;
    cfg
}

fn run(cfg: &Config) -> Vec<ModelRun> {
    crate::common::study(cfg).runs
}

/// J of the linear model at k_s, frequency domain, mixed weights.
fn j_linear(cfg: &Config, speed: f64, ks: f64) -> f64 {
    frequency_domain_summary(
        &QuarterCar::default(),
        &Design::default().with_ks(ks),
        &cfg.road.spectrum(),
        &cfg.road.harmonics,
        speed,
        FreqSum::Continuous,
        &cfg.weights,
    )
    .unwrap()
    .j
}

/// The GA's optimum per speed matches a dense scan of the frequency-domain J(k_s): 1 % in k_s
/// and 1e-4 in J (the scan: 4 001 log-spaced points over the bounds, refined by a parabola).
#[test]
fn linear_ga_optimum_matches_a_dense_scan() {
    let cfg = linear_config(OptimizerKind::Ga);
    let runs = run(&cfg);
    assert_eq!(runs.len(), 1);
    for p in &runs[0].speeds {
        let ks: Vec<f64> = (0..4001)
            .map(|i| 4_000.0 * 15f64.powf(i as f64 / 4000.0))
            .collect();
        let j: Vec<f64> = ks.iter().map(|&k| j_linear(&cfg, p.speed, k)).collect();
        let best = curve_minimum(&ks, &j);
        let j_best = j_linear(&cfg, p.speed, best);
        assert!(
            (p.optimum.corners()[0].ks / best - 1.0).abs() < 0.01,
            "v {}: GA {} vs scan {best}",
            p.speed,
            p.optimum.corners()[0].ks
        );
        assert!(
            (p.opt.j / j_best - 1.0).abs() < 1e-4,
            "v {}: J {} vs {j_best}",
            p.speed,
            p.opt.j
        );
        // The paper's finding: the optimum beats the classic value.
        assert!(p.improvement_pct > 0.0);
        assert_eq!(
            p.improvement_stderr_pct, None,
            "exact in the frequency domain"
        );
    }
    // ...and the optimum's change shrinks as speed grows.
    let ks: Vec<f64> = runs[0]
        .speeds
        .iter()
        .map(|p| p.optimum.corners()[0].ks)
        .collect();
    let steps: Vec<f64> = ks.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    assert!(
        steps.windows(2).all(|s| s[1] < s[0]),
        "changes of ks* {steps:?} must shrink"
    );
}

/// The Brent polish takes the GA's best to the minimum of the same J: 2e-4 of k_s (about the
/// GA's resolution of 1e-4 of the bounds' width) from a dense scan refined by a parabola, never
/// worse than the GA alone, and with at most a fifth of the designs a 50-generation stall rule
/// asks for.
#[test]
fn polish_reaches_the_dense_scan_minimum_with_few_evaluations() {
    let polished = run(&linear_config(OptimizerKind::Ga));
    let mut cfg = linear_config(OptimizerKind::Ga);
    cfg.search.polish = false;
    let ga_only = run(&cfg);
    cfg.search.ga.stall_generations = 50;
    cfg.search.ga.resolution = 0.0;
    let long = run(&cfg);
    for ((p, g), l) in polished[0]
        .speeds
        .iter()
        .zip(&ga_only[0].speeds)
        .zip(&long[0].speeds)
    {
        let ks: Vec<f64> = (0..20001)
            .map(|i| 4_000.0 * 15f64.powf(i as f64 / 20000.0))
            .collect();
        let j: Vec<f64> = ks.iter().map(|&k| j_linear(&cfg, p.speed, k)).collect();
        let best = curve_minimum(&ks, &j);
        assert!(
            (p.optimum.corners()[0].ks / best - 1.0).abs() < 2e-4,
            "v {}: polished {} vs scan {best}",
            p.speed,
            p.optimum.corners()[0].ks
        );
        assert!(p.opt.j <= g.opt.j, "v {}: polish made J worse", p.speed);
        assert!(
            (p.opt.j / l.opt.j - 1.0).abs() < 1e-9,
            "v {}: J {} vs the long GA's {}",
            p.speed,
            p.opt.j,
            l.opt.j
        );
        assert!(
            4 * p.evaluations <= l.evaluations,
            "v {}: {} designs against the long GA's {}",
            p.speed,
            p.evaluations,
            l.evaluations
        );
    }
}

/// A short MR study on few roads.
fn short_mr_config(roads: usize) -> Config {
    let mut cfg = Config {
        speeds: Speeds::parse("10,30").unwrap(),
        ..Config::default()
    };
    cfg.study.models = Models::Mr;
    cfg.road.realisations = roads;
    cfg.road.length = 20.0;
    cfg.search.ga.population = 6;
    cfg.search.ga.generations = 3;
    cfg.search.bootstrap = 50;
    cfg
}

/// `target_ci`: each speed either meets the target (its interval within ±target % of k_s*) or
/// used the most roads allowed; and its optimum is the one a plain study on that many roads
/// finds (the rounds keep the earlier roads and each speed's GA seed).
#[test]
fn target_ci_rounds_end_where_plain_studies_agree() {
    let mut cfg = short_mr_config(2);
    cfg.study.target_ci = Some(30.0);
    cfg.study.max_roads = 8;
    cfg.validate().unwrap();
    let adaptive = run(&cfg);
    for (i, p) in adaptive[0].speeds.iter().enumerate() {
        let met = p.target_met.expect("every speed states the target");
        let ci = p.ks_ci.expect("an interval");
        let half = 0.3 * p.optimum.corners()[0].ks;
        assert_eq!(
            met,
            p.optimum.corners()[0].ks - ci[0] <= half && ci[1] - p.optimum.corners()[0].ks <= half
        );
        assert!(
            met || p.realisations == 8,
            "{} roads, target not met",
            p.realisations
        );
        assert!([2, 4, 8].contains(&p.realisations), "{}", p.realisations);
        let plain = run(&short_mr_config(p.realisations));
        let q = &plain[0].speeds[i];
        assert_eq!(p.optimum, q.optimum, "v {}", p.speed);
        assert_eq!(p.opt.j, q.opt.j, "v {}", p.speed);
    }
    cfg.search.genome = suspgpu::config::Genome::StiffnessDamping;
    let err = cfg.validate().unwrap_err().to_string();
    assert!(
        err.contains("target-ci") && err.contains("stiffness"),
        "{err}"
    );
}

/// One road has no spread to resample: no interval, never "resolved", and the notes say why.
#[test]
fn one_road_gives_no_interval_and_says_so() {
    let runs = run(&short_mr_config(1));
    for p in &runs[0].speeds {
        assert_eq!((p.ks_ci, p.resolved, p.realisations), (None, None, 1));
    }
    let notes = suspgpu::study::notes(&runs, 1);
    assert!(
        notes
            .iter()
            .any(|n| n.contains("one road realisation gives no confidence interval")),
        "{notes:?}"
    );
    assert!(
        !notes.iter().any(|n| n.contains("the schedule is")),
        "{notes:?}"
    );
}

/// J(k_s) is unimodal here: the bracketing search and the GA agree.
#[test]
fn brent_and_ga_agree_on_the_linear_model() {
    let ga = run(&linear_config(OptimizerKind::Ga));
    let brent = run(&linear_config(OptimizerKind::Brent));
    for (a, b) in ga[0].speeds.iter().zip(&brent[0].speeds) {
        assert!(
            (a.optimum.corners()[0].ks / b.optimum.corners()[0].ks - 1.0).abs() < 0.01,
            "v {}: GA {} vs Brent {}",
            a.speed,
            a.optimum.corners()[0].ks,
            b.optimum.corners()[0].ks
        );
        assert!((a.opt.j / b.opt.j - 1.0).abs() < 1e-6);
        assert!(
            b.evaluations < a.evaluations / 10,
            "Brent should need far fewer evaluations"
        );
    }
}

/// The same seed on the CPU backend gives the same result bit for bit, MR model.
#[test]
fn mr_study_is_reproducible_and_brackets_its_optimum() {
    let mut cfg = Config {
        speeds: Speeds::parse("20,30").unwrap(),
        ..Config::default()
    };
    cfg.study.models = Models::Mr;
    cfg.road.realisations = 3;
    cfg.road.length = 30.0;
    cfg.search.ga.population = 8;
    cfg.search.ga.generations = 4;
    cfg.search.bootstrap = 50;
    cfg.search.scan_points = 9;
    let a = run(&cfg);
    let b = run(&cfg);
    // The optima re-run at half the step. On this 30 m road the start-up transient weighs
    // three times more than on the 100 m roads of the accuracy bound (1e-4, tests/physics.rs),
    // and about 1.0e-4 is measured here: allow 2e-4.
    let check = a[0].accuracy.as_ref().expect("time domain checks its step");
    assert_eq!(check.trajectories, 2 * 3);
    assert_eq!(check.failed, 0, "{check:?}");
    assert!(
        check.max_rel_change_j1 < 2e-4 && check.max_rel_change_j2 < 2e-4,
        "{check:?}"
    );
    for (x, y) in a[0].speeds.iter().zip(&b[0].speeds) {
        assert_eq!(
            x.optimum.corners()[0].ks.to_bits(),
            y.optimum.corners()[0].ks.to_bits()
        );
        assert_eq!(x.opt.j.to_bits(), y.opt.j.to_bits());
        let ci = x.ks_ci.expect("time domain has an interval");
        assert!(ci[0] <= ci[1] && ci[0] >= 4_000.0 && ci[1] <= 60_000.0);
        assert!(x.opt.j_stderr > 0.0);
        assert_eq!((x.opt.failed, x.classic.failed), (0, 0));
        // The paired standard error of the gain is far below the unpaired one of J.
        let paired = x.improvement_stderr_pct.expect("time domain, 3 roads");
        assert!(paired > 0.0 && paired < x.opt.j_stderr / x.classic.j * 100.0);
        // J at the optimum is the one reported for it: same roads, same model.
        assert!(x.opt.j <= x.classic.j || x.improvement_pct < 0.0);
    }
}

#[test]
fn curve_minimum_finds_a_parabola_vertex_between_samples() {
    let ks: Vec<f64> = (0..11)
        .map(|i| 1_000.0 * 2f64.powf(i as f64 / 2.0))
        .collect();
    let target: f64 = 7_777.0;
    let j: Vec<f64> = ks.iter().map(|k| (k.ln() - target.ln()).powi(2)).collect();
    assert!((curve_minimum(&ks, &j) / target - 1.0).abs() < 1e-9);
    // On a bound, the bound.
    let j_edge: Vec<f64> = ks.to_vec();
    assert_eq!(curve_minimum(&ks, &j_edge), ks[0]);
}

/// End to end on a small configuration: the files exist, parse, and agree with stdout.
#[test]
fn run_writes_files_that_agree_with_stdout() {
    let dir = std::env::temp_dir().join(format!("suspgpu-study-e2e-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args([
            "run",
            "--speeds",
            "10,30",
            "--roads",
            "2",
            "--length",
            "20",
            "--population",
            "6",
        ])
        .args([
            "--generations",
            "3",
            "--bootstrap",
            "20",
            "--quiet",
            "--backend",
            "cpu",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["runs"].as_array().unwrap().len(), 2, "linear and MR");
    assert_eq!(json["config"]["road"]["realisations"], 2);
    let rows: Vec<ResultRow> = csv::Reader::from_path(dir.join("results.csv"))
        .unwrap()
        .deserialize()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(rows.len(), 2 * 2);
    let points = json["runs"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|run| run["speeds"].as_array().unwrap());
    for (row, p) in rows.iter().zip(points) {
        let ks = p["optimum"]["ks"].as_f64().unwrap();
        // stdout prints k_s* with one decimal; the CSV holds the value to the bit.
        assert!(
            stdout.contains(&format!("{ks:.1}")),
            "stdout lacks ks* {ks:.1}"
        );
        assert_eq!(row.ks_n_per_m, Some(ks));
        assert_eq!(row.j_n, p["opt"]["J"].as_f64().unwrap());
        assert_eq!(row.speed_m_s, p["speed"].as_f64().unwrap());
    }
    let schedule: Vec<Vec<String>> = csv::Reader::from_path(dir.join("schedule.csv"))
        .unwrap()
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    let header = std::fs::read_to_string(dir.join("schedule.csv")).unwrap();
    assert!(header.starts_with("model,objective,speed_m_s,ks_n_per_m\n"));
    for (s, row) in schedule.iter().zip(&rows) {
        assert_eq!(s[2].parse::<f64>().unwrap(), row.speed_m_s);
        assert_eq!(Some(s[3].parse::<f64>().unwrap()), row.ks_n_per_m);
    }
    let history = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert!(history.lines().count() > 4);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
    let _ = std::fs::remove_dir_all(&dir);
}
