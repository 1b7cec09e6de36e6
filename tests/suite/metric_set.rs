//! A study's search batches skip the Wk cascade where nothing they score reads it; what the
//! study reports is evaluated in full.

use std::sync::Arc;
use suspgpu::batch::Item;
use suspgpu::batch::{MetricSet, TABLE_MEMORY};
use suspgpu::config::{Config, Models, Speeds};
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::model::objective::Comfort;
use suspgpu::model::{Model, Weights};
use suspgpu::output::files::ResultRow;
use suspgpu::sim::Precision;
use suspgpu::study::objective::{BulkObjective, TimeDomain};

/// A short MR study on two roads (J1 raw: its generations run without the cascade).
fn config() -> Config {
    let mut cfg = Config {
        speeds: Speeds::parse("10,30").unwrap(),
        ..Config::default()
    };
    cfg.study.models = Models::Mr;
    cfg.road.realisations = 2;
    cfg.road.length = 20.0;
    cfg.search.ga.population = 6;
    cfg.search.ga.generations = 3;
    cfg.search.bootstrap = 20;
    cfg
}

/// The a_w the study reports for each optimum and classic design is the a_w of a full
/// evaluation of that design on the same roads, bit for bit, and a real number.
#[test]
fn a_study_without_wk_in_its_generations_reports_the_full_a_w() {
    let cfg = config();
    assert_eq!(MetricSet::read_by(&cfg.weights), MetricSet::Unweighted);
    let runs = crate::common::study(&cfg).runs;
    // The study's roads: built from the same configuration.
    let roads = Arc::new(cfg.road.build().unwrap());
    let prepared = cfg
        .scenario(Model::Mr, roads)
        .unwrap()
        .chunked(TABLE_MEMORY)
        .unwrap();
    let mut cpu = CpuEvaluator::new(Precision::F32);
    let mut full = TimeDomain::new(&mut cpu, &prepared);
    for (speed, p) in runs[0].speeds.iter().enumerate() {
        let items =
            [p.optimum, cfg.vehicle_design(p.ks_classic)].map(|design| Item { design, speed });
        let want = full.evaluate(&items, &cfg.weights, MetricSet::All).unwrap();
        for (got, want) in [&p.opt, &p.classic].iter().zip(&want.summaries) {
            assert!(
                got.a_w.is_finite() && got.a_w > 0.0,
                "v {}: a_w {}",
                p.speed,
                got.a_w
            );
            assert_eq!(got.a_w.to_bits(), want.a_w.to_bits(), "v {}", p.speed);
            assert_eq!(got.j, want.j, "v {}", p.speed);
        }
    }
}

/// Without the cascade a batch gives the same J1, J2, travel and lift-off bit for bit, and J
/// that reads the weighted force is refused from it rather than computed from NaN.
#[test]
fn an_unweighted_batch_keeps_every_other_metric_and_refuses_wk_comfort() {
    let cfg = config();
    let roads = Arc::new(cfg.road.build().unwrap());
    let prepared = cfg
        .scenario(Model::Mr, roads)
        .unwrap()
        .chunked(TABLE_MEMORY)
        .unwrap();
    let designs = [9_000.0, 25_000.0].map(|ks| cfg.vehicle.design(ks));
    let items: Vec<Item> = designs
        .iter()
        .flat_map(|&design| (0..2).map(move |speed| Item { design, speed }))
        .collect();
    let mut cpu = CpuEvaluator::new(Precision::F32);
    let all = prepared
        .evaluate_set(&mut cpu, &items, MetricSet::All)
        .unwrap();
    let unweighted = prepared
        .evaluate_set(&mut cpu, &items, MetricSet::Unweighted)
        .unwrap();
    assert_eq!(all.len(), unweighted.len());
    for (a, u) in all.iter().zip(&unweighted) {
        assert!(!a.failed && a.a_w > 0.0 && a.j1_wk > 0.0);
        assert_eq!(
            (
                a.j1,
                a.j2,
                a.travel_rms,
                a.travel_peak,
                a.lift_off_fraction,
                a.steps,
                a.failed
            ),
            (
                u.j1,
                u.j2,
                u.travel_rms,
                u.travel_peak,
                u.lift_off_fraction,
                u.steps,
                u.failed
            )
        );
        assert!(u.a_w.is_nan() && u.j1_wk.is_nan());
    }
    let wk = Weights {
        comfort_measure: Comfort::Wk,
        ..cfg.weights
    };
    assert_eq!(MetricSet::read_by(&wk), MetricSet::All);
    let err = TimeDomain::new(&mut cpu, &prepared)
        .evaluate(
            &crate::common::study_items(&items),
            &wk,
            MetricSet::Unweighted,
        )
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("wk") && err.contains("MetricSet::All"),
        "{err}"
    );
}

/// The files and the table of a study whose generations skip the cascade hold real a_w values,
/// and no NaN anywhere.
#[test]
fn no_output_of_such_a_study_holds_a_nan() {
    let dir = std::env::temp_dir().join(format!("suspgpu-metric-set-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["run", "--speeds", "10,30", "--roads", "2", "--length", "20"])
        .args([
            "--population",
            "6",
            "--generations",
            "3",
            "--bootstrap",
            "20",
        ])
        .args(["--model", "mr", "--backend", "cpu", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let rows: Vec<ResultRow> = csv::Reader::from_path(dir.join("results.csv"))
        .unwrap()
        .deserialize()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert!(r.a_w_m_s2.is_finite() && r.a_w_m_s2 > 0.0, "{}", r.a_w_m_s2);
        assert!(r.a_w_classic_m_s2.is_finite() && r.a_w_classic_m_s2 > 0.0);
    }
    let stdout = String::from_utf8(out.stdout).unwrap();
    for (name, text) in std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap_or_default(),
            )
        })
        .chain([("stdout".to_string(), stdout)])
    {
        assert!(!text.contains("NaN"), "{name} holds a NaN");
    }
    // JSON writes a NaN as null.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    for p in json["runs"][0]["speeds"].as_array().unwrap() {
        for design in ["opt", "classic"] {
            let a_w = p[design]["a_w"].as_f64();
            assert!(a_w.is_some_and(|a| a > 0.0), "{design} a_w {a_w:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
