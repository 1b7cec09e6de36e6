//! Constrained studies of the linear model in the frequency domain against brute force: dense
//! scans of the genome restricted to the feasible points, the unconstrained optimum beside the
//! constrained one, and the least-violating design where nothing is feasible.

use suspgpu::config::{Config, Genome, Models, Speeds};
use suspgpu::model::constraints::{Constraint, Constraints};
use suspgpu::model::frequency::frequency_domain_summary;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::objective::Summary;
use suspgpu::model::{Design, Parameter};
use suspgpu::optim::OptimizerKind;
use suspgpu::study::results::ModelRun;

fn linear_config(speeds: &str, genome: Genome, constraints: Constraints) -> Config {
    let mut cfg = Config {
        speeds: Speeds::parse(speeds).unwrap(),
        constraints,
        ..Config::default()
    };
    cfg.study.models = Models::Linear;
    cfg.search.genome = genome;
    cfg
}

fn run(cfg: &Config) -> ModelRun {
    let mut runs = crate::common::study(cfg).runs;
    assert_eq!(runs.len(), 1);
    runs.remove(0)
}

/// The frequency-domain summary of `design` at `speed` (mixed weights), computed directly.
fn summary(cfg: &Config, speed: f64, design: Design) -> Summary {
    frequency_domain_summary(
        &cfg.vehicle,
        &design,
        &cfg.road.spectrum(),
        &cfg.road.harmonics,
        speed,
        FreqSum::Continuous,
        &cfg.weights,
    )
    .unwrap()
}

/// `n` log-spaced values over `[low, high]`.
fn log_scan([low, high]: [f64; 2], n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| low * (high / low).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// The designs of a dense scan of k_s alone, or of (k_s, c).
fn scan(cfg: &Config, genome: Genome) -> Vec<Design> {
    let ks = |n| log_scan(cfg.search.ks_bounds, n);
    match genome {
        Genome::Stiffness => ks(4001)
            .into_iter()
            .map(|k| cfg.vehicle.design(k))
            .collect(),
        Genome::StiffnessDamping => ks(301)
            .into_iter()
            .flat_map(|k| {
                log_scan(cfg.search.damping_bounds, 301)
                    .into_iter()
                    .map(move |c| cfg.vehicle.design(k).with(Parameter::Damping, c))
            })
            .collect(),
        Genome::StiffnessControl => unreachable!("the linear model has no control genes"),
    }
}

/// The lowest J among the scan's feasible points, or None when none is feasible.
fn feasible_scan_minimum(cfg: &Config, speed: f64, genome: Genome) -> Option<f64> {
    scan(cfg, genome)
        .into_iter()
        .map(|d| summary(cfg, speed, d))
        .filter(|s| cfg.constraints.violation(s, suspgpu::config::Method::Freq) == 0.0)
        .map(|s| s.j)
        .min_by(f64::total_cmp)
}

/// A travel limit halfway between the unconstrained optimum's RMS travel and the least RMS
/// travel of the scan: active at the constrained optimum, yet feasible somewhere.
fn active_travel_limit(cfg: &Config, speed: f64, genome: Genome, unconstrained: &ModelRun) -> f64 {
    let at_optimum = unconstrained.speeds[0].opt.travel_rms;
    let least = scan(cfg, genome)
        .into_iter()
        .map(|d| summary(cfg, speed, d).travel_rms)
        .fold(f64::INFINITY, f64::min);
    assert!(least < 0.99 * at_optimum, "{least} vs {at_optimum}");
    0.5 * (least + at_optimum)
}

/// Runs the unconstrained study and the one with an active travel limit; the constrained optimum
/// is feasible, on the limit (travel within 1 % of it, as the results say), and its J is the
/// feasible scan minimum within `tol` (relative); it costs more than the unconstrained optimum.
fn travel_limit_is_active_at_the_feasible_scan_minimum(speed: f64, genome: Genome, tol: f64) {
    let speeds = speed.to_string();
    let free = linear_config(&speeds, genome, Constraints::default());
    let unconstrained = run(&free);
    assert!(unconstrained.speeds[0].feasibility.is_none());
    let limit = active_travel_limit(&free, speed, genome, &unconstrained);
    let cfg = linear_config(
        &speeds,
        genome,
        Constraints {
            max_travel_rms: Some(limit),
            ..Constraints::default()
        },
    );
    let constrained = run(&cfg);
    let p = &constrained.speeds[0];
    let f = p.feasibility.as_ref().expect("constrained runs assess");
    assert!(f.feasible, "{f:?}");
    assert_eq!(f.active, [Constraint::TravelRms]);
    assert!(p.opt.travel_rms <= limit && p.opt.travel_rms > 0.99 * limit);
    let direct = summary(&cfg, speed, p.optimum.corners()[0]);
    assert_eq!(direct.j, p.opt.j, "the reported J is the optimum's own");
    let best = feasible_scan_minimum(&cfg, speed, genome).expect("feasible points exist");
    assert!(
        (p.opt.j / best - 1.0).abs() < tol,
        "constrained J {} vs feasible scan {best}",
        p.opt.j
    );
    assert!(p.opt.j > unconstrained.speeds[0].opt.j);
}

/// 1e-4: the 4 001-point scan's spacing in J along the limit. At 30 m/s, where the RMS travel
/// varies with k_s by a few per cent (at 10 m/s it is nearly flat).
#[test]
fn stiffness_optimum_under_an_active_travel_limit_matches_the_feasible_scan() {
    travel_limit_is_active_at_the_feasible_scan_minimum(30.0, Genome::Stiffness, 1e-4);
}

/// 1e-3: the 301 × 301 scan's spacing.
#[test]
fn two_gene_optimum_under_an_active_travel_limit_matches_the_feasible_scan() {
    travel_limit_is_active_at_the_feasible_scan_minimum(10.0, Genome::StiffnessDamping, 1e-3);
}

/// A limit below every design's travel: the run reports the least-violating design (the scan's
/// least violation, within 1e-4), marked infeasible with its limits active, and says so.
#[test]
fn infeasible_limits_report_the_least_violating_design() {
    let free = linear_config("30", Genome::Stiffness, Constraints::default());
    let least = scan(&free, Genome::Stiffness)
        .into_iter()
        .map(|d| summary(&free, 30.0, d).travel_rms)
        .fold(f64::INFINITY, f64::min);
    let cfg = linear_config(
        "30",
        Genome::Stiffness,
        Constraints {
            max_travel_rms: Some(0.5 * least),
            ..Constraints::default()
        },
    );
    assert_eq!(feasible_scan_minimum(&cfg, 30.0, Genome::Stiffness), None);
    let r = run(&cfg);
    let p = &r.speeds[0];
    let f = p.feasibility.as_ref().unwrap();
    assert!(!f.feasible && f.active == [Constraint::TravelRms], "{f:?}");
    let least_violation = least / (0.5 * least) - 1.0;
    assert!(
        (f.violation / least_violation - 1.0).abs() < 1e-4,
        "{} vs {least_violation}",
        f.violation
    );
    let notes = suspgpu::study::notes(std::slice::from_ref(&r), 1);
    assert!(
        notes
            .iter()
            .any(|n| n.contains("NO feasible design at 30 m/s")),
        "{notes:?}"
    );
}

/// Lift-off and peak travel in the frequency domain are the Gaussian tails, and the study says
/// so; a lift-off limit above every design's lift-off changes nothing.
#[test]
fn slack_limits_leave_the_optimum_and_say_the_frequency_domain_is_gaussian() {
    let free = run(&linear_config(
        "20",
        Genome::Stiffness,
        Constraints::default(),
    ));
    let cfg = linear_config(
        "20",
        Genome::Stiffness,
        Constraints {
            max_lift_off: Some(1.0),
            max_travel_peak: Some(1.0),
            ..Constraints::default()
        },
    );
    let r = run(&cfg);
    assert_eq!(r.speeds[0].optimum, free.speeds[0].optimum);
    let f = r.speeds[0].feasibility.as_ref().unwrap();
    assert!(f.feasible && f.active.is_empty() && f.violation == 0.0);
    let notes = suspgpu::study::notes(std::slice::from_ref(&r), 1);
    assert!(
        notes.iter().any(|n| n.contains("Gaussian-tail")),
        "{notes:?}"
    );
}

#[test]
fn constraints_come_from_the_config_file_validated_and_refuse_brent() {
    let cfg: Config =
        toml::from_str("[constraints]\nmax_travel_rms = 0.01\nmax_lift_off = 0.05\n").unwrap();
    assert_eq!(cfg.constraints.max_travel_rms, Some(0.01));
    assert!(cfg.validate().is_ok());
    let bad: Config = toml::from_str("[constraints]\nmax_lift_off = 1.5\n").unwrap();
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("max-lift-off"));
    assert!(toml::from_str::<Config>("[constraints]\nmax_travel = 0.01\n").is_err());
    let mut brent = cfg.clone();
    brent.search.optimizer = OptimizerKind::Brent;
    let err = brent.validate().unwrap_err().to_string();
    assert!(
        err.contains("brent") && err.contains("--optimizer ga"),
        "{err}"
    );
}
