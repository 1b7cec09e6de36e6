//! The road class as a dimension of the schedule (`--class A,B,C`) against the physics: the
//! linear model's response is linear in the road, so every J scales with the road amplitude
//! (2 per class) and the optimum k_s* is the same for every class; and a class's slot does not
//! depend on the classes searched beside it.

use suspgpu::config::{Config, Method, Models, Speeds};
use suspgpu::model::RoadClass;
use suspgpu::study::results::{ModelRun, SpeedOptimum};

fn run(cfg: &Config) -> Vec<ModelRun> {
    crate::common::study(cfg).runs
}

/// The linear model at `speeds` over classes A, B and C.
fn linear_abc(speeds: &str, method: Method) -> Config {
    let mut cfg = Config {
        speeds: Speeds::parse(speeds).unwrap(),
        ..Config::default()
    };
    cfg.study.models = Models::Linear;
    cfg.study.linear_method = method;
    cfg.study.classes = vec![RoadClass::A, RoadClass::B, RoadClass::C];
    cfg
}

/// The slot of `class` at `speed`.
fn slot(run: &ModelRun, class: RoadClass, speed: f64) -> &SpeedOptimum {
    run.speeds
        .iter()
        .find(|s| s.class == Some(class) && s.speed == speed)
        .unwrap_or_else(|| panic!("no slot {class:?} at {speed} m/s"))
}

/// Per speed: k_s* of classes B and C within the optimiser's resolution of class A's (each
/// slot has its own GA seed, so they agree to the search's resolution, not bit for bit), J* and
/// J1*, J2* twice per class up (to `j_tol`, relative: the optima differ to second order in
/// J), and J of the classic design, the same design on every class, twice per class to 1e-12.
fn assert_scales_with_amplitude(cfg: &Config, run: &ModelRun, j_tol: f64) {
    let gene = run.genes[0];
    let ks_tol = cfg.search.ga.resolution * (gene.high - gene.low);
    assert_eq!(run.speeds.len(), 3 * cfg.speeds.values.len());
    for &v in &cfg.speeds.values {
        let a = slot(run, RoadClass::A, v);
        for (class, factor) in [(RoadClass::B, 2.0), (RoadClass::C, 4.0)] {
            let k = slot(run, class, v);
            let d_ks = (k.optimum.corners()[0].ks - a.optimum.corners()[0].ks).abs();
            assert!(
                d_ks <= ks_tol,
                "{v} m/s class {class:?}: ks* {} vs class A {} (tolerance {ks_tol})",
                k.optimum.corners()[0].ks,
                a.optimum.corners()[0].ks
            );
            for (what, ratio, tol) in [
                ("J*", k.opt.j / a.opt.j, j_tol),
                ("J1*", k.opt.j1 / a.opt.j1, 1e3 * j_tol),
                ("J2*", k.opt.j2 / a.opt.j2, 1e3 * j_tol),
                ("J classic", k.classic.j / a.classic.j, 1e-12),
            ] {
                assert!(
                    (ratio / factor - 1.0).abs() <= tol,
                    "{v} m/s class {class:?}: {what} ratio {ratio} vs {factor} (tolerance {tol})"
                );
            }
        }
    }
}

/// Frequency domain: J = sqrt(∫ |H|² S), S ∝ 4^k, so J ∝ 2^k at every design.
#[test]
fn linear_frequency_domain_optimum_is_the_same_for_every_class_and_j_doubles() {
    let cfg = linear_abc("10:40:10", Method::Freq);
    let runs = run(&cfg);
    assert_eq!(runs.len(), 1);
    assert_scales_with_amplitude(&cfg, &runs[0], 1e-9);
}

/// Time domain on the same phases: the class-k road is 2^k times the class-A road sample by
/// sample, and the linear response is linear in it; a power of two scales exactly in floating
/// point, so J of every design is exactly 2^k times its class-A value. A flat time-domain optimum
/// on few roads leaves k_s* to the search's path, so each class's slots are compared with a
/// class-A study whose GA seeds are that class's (seed + slot index): k_s* bit for bit the same,
/// J*, J1*, J2* and J classic exactly 2^k times.
#[test]
fn linear_time_domain_on_the_same_phases_scales_with_the_class() {
    let mut cfg = linear_abc("10,25", Method::Time);
    cfg.road.realisations = 3;
    cfg.road.length = 40.0;
    cfg.search.ga.population = 10;
    cfg.search.ga.generations = 6;
    cfg.search.bootstrap = 0;
    let abc = &run(&cfg)[0];
    let speeds = cfg.speeds.values.len() as u64;
    for (k, class) in [RoadClass::A, RoadClass::B, RoadClass::C]
        .into_iter()
        .enumerate()
    {
        let mut a = cfg.clone();
        a.study.classes.clear();
        a.search.seed = cfg.search.seed + k as u64 * speeds;
        let factor = 2f64.powi(k as i32);
        for base in &run(&a)[0].speeds {
            let s = slot(abc, class, base.speed);
            assert_eq!(s.optimum, base.optimum, "{class:?} at {} m/s", base.speed);
            for (what, got, want) in [
                ("J*", s.opt.j, base.opt.j),
                ("J1*", s.opt.j1, base.opt.j1),
                ("J2*", s.opt.j2, base.opt.j2),
                ("J classic", s.classic.j, base.classic.j),
            ] {
                assert!(want.is_finite() && want > 0.0, "{what} {want}");
                assert_eq!(
                    got,
                    factor * want,
                    "{class:?} at {} m/s: {what}",
                    base.speed
                );
            }
        }
    }
}

/// A short MR study at two speeds on few roads.
fn short_mr(classes: Vec<RoadClass>) -> Config {
    let mut cfg = Config {
        speeds: Speeds::parse("10,25").unwrap(),
        ..Config::default()
    };
    cfg.study.models = Models::Mr;
    cfg.road.realisations = 2;
    cfg.road.length = 20.0;
    cfg.road.class = classes[0];
    cfg.search.ga.population = 6;
    cfg.search.ga.generations = 3;
    cfg.search.bootstrap = 0;
    cfg.study.classes = classes;
    cfg
}

/// The class-B slots of an A,B study are a class-B-only study's, bit for bit: the GA of slot i
/// is seeded seed + i, so with the B-only study's seed moved by the A slots ahead (2 speeds)
/// the seeds are equal by construction; its roads are built at class B, exactly twice the
/// class-A roads the mixed study scales (S(Ω0) is 4^k × 16e-6, so the amplitudes differ by an
/// exact power of two). The bootstrap is off (its stream also depends on the seed).
#[test]
fn mr_class_b_slot_is_the_class_b_study_whatever_runs_beside_it() {
    let mixed = short_mr(vec![RoadClass::A, RoadClass::B]);
    let mut alone = short_mr(vec![RoadClass::B]);
    alone.study.classes.clear();
    alone.search.seed = mixed.search.seed + 2;
    let (mixed, alone) = (&run(&mixed)[0], &run(&alone)[0]);
    assert_eq!(mixed.speeds.len(), 4);
    for b in &alone.speeds {
        assert_eq!(b.class, None, "a one-class study has no class column");
        let in_mixed = slot(mixed, RoadClass::B, b.speed);
        let json = |s: &SpeedOptimum| {
            serde_json::to_value(SpeedOptimum {
                class: None,
                ..s.clone()
            })
            .unwrap()
        };
        assert!(b.opt.j.is_finite());
        assert_eq!(json(in_mixed), json(b), "{} m/s", b.speed);
    }
}

/// Where a class list means nothing, the study refuses it, naming why.
#[test]
fn class_lists_are_refused_where_they_mean_nothing() {
    let base = short_mr(vec![RoadClass::A, RoadClass::B]);
    let custom = Config {
        road: suspgpu::config::RoadConfig {
            custom: Some(base.road.spectrum()),
            ..base.road.clone()
        },
        ..base.clone()
    };
    let mut twice = base.clone();
    twice.study.classes.push(RoadClass::A);
    let mut target = base.clone();
    target.study.target_ci = Some(10.0);
    target.search.bootstrap = 200;
    let mut not_first = base.clone();
    not_first.road.class = RoadClass::C;
    for (cfg, why) in [
        (custom, "custom PSD"),
        (twice, "twice"),
        (target, "--target-ci"),
        (not_first, "first class"),
    ] {
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains(why), "{e}");
    }
    assert!(
        base.one_class().is_err(),
        "eval, drive and road take one class"
    );
}
