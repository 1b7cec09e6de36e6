//! NSGA-II against problems with analytic Pareto fronts: ZDT1 (Zitzler, Deb & Thiele 2000) and a
//! one-gene two-objective problem, with and without a constraint; and its contracts.

use suspgpu::optim::nsga2::Point;
use suspgpu::optim::{AskTell, Gene, Nsga2, Nsga2Config, ParetoFitness};

fn run(
    genes: &[Gene],
    config: &Nsga2Config,
    seed: u64,
    f: impl Fn(&[f64]) -> ParetoFitness,
) -> Nsga2 {
    let mut nsga = Nsga2::seeded(genes, config, seed).unwrap();
    while !nsga.is_done() {
        let asked = nsga.ask();
        let told: Vec<ParetoFitness> = asked.iter().map(|g| f(g)).collect();
        nsga.tell(&told).unwrap();
    }
    nsga
}

/// ZDT1 with `n` genes in [0, 1]: f1 = x1, f2 = g (1 − √(f1/g)), g = 1 + 9 Σ_{i>1} x_i/(n−1);
/// the front is g = 1: f2 = 1 − √f1, f1 in [0, 1].
fn zdt1(x: &[f64]) -> ParetoFitness {
    let n = x.len() as f64;
    let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (n - 1.0);
    ParetoFitness::new(vec![x[0], g * (1.0 - (x[0] / g).sqrt())], 0.0)
}

/// After 250 generations the front's mean distance in f2 from f2 = 1 − √f1 is below 2e-3 and
/// its largest below 5e-2 (a point off the front stays non-dominated while no population point
/// lies just left of it), and the front covers f1 in [0.02, 0.98].
#[test]
fn zdt1_front_lies_on_the_analytic_front_and_spans_it() {
    let genes: Vec<Gene> = (0..10)
        .map(|i| Gene::new(&format!("x{i}"), 0.0, 1.0).unwrap())
        .collect();
    let config = Nsga2Config {
        population: 100,
        generations: 250,
        ..Nsga2Config::default()
    };
    for seed in [1, 2] {
        let front = run(&genes, &config, seed, zdt1).front();
        assert!(front.len() >= 50, "seed {seed}: {} points", front.len());
        let off: Vec<f64> = front
            .iter()
            .map(|p| {
                let [f1, f2] = [p.fitness.objectives[0], p.fitness.objectives[1]];
                (f2 - (1.0 - f1.sqrt())).abs()
            })
            .collect();
        let mean = off.iter().sum::<f64>() / off.len() as f64;
        let worst = off.iter().copied().fold(0.0, f64::max);
        assert!(
            mean < 2e-3 && worst < 5e-2,
            "seed {seed}: mean {mean}, worst {worst}"
        );
        let f1 = front.iter().map(|p| p.fitness.objectives[0]);
        assert!(f1.clone().fold(f64::INFINITY, f64::min) < 0.02);
        assert!(f1.fold(0.0, f64::max) > 0.98);
    }
}

/// f1 = x², f2 = (x − 2)² on [−5, 5]: the Pareto set is x in [0, 2] (below 0 or above 2 both
/// objectives can improve together). With x <= `limit` as a constraint it is [0, limit].
fn two_parabolas(limit: f64) -> impl Fn(&[f64]) -> ParetoFitness {
    move |x: &[f64]| {
        ParetoFitness::new(
            vec![x[0] * x[0], (x[0] - 2.0).powi(2)],
            (x[0] - limit).max(0.0),
        )
    }
}

fn front_genes(front: &[Point]) -> Vec<f64> {
    let mut x: Vec<f64> = front.iter().map(|p| p.genome[0]).collect();
    x.sort_by(f64::total_cmp);
    x
}

/// The front's genes lie in the Pareto set (to 1e-3 of its length: a point just outside it is
/// non-dominated until the population holds the end itself), cover it end to end (within 2 %
/// of its length) and leave no gap wider than 10 % of it.
fn assert_covers(x: &[f64], low: f64, high: f64) {
    let length = high - low;
    let slack = 1e-3 * length;
    assert!(
        x.iter().all(|&v| v >= low - slack && v <= high + slack),
        "{x:?}"
    );
    assert!(
        x[0] - low < 0.02 * length && high - x[x.len() - 1] < 0.02 * length,
        "{x:?}"
    );
    let widest = x.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    assert!(widest < 0.1 * length, "gap {widest}");
}

#[test]
fn one_gene_front_is_the_analytic_pareto_set() {
    let genes = [Gene::new("x", -5.0, 5.0).unwrap()];
    let config = Nsga2Config {
        population: 60,
        generations: 60,
        ..Nsga2Config::default()
    };
    let nsga = run(&genes, &config, 3, two_parabolas(f64::INFINITY));
    assert_covers(&front_genes(&nsga.front()), 0.0, 2.0);
}

#[test]
fn constrained_front_is_the_feasible_part_of_the_pareto_set() {
    let genes = [Gene::new("x", -5.0, 5.0).unwrap()];
    let config = Nsga2Config {
        population: 60,
        generations: 60,
        ..Nsga2Config::default()
    };
    let nsga = run(&genes, &config, 4, two_parabolas(1.0));
    let front = nsga.front();
    assert!(front.iter().all(|p| p.fitness.is_feasible()));
    assert_covers(&front_genes(&front), 0.0, 1.0);
}

/// Nothing feasible (x <= −6 on [−5, 5]): the front is the least-violating design, near x = −5
/// (within 1e-3 of the width: the bounded operators approach a bound without reaching it).
#[test]
fn infeasible_problem_fronts_the_least_violating_design() {
    let genes = [Gene::new("x", -5.0, 5.0).unwrap()];
    let config = Nsga2Config {
        population: 20,
        generations: 30,
        ..Nsga2Config::default()
    };
    let front = run(&genes, &config, 5, two_parabolas(-6.0)).front();
    assert!(
        front
            .iter()
            .all(|p| p.genome == front[0].genome && p.genome[0] < -4.99),
        "{front:?}"
    );
}

#[test]
fn same_seed_same_front_bit_for_bit_and_tell_is_checked() {
    let genes = [Gene::new("x", -5.0, 5.0).unwrap()];
    let config = Nsga2Config {
        population: 20,
        generations: 10,
        ..Nsga2Config::default()
    };
    let a = run(&genes, &config, 9, two_parabolas(1.0)).front();
    let b = run(&genes, &config, 9, two_parabolas(1.0)).front();
    assert_eq!(a, b);
    assert_ne!(a, run(&genes, &config, 10, two_parabolas(1.0)).front());

    let mut nsga = Nsga2::seeded(&genes, &config, 0).unwrap();
    assert!(nsga.tell(&[]).is_err(), "tell before ask");
    let asked = nsga.ask();
    assert_eq!(nsga.ask(), asked);
    let one = ParetoFitness::new(vec![1.0, 2.0], 0.0);
    assert!(nsga.tell(&vec![one.clone(); asked.len() - 1]).is_err());
    let mut mixed = vec![one; asked.len()];
    mixed[3] = ParetoFitness::new(vec![1.0], 0.0);
    assert!(nsga.tell(&mixed).is_err(), "objective counts differ");
    assert!(Nsga2::seeded(
        &genes,
        &Nsga2Config {
            population: 2,
            ..config
        },
        0
    )
    .is_err());
}

// The study's fronts against a dense scan of the linear model in the frequency domain.

mod study {

    use suspgpu::config::{Config, Models, Objectives, Speeds};

    use suspgpu::model::frequency::frequency_domain_summary;
    use suspgpu::model::frequency::FreqSum;

    use suspgpu::study::results::ParetoRun;

    fn fronts(cfg: &Config) -> Vec<ParetoRun> {
        crate::common::study(cfg).fronts
    }

    /// (J1, J2) of the linear model at k_s, computed directly.
    fn j1_j2(cfg: &Config, speed: f64, ks: f64) -> [f64; 2] {
        let s = frequency_domain_summary(
            &cfg.vehicle,
            &cfg.vehicle.design(ks),
            &cfg.road.spectrum(),
            &cfg.road.harmonics,
            speed,
            FreqSum::Continuous,
            &cfg.weights,
        )
        .unwrap();
        [s.j1, s.j2]
    }

    fn dominates(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
        a[0] < b[0] * (1.0 - tol) && a[1] < b[1] * (1.0 - tol)
    }

    /// The measure, 1e-3 relative: every non-dominated point of a 4 001-point scan of k_s whose
    /// J1 lies within the front's J1 range has its J2 within 1e-3 of the front's (interpolated
    /// linearly in J1); the front spans the scan's non-dominated J1 range to 1e-3; no front point
    /// is dominated by a scan point by more than 1e-3 in both objectives; and the weighted
    /// optimum's J is the front's lowest 0.15 J1 + 0.85 J2 to 1e-3.
    #[test]
    fn linear_front_agrees_with_a_dense_scan_of_the_stiffness() {
        let mut cfg = Config {
            speeds: Speeds::parse("10,30").unwrap(),
            ..Config::default()
        };
        cfg.study.models = Models::Linear;
        cfg.study.objective = Objectives::Pareto;
        let runs = fronts(&cfg);
        assert_eq!(runs.len(), 1);
        let tol = 1e-3;
        let [lo, hi] = cfg.search.ks_bounds;
        for s in &runs[0].speeds {
            let scan: Vec<[f64; 2]> = (0..4001)
                .map(|i| j1_j2(&cfg, s.speed, lo * (hi / lo).powf(i as f64 / 4000.0)))
                .collect();
            let non_dominated: Vec<[f64; 2]> = scan
                .iter()
                .copied()
                .filter(|&p| !scan.iter().any(|&q| dominates(q, p, 0.0)))
                .collect();
            let front: Vec<[f64; 2]> = s
                .front
                .iter()
                .map(|p| [p.summary.j1, p.summary.j2])
                .collect();
            assert!(front.len() >= 50, "{} points", front.len());
            assert!(
                front.windows(2).all(|w| w[0][0] <= w[1][0]),
                "ordered by J1"
            );
            let (f_lo, f_hi) = (front[0][0], front[front.len() - 1][0]);
            let s_lo = non_dominated
                .iter()
                .map(|p| p[0])
                .fold(f64::INFINITY, f64::min);
            let s_hi = non_dominated.iter().map(|p| p[0]).fold(0.0, f64::max);
            assert!(
                f_lo <= s_lo * (1.0 + tol) && f_hi >= s_hi * (1.0 - tol),
                "span {f_lo}..{f_hi} vs {s_lo}..{s_hi}"
            );
            for p in non_dominated
                .iter()
                .filter(|p| p[0] >= f_lo && p[0] <= f_hi)
            {
                let k = front.partition_point(|f| f[0] < p[0]).max(1);
                let (a, b) = (front[k - 1], front[k]);
                let j2 = if b[0] > a[0] {
                    a[1] + (b[1] - a[1]) * (p[0] - a[0]) / (b[0] - a[0])
                } else {
                    a[1].min(b[1])
                };
                assert!(
                    (p[1] / j2 - 1.0).abs() < tol,
                    "v {}: scan {p:?} vs front J2 {j2}",
                    s.speed
                );
            }
            for f in &front {
                assert!(
                    !scan.iter().any(|&q| dominates(q, *f, tol)),
                    "v {}: {f:?} dominated",
                    s.speed
                );
            }
            let weighted = |p: [f64; 2]| 0.15 * p[0] + 0.85 * p[1];
            let best_on_front = front
                .iter()
                .map(|&p| weighted(p))
                .fold(f64::INFINITY, f64::min);
            assert!((s.weighted.summary.j / best_on_front - 1.0).abs() < tol);
            assert!(s.front.iter().all(|p| p.feasible) && s.weighted.feasible);
        }
    }
}

/// The command writes pareto.csv whose marked rows are the weighted study's results.csv rows
/// (same roads), one summary line per speed giving the front's size as pareto.csv holds it, the
/// figure and the report's section; a repeated objective is refused.
#[test]
fn pareto_run_writes_fronts_beside_the_weighted_results() {
    use suspgpu::output::files::{ParetoRow, ResultRow};
    let dir = std::env::temp_dir().join(format!("suspgpu-pareto-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_suspgpu"))
            .args(["run", "--model", "linear", "--speeds", "10,30", "--quiet"])
            .args(["--objective", "pareto", "--backend", "cpu", "--out"])
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--max-travel-rms", "1"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let rows: Vec<ParetoRow> = csv::Reader::from_path(dir.join("pareto.csv"))
        .unwrap()
        .deserialize()
        .map(|r| r.unwrap())
        .collect();
    let results: Vec<ResultRow> = csv::Reader::from_path(dir.join("results.csv"))
        .unwrap()
        .deserialize()
        .map(|r| r.unwrap())
        .collect();
    for r in &results {
        let at = |point: &'static str| {
            rows.iter()
                .filter(move |p| p.speed_m_s == r.speed_m_s && p.point == point)
        };
        let weighted: Vec<&ParetoRow> = at("weighted").collect();
        assert_eq!(weighted.len(), 1);
        assert_eq!((weighted[0].j1_n, weighted[0].j2_n), (r.j1_n, r.j2_n));
        assert_eq!(at("classic").next().unwrap().j2_n, r.j2_classic_n);
        let n = at("front").count();
        assert!(at("front").all(|p| p.feasible));
        let line = format!("linear {} m/s: front of {n} points", r.speed_m_s);
        assert!(stdout.contains(&line), "{line} not in {stdout}");
    }
    assert!(dir.join("pareto_linear.svg").exists());
    let report = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(report.contains("<h2>Pareto fronts</h2>") && report.contains("pareto_linear.svg"));
    let refused = run(&["--pareto-objectives", "J1,J1", "--force"]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("two different objectives"));
    let _ = std::fs::remove_dir_all(&dir);
}
