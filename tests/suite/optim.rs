//! The optimisers against bounded analytic functions with known minima, and their contracts:
//! reproducibility, elitism, no repeated asks, failed costs, validation.

use suspgpu::optim::{
    brent_min, minimize, AskTell, Brent, BrentConfig, Fitness, Ga, GaConfig, Gene,
    GenerationRecord, Minimizer,
};

const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

fn gene(name: &str, low: f64, high: f64) -> Gene {
    Gene::new(name, low, high).unwrap()
}

/// Unconstrained costs as the optimisers are told them.
fn feasible(costs: &[f64]) -> Vec<Fitness> {
    costs.iter().map(|&c| Fitness::from(c)).collect()
}

/// Each genome evaluated by `f` alone, as a batch evaluator would.
fn batch(f: impl Fn(&[f64]) -> f64) -> impl FnMut(&[Vec<f64>]) -> Vec<f64> {
    move |genomes| genomes.iter().map(|g| f(g)).collect()
}

fn run_ga(genes: &[Gene], config: &GaConfig, seed: u64, f: impl Fn(&[f64]) -> f64) -> Ga {
    let mut ga = Ga::seeded(genes, config, seed).unwrap();
    minimize(&mut ga, batch(f)).unwrap();
    ga
}

/// Asserts that every seed's best genome is within `tol` of `minimum`, gene by gene.
fn assert_ga_finds(
    genes: &[Gene],
    config: &GaConfig,
    f: impl Fn(&[f64]) -> f64 + Copy,
    minimum: &[f64],
    tol: f64,
) {
    for seed in SEEDS {
        let (x, _) = run_ga(genes, config, seed, f).best();
        let off = x.iter().zip(minimum).map(|(a, b)| (a - b).abs());
        assert!(
            off.fold(0.0, f64::max) <= tol,
            "seed {seed}: {x:?}, want {minimum:?} ± {tol}"
        );
    }
}

fn bits(history: &[GenerationRecord]) -> Vec<[u64; 4]> {
    history
        .iter()
        .map(|r| {
            [
                r.generation as u64,
                r.best.to_bits(),
                r.mean.to_bits(),
                r.evaluations as u64,
            ]
        })
        .collect()
}

// GA accuracy. Tolerances are on x and at least 10 times the worst error seen over seeds 1..=30
// (the tests run five).

#[test]
fn ga_finds_an_interior_minimum_in_1d() {
    let genes = [gene("x", -10.0, 10.0)];
    assert_ga_finds(
        &genes,
        &GaConfig::default(),
        |x| (x[0] - 3.0).powi(2),
        &[3.0],
        1e-8,
    );
}

/// Clamping puts offspring exactly on the bound, so the bound itself is found.
#[test]
fn ga_finds_a_minimum_on_a_bound_exactly() {
    let genes = [gene("x", 2.0, 5.0)];
    assert_ga_finds(&genes, &GaConfig::default(), |x| x[0], &[2.0], 0.0);
    assert_ga_finds(
        &genes,
        &GaConfig::default(),
        |x| (x[0] - 7.0).powi(2),
        &[5.0],
        0.0,
    );
}

#[test]
fn ga_finds_a_shifted_sphere_in_2d() {
    let genes = [gene("x", -5.0, 5.0), gene("y", -5.0, 5.0)];
    let sphere = |x: &[f64]| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2);
    assert_ga_finds(&genes, &GaConfig::default(), sphere, &[1.0, -2.0], 1e-6);
}

/// Rosenbrock's curved valley is nearly flat along its floor, so progress along it is slow: with
/// the default budget one of the five seeds stops 1.4e-2 away. With 100 × 300 the worst of 30
/// seeds was 4.4e-3; hence the bigger budget and the looser tolerance.
#[test]
fn ga_gets_near_the_rosenbrock_minimum() {
    let genes = [gene("x", -2.0, 2.0), gene("y", -2.0, 2.0)];
    let config = GaConfig {
        population: 100,
        generations: 300,
        ..GaConfig::default()
    };
    let rosenbrock = |x: &[f64]| 100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2);
    assert_ga_finds(&genes, &config, rosenbrock, &[1.0, 1.0], 5e-2);
}

// Reproducibility.

#[test]
fn same_seed_same_run_bit_for_bit() {
    let genes = [gene("x", -5.0, 5.0), gene("y", -5.0, 5.0)];
    let f = |x: &[f64]| (x[0] - 1.0).powi(2) + (x[1] * x[0]).sin().powi(2);
    let one = run_ga(&genes, &GaConfig::default(), 42, f);
    let two = run_ga(&genes, &GaConfig::default(), 42, f);
    let genome_bits = |ga: &Ga| ga.best().0.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(genome_bits(&one), genome_bits(&two));
    assert_eq!(bits(one.history()), bits(two.history()));
    let other = run_ga(&genes, &GaConfig::default(), 43, f);
    assert_ne!(bits(one.history()), bits(other.history()));
}

// Elitism and asks.

/// Runs to the end, checking that no genome is asked twice and, after generation 0, that at most
/// `population - kept` are asked; returns the history.
fn run_counting_asks(config: &GaConfig, kept: usize) -> Vec<GenerationRecord> {
    let genes = [gene("x", -5.0, 5.0), gene("y", -5.0, 5.0)];
    let f = |x: &[f64]| (x[0] - 1.0).powi(2) + (x[1] + 2.0).powi(2);
    let mut ga = Ga::seeded(&genes, config, 9).unwrap();
    let mut asked_before = std::collections::BTreeSet::new();
    while !ga.is_done() {
        let asked = ga.ask();
        if ga.generation() > 0 {
            assert!(asked.len() <= config.population - kept, "{}", asked.len());
        }
        for genome in &asked {
            let key: Vec<u64> = genome.iter().map(|x| x.to_bits()).collect();
            assert!(asked_before.insert(key), "{genome:?} asked twice");
        }
        ga.tell(&feasible(&batch(f)(&asked))).unwrap();
    }
    assert_eq!(ga.evaluations(), asked_before.len());
    assert_eq!(ga.best().1.cost, ga.history().last().unwrap().best);
    ga.history().to_vec()
}

#[test]
fn best_never_worsens_and_elites_are_not_asked_again() {
    // 4 elites over two islands of 25: two each. One elite over two islands of 10: each island
    // still keeps its best, or the population's best could be lost.
    for (population, elites, kept) in [(50, 4, 4), (20, 1, 2)] {
        let config = GaConfig {
            population,
            elite_count: Some(elites),
            ..GaConfig::default()
        };
        let history = run_counting_asks(&config, kept);
        assert!(history.windows(2).all(|w| w[1].best <= w[0].best));
    }
}

#[test]
fn duplicates_are_asked_once_and_asking_again_repeats_the_ask() {
    let genes = [gene("x", 0.0, 10.0)];
    let config = GaConfig {
        population: 6,
        islands: 1,
        ..GaConfig::default()
    };
    let rows = vec![
        vec![1.0],
        vec![2.0],
        vec![1.0],
        vec![2.0],
        vec![1.0],
        vec![3.0],
    ];
    let mut ga = Ga::seeded(&genes, &config, 0)
        .unwrap()
        .with_initial_population(rows)
        .unwrap();
    let asked = ga.ask();
    assert_eq!(asked, vec![vec![1.0], vec![2.0], vec![3.0]]);
    assert_eq!(ga.ask(), asked);
    ga.tell(&feasible(&[1.0, 2.0, 3.0])).unwrap();
    // Mean over the population, duplicates included: (3 × 1 + 2 × 2 + 3) / 6.
    assert_eq!(ga.history()[0].mean, 10.0 / 6.0);
    assert_eq!(ga.history()[0].evaluations, 3);
}

#[test]
fn wrong_cost_count_is_an_error_and_the_ask_stays_open() {
    let genes = [gene("x", 0.0, 1.0)];
    let mut ga = Ga::seeded(&genes, &GaConfig::default(), 0).unwrap();
    assert!(ga.tell(&[]).is_err(), "tell before ask");
    let asked = ga.ask();
    let err = ga
        .tell(&feasible(&vec![0.0; asked.len() - 1]))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&asked.len().to_string()), "{err}");
    ga.tell(&feasible(&vec![0.0; asked.len()])).unwrap();
    let mut brent = Brent::new(&genes, &BrentConfig::default()).unwrap();
    brent.ask();
    assert!(brent.tell(&feasible(&[1.0, 2.0])).is_err());
    brent.tell(&feasible(&[1.0])).unwrap();
}

// Failed evaluations.

#[test]
fn nan_costs_count_as_infinite() {
    let genes = [gene("x", 0.0, 10.0)];
    let f = |x: &[f64]| {
        if x[0] > 5.0 {
            f64::NAN
        } else {
            (x[0] - 3.0).powi(2)
        }
    };
    for seed in SEEDS {
        let ga = run_ga(&genes, &GaConfig::default(), seed, f);
        let (x, cost) = ga.best();
        assert!(
            (x[0] - 3.0).abs() < 1e-8 && cost.cost.is_finite(),
            "seed {seed}: {x:?}"
        );
        assert!(ga
            .history()
            .iter()
            .all(|r| r.best.is_finite() && r.mean.is_finite()));
    }
    let mut ga = Ga::seeded(&genes, &GaConfig::default(), 0).unwrap();
    let asked = ga.ask();
    ga.tell(&feasible(&vec![f64::NAN; asked.len()])).unwrap();
    assert_eq!(ga.best().1, Fitness::FAILED);
    assert_eq!(ga.history()[0].best, f64::INFINITY);
    assert_eq!(ga.history()[0].mean, f64::INFINITY);

    let (x, fx, _) = brent_min(|x| f(&[x]), 0.0, 10.0, 1e-6).unwrap();
    assert!((x - 3.0).abs() <= 1e-6 && fx.is_finite(), "{x}");
}

// Brent.

#[test]
fn brent_finds_a_smooth_minimum_to_the_tolerance() {
    // x^4 - 3x has its minimum at (3/4)^(1/3); not a parabola, so it takes several steps. Below
    // xtol ~ 1e-8 the √ε |x| floor of the step (as in fminbnd) sets the accuracy instead.
    let want = 0.75f64.cbrt();
    for xtol in [1e-2, 1e-4, 1e-6] {
        let (x, fx, evals) = brent_min(|x| x.powi(4) - 3.0 * x, -1.0, 3.0, xtol).unwrap();
        assert!((x - want).abs() <= xtol, "xtol {xtol}: {x}");
        assert_eq!(fx, x.powi(4) - 3.0 * x);
        assert!(evals < 50, "{evals} evaluations");
    }
}

#[test]
fn brent_counts_every_evaluation_once() {
    let mut calls = 0;
    let (_, _, evals) = brent_min(
        |x| {
            calls += 1;
            (x - 3.0).powi(2)
        },
        -10.0,
        10.0,
        1e-4,
    )
    .unwrap();
    assert_eq!(evals, calls);
}

/// A bound that the search converged against is asked once at the end, so it is exact.
#[test]
fn brent_finds_a_minimum_on_a_bound_exactly() {
    assert_eq!(brent_min(|x| x, 2.0, 5.0, 1e-4).unwrap().0, 2.0);
    assert_eq!(brent_min(|x| -x, 2.0, 5.0, 1e-4).unwrap().0, 5.0);
    assert_eq!(
        brent_min(|x| (x - 7.0).powi(2), 2.0, 5.0, 1e-4).unwrap().0,
        5.0
    );
}

/// The default tolerance is 1e-4 of the width; the GA with its defaults gets as close.
#[test]
fn brent_and_ga_agree_on_a_stiffness_like_cost() {
    let genes = [gene("k_s", 4000.0, 60000.0)];
    // Minimum at k = sqrt(1e4 × 4e4) = 20000, flat in the way J(k_s) is.
    let cost = |x: &[f64]| 1e4 / x[0] + x[0] / 4e4;
    let mut brent = Brent::new(&genes, &BrentConfig::default()).unwrap();
    let (kb, _) = minimize(&mut brent, batch(cost)).unwrap();
    let (kg, _) = run_ga(&genes, &GaConfig::default(), 7, cost).best();
    let tol = 1e-4 * 56000.0;
    assert!((kb[0] - 20000.0).abs() <= tol, "Brent {kb:?}");
    assert!(
        (kg[0] - kb[0]).abs() <= 2.0 * tol,
        "GA {kg:?}, Brent {kb:?}"
    );
}

#[test]
fn brent_and_ga_are_alike_behind_the_trait() {
    let genes = [gene("x", -10.0, 10.0)];
    let mut optimisers: Vec<Box<dyn Minimizer>> = vec![
        Box::new(Ga::seeded(&genes, &GaConfig::default(), 1).unwrap()),
        Box::new(Brent::new(&genes, &BrentConfig::default()).unwrap()),
    ];
    for opt in &mut optimisers {
        let (x, _) = minimize(opt.as_mut(), batch(|x| (x[0] - 3.0).powi(2))).unwrap();
        assert!((x[0] - 3.0).abs() < 1e-3);
        assert!(opt.is_done() && opt.ask().is_empty());
        assert_eq!(opt.history().len(), opt.generation());
    }
}

// Validation.

fn error_of(config: GaConfig) -> String {
    config.validate().unwrap_err().to_string()
}

#[test]
fn bad_settings_are_named_with_their_value() {
    for population in [0, 1] {
        let err = error_of(GaConfig {
            population,
            ..GaConfig::default()
        });
        assert!(
            err.contains("population") && err.contains(&format!("= {population}")),
            "{err}"
        );
    }
    let err = error_of(GaConfig {
        crossover_fraction: 1.5,
        ..GaConfig::default()
    });
    assert!(
        err.contains("crossover_fraction") && err.contains("1.5"),
        "{err}"
    );
    let err = error_of(GaConfig {
        population: 5,
        islands: 3,
        ..GaConfig::default()
    });
    assert!(err.contains("islands") && err.contains('3'), "{err}");
    let err = error_of(GaConfig {
        elite_count: Some(50),
        ..GaConfig::default()
    });
    assert!(err.contains("elite_count") && err.contains("50"), "{err}");
    assert!(GaConfig::default().validate().is_ok());
    // The optimisers check their settings too.
    let genes = [gene("x", 0.0, 1.0)];
    let zero = GaConfig {
        population: 0,
        ..GaConfig::default()
    };
    assert!(Ga::seeded(&genes, &zero, 0).is_err());
    let xtol = BrentConfig {
        xtol: Some(-1.0),
        ..BrentConfig::default()
    };
    assert!(Brent::new(&genes, &xtol)
        .unwrap_err()
        .to_string()
        .contains("-1"));
}

#[test]
fn bad_bounds_are_named_with_the_gene() {
    let err = Gene::new("k_s", 60000.0, 4000.0).unwrap_err().to_string();
    assert!(
        err.contains("k_s") && err.contains("60000") && err.contains("4000"),
        "{err}"
    );
    assert!(Gene::new("c", 1.0, 1.0).is_err());
    assert!(Gene::new("c", f64::NAN, 1.0).is_err());
    assert!(brent_min(|x| x, 5.0, 2.0, 1e-4).is_err());
    let two = [gene("x", 0.0, 1.0), gene("y", 0.0, 1.0)];
    assert!(Brent::new(&two, &BrentConfig::default()).is_err());
    assert!(Ga::seeded(&[], &GaConfig::default(), 0).is_err());
}

#[test]
fn configs_read_with_defaults_and_reject_unknown_keys() {
    let config: GaConfig = serde_json::from_str(r#"{"population": 20}"#).unwrap();
    assert_eq!(
        config,
        GaConfig {
            population: 20,
            ..GaConfig::default()
        }
    );
    assert!(serde_json::from_str::<GaConfig>(r#"{"populaton": 20}"#).is_err());
    let config: BrentConfig = serde_json::from_str(r#"{"xtol": 0.5}"#).unwrap();
    assert_eq!(config.xtol, Some(0.5));
}

/// With a resolution, a generation asks each cell of the grid once and never a known cell, and
/// every genome of the population then holds the genome its cell was told for.
#[test]
fn ga_resolution_serves_nearby_genomes_from_the_cache() {
    let genes = [gene("x", 0.0, 1.0)];
    let config = GaConfig {
        resolution: 1e-3,
        ..GaConfig::default()
    };
    let mut ga = Ga::seeded(&genes, &config, 7).unwrap();
    let cell = |x: &[f64]| (x[0] / 1e-3).round() as i64;
    let mut told = std::collections::BTreeSet::new();
    while !ga.is_done() {
        let asked = ga.ask();
        let cells: std::collections::BTreeSet<i64> = asked.iter().map(|x| cell(x)).collect();
        assert_eq!(
            cells.len(),
            asked.len(),
            "a cell asked twice in one generation"
        );
        assert!(cells.is_disjoint(&told), "a known cell asked again");
        told.extend(cells);
        let costs: Vec<f64> = asked.iter().map(|x| (x[0] - 0.3).powi(2)).collect();
        ga.tell(&feasible(&costs)).unwrap();
    }
    let (x, Fitness { cost, .. }) = ga.best();
    assert!((x[0] - 0.3).abs() <= 1e-3, "{x:?}");
    assert_eq!(
        cost,
        (x[0] - 0.3).powi(2),
        "the cost is the best genome's own"
    );
}

// Constraints (Deb's feasibility rules).

/// min (x − 3)² subject to x <= 2 on [0, 10]: the optimum is the bound of the feasible set,
/// x = 2, though every infeasible x in (2, 4) costs less.
#[test]
fn ga_under_a_constraint_finds_the_feasible_minimum_on_its_boundary() {
    let genes = [gene("x", 0.0, 10.0)];
    for seed in SEEDS {
        let mut ga = Ga::seeded(&genes, &GaConfig::default(), seed).unwrap();
        let (x, fitness) = minimize(&mut ga, |asked: &[Vec<f64>]| {
            asked
                .iter()
                .map(|g| Fitness::new((g[0] - 3.0).powi(2), (g[0] / 2.0 - 1.0).max(0.0)))
                .collect::<Vec<_>>()
        })
        .unwrap();
        assert!(fitness.is_feasible(), "seed {seed}: {fitness:?}");
        assert!((x[0] - 2.0).abs() < 1e-3, "seed {seed}: {x:?}");
        assert_eq!(fitness.cost, (x[0] - 3.0).powi(2));
    }
}

/// x + 1 <= 0.5 cannot hold on [0, 10]: the GA ends at the least violation, x = 0, whatever
/// the cost says (it favours x = 10).
#[test]
fn ga_with_nothing_feasible_ends_at_the_least_violation() {
    let genes = [gene("x", 0.0, 10.0)];
    let mut ga = Ga::seeded(&genes, &GaConfig::default(), 1).unwrap();
    let (x, fitness) = minimize(&mut ga, |asked: &[Vec<f64>]| {
        asked
            .iter()
            .map(|g| Fitness::new(-g[0], (g[0] + 1.0) / 0.5 - 1.0))
            .collect::<Vec<_>>()
    })
    .unwrap();
    assert!(!fitness.is_feasible());
    assert_eq!(x, vec![0.0]);
    assert_eq!(fitness.violation, 1.0);
}

/// Brent searches on the cost (towards the infeasible x = 3 under x <= 2.9); its best is the
/// best point told by feasibility rules.
#[test]
fn brent_reports_its_best_feasible_point() {
    let genes = [gene("x", 0.0, 10.0)];
    let mut brent = Brent::new(&genes, &BrentConfig::default()).unwrap();
    let mut told = Vec::new();
    let (x, fitness) = minimize(&mut brent, |asked: &[Vec<f64>]| {
        told.push(asked[0][0]);
        vec![Fitness::new(
            (asked[0][0] - 3.0).powi(2),
            (asked[0][0] / 2.9 - 1.0).max(0.0),
        )]
    })
    .unwrap();
    let want = told
        .iter()
        .copied()
        .filter(|&x| x <= 2.9)
        .min_by(|a, b| (a - 3.0).abs().total_cmp(&(b - 3.0).abs()))
        .expect("a feasible point was told");
    assert_eq!(x, vec![want]);
    assert!(fitness.is_feasible() && want < 2.9);
}
