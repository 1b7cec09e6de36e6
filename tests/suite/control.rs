//! The field-dependent (Spencer) MR damper and its control laws (MODEL.md §12): a settled
//! passive coil is the fixed damper bit for bit, the coil lag against its closed form, each
//! law's command against a hand evaluation, skyhook stays dissipative over a cycle, and bad
//! values are rejected with errors that name them.

use crate::common::{assert_none_failed, items, prepare, roads, scenario, spaced};
use suspgpu::batch::Item;
use suspgpu::config::{Config, Genome};
use suspgpu::eval::{cpu::CpuEvaluator, Evaluator};
use suspgpu::model::spencer::ControlLaw;
use suspgpu::model::{Design, Model, QuarterCar, RoadClass, Spencer};
use suspgpu::sim::kernel::{
    command, sampled, Lane, MrExactW, MrRk4, Shared, SpencerDamper, State, Stepper,
};
use suspgpu::sim::{Integrator, Precision};

/// Spencer's damper under the passive law at voltage v, with the coil settled at v from the
/// start, gives the same metrics, bit for bit, as the fixed Bouc-Wen damper with α(v), c0(v),
/// c1(v). The voltages keep α(v), c0(v), c1(v) and their sums exact in f32 (the defaults are
/// whole N/m, and 0, 1, 2.25 V have short mantissas), so that the fixed damper's quotients,
/// formed in f64 and rounded once to f32, are the f32 quotients the Spencer kernel forms.
#[test]
fn passive_at_a_settled_coil_is_the_fixed_damper_bit_for_bit() {
    let spencer = Spencer::default();
    let ks = spaced(5, 4_000.0, 60_000.0);
    for (integrator, dt) in [(Integrator::ExactW, 1e-3), (Integrator::Rk4, 2.5e-5)] {
        for volts in [0.0, 1.0, 2.25] {
            let with_law = |damper| {
                let mut sc = scenario(
                    Model::Mr,
                    roads(RoadClass::C, 2, 3),
                    &[10.0, 30.0],
                    integrator,
                    dt,
                );
                sc.damper = damper;
                sc.length = 20.0;
                prepare(sc)
            };
            let controlled = with_law(spencer.damper(ControlLaw::Passive));
            let fixed = with_law(spencer.at_field(volts));
            let its: Vec<Item> = items(&ks, 2)
                .into_iter()
                .map(|it| Item {
                    design: Design {
                        voltage: volts,
                        ..it.design
                    },
                    ..it
                })
                .collect();
            for precision in [Precision::F32, Precision::F64] {
                let what = format!("{} {precision:?} at {volts} V", integrator.name());
                let mut cpu = CpuEvaluator::new(precision);
                let a = cpu.evaluate(&controlled, &its).unwrap();
                let b = cpu.evaluate(&fixed, &its).unwrap();
                assert_none_failed(&what, &a);
                assert!(a.iter().all(|m| m.j1 > 0.0 && m.j2 > 0.0), "{what}");
                assert_eq!(a, b, "{what}");
            }
        }
    }
}

/// The coil alone (the car at rest, so nothing else moves): after a step of the command from
/// 0 to v, u_c(t) = v (1 - e^{-η t}), the closed form of u̇_c = -η (u_c - v).
#[test]
fn coil_lag_follows_its_closed_form_after_a_voltage_step() {
    let spencer = Spencer::default();
    let damper = spencer.damper(ControlLaw::Passive);
    let sh = Shared::<f64>::new(&QuarterCar::default(), &damper);
    let volts = 2.0;
    let design = Design {
        voltage: volts,
        ..Design::default()
    };
    let ln = Lane::<f64>::new(Model::Mr, &damper, &design);
    let stepper = MrExactW::<false, _> {
        damper: SpencerDamper {
            law: ControlLaw::Passive,
        },
    };
    let h = 1e-4;
    // The controller's first sample commands v; the coil starts at 0.
    let mut s = stepper.hold(&sh, &ln, State::<f64>::default());
    let mut worst = 0.0f64;
    for n in 1..=500 {
        s = stepper.step_quarter_car(&sh, &ln, &s, [0.0; 3], h).0;
        let t = n as f64 * h;
        let exact = volts * (1.0 - (-spencer.eta * t).exp());
        worst = worst.max((s.coil - exact).abs() / volts);
        assert!(
            s.zs == 0.0 && s.w == 0.0 && s.y == 0.0,
            "the car moved: {s:?}"
        );
    }
    // RK4 error per step (η h)^5 / 120 = 2e-11: 500 steps stay below 1e-8.
    assert!(
        worst < 1e-8 && worst.is_finite(),
        "coil off by {worst:e} of v"
    );
}

/// The zero-order hold, driven by hand on a car excited by a sinusoidal road, under skyhook
/// on-off and continuous hybrid, with both steppers in f64 at T_c = 10 dt: the command changes
/// only at the sample steps, where it is the law at the step's start state, and between two
/// samples the coil follows the closed form of the held step, u_c(t) = v + (u_c0 − v) e^{−η t},
/// to RK4 accuracy ((η dt)^5 / 120 = 2e-11 of the jump per step).
#[test]
fn the_controller_holds_its_command_between_samples() {
    let spencer = Spencer::default();
    let car = QuarterCar::default();
    let h = 1e-4;
    let design = Design {
        control_gain: 60.0,
        blend: 0.5,
        ..Design::default()
    };
    let road = |j: usize| 0.02 * (2.0 * std::f64::consts::PI * 3.0 * j as f64 * h / 2.0).sin();
    macro_rules! check {
        ($variant:expr, $stepper:expr) => {{
            let damper = spencer.damper($variant);
            let period = damper.semiactive.unwrap().period_steps(h).unwrap();
            assert_eq!(period, 10);
            let sh = Shared::<f64>::new(&car, &damper);
            let ln = Lane::<f64>::new(Model::Mr, &damper, &design);
            let stepper = $stepper;
            let mut s = stepper.settle(&sh, &ln, State::<f64>::default());
            assert_eq!((s.coil, s.command), (0.0, 0.0), "at rest the law commands 0 V");
            let (mut t0, mut coil0) = (0.0, s.coil);
            let (mut worst, mut changes) = (0.0f64, 0);
            for n in 0..20_000u64 {
                let before = s.command;
                s = sampled(stepper, &sh, &ln, s, n, period);
                let t = n as f64 * h;
                if n % period == 0 {
                    assert_eq!(s.command, command($variant, &sh, &ln, &s), "step {n}");
                    changes += usize::from(s.command != before);
                    (t0, coil0) = (t, s.coil);
                } else {
                    assert_eq!(s.command, before, "the command moved between samples at step {n}");
                }
                let held = s.command + (coil0 - s.command) * (-spencer.eta * (t - t0)).exp();
                worst = worst.max((s.coil - held).abs() / spencer.v_max);
                let j = 2 * n as usize;
                s = stepper
                    .step_quarter_car(&sh, &ln, &s, [road(j), road(j + 1), road(j + 2)], h)
                    .0;
            }
            let what = stringify!($variant $stepper);
            assert!(changes > 20, "{what}: the command changed only {changes} times");
            assert!(worst < 1e-9 && worst.is_finite(), "{what}: coil off by {worst:e} of v_max");
        }};
    }
    for law in [ControlLaw::Skyhook, ControlLaw::Hybrid] {
        let damper = SpencerDamper { law };
        check!(law, MrExactW::<false, _> { damper });
        check!(law, MrRk4 { damper });
    }
}

/// The command of each law at states spread over every sign of ż_s, ż_u and ẋ, against the law
/// written out with `if`s.
#[test]
fn each_law_commands_what_its_definition_says() {
    let spencer = Spencer::default();
    let vmax = spencer.v_max;
    let design = Design {
        voltage: 1.3,
        control_gain: 40.0,
        blend: 0.3,
        ..Design::default()
    };
    let clip = move |v: f64| v.clamp(0.0, vmax);
    type Hand = Box<dyn Fn(f64, f64) -> f64>;
    let cases: Vec<(ControlLaw, Hand)> = vec![
        (ControlLaw::Passive, Box::new(move |_, _| 1.3)),
        (
            ControlLaw::Skyhook,
            Box::new(move |vs, vu| if vs * (vs - vu) > 0.0 { vmax } else { 0.0 }),
        ),
        (
            ControlLaw::SkyhookContinuous,
            Box::new(move |vs, vu| {
                if vs * (vs - vu) > 0.0 {
                    clip(40.0 * vs.abs())
                } else {
                    0.0
                }
            }),
        ),
        (
            ControlLaw::Groundhook,
            Box::new(move |vs, vu| if -vu * (vs - vu) > 0.0 { vmax } else { 0.0 }),
        ),
        (
            ControlLaw::Hybrid,
            Box::new(move |vs, vu| {
                let d = 0.3 * vs - 0.7 * vu;
                if d * (vs - vu) > 0.0 {
                    clip(40.0 * d.abs())
                } else {
                    0.0
                }
            }),
        ),
    ];
    let velocities = [-0.4, -0.1, -0.01, 0.0, 0.02, 0.05, 0.3];
    for (law, hand) in &cases {
        let damper = spencer.damper(*law);
        let sh = Shared::<f64>::new(&QuarterCar::default(), &damper);
        let ln = Lane::<f64>::new(Model::Mr, &damper, &design);
        for &vs in &velocities {
            for &vu in &velocities {
                let s = State {
                    vs,
                    vu,
                    ..State::default()
                };
                let got = command(*law, &sh, &ln, &s);
                let want = hand(vs, vu);
                assert!(
                    (got - want).abs() <= 1e-12 * vmax,
                    "{law:?} at ż_s {vs}, ż_u {vu}: {got} V, by hand {want} V"
                );
            }
        }
    }
}

/// Skyhook on-off is semi-active: it only chooses the field, so the damper can only take
/// energy. Over the last cycles of a steady sinusoidal road the net work ∮ F dx done on the
/// damper is positive (the springs k1 and k0 return what they store), as it is for the
/// passive damper at 0 V and at v_max, the two fields the law switches between.
#[test]
fn skyhook_damper_is_dissipative_over_a_cycle() {
    let spencer = Spencer::default();
    let car = QuarterCar::default();
    let h = 1e-4;
    let work = |law: ControlLaw, volts: f64, freq: f64| -> f64 {
        let damper = spencer.damper(law);
        let sh = Shared::<f64>::new(&car, &damper);
        let design = Design {
            voltage: volts,
            ..Design::default()
        };
        let ln = Lane::<f64>::new(Model::Mr, &damper, &design);
        let period = (1.0 / (freq * h)).round() as usize;
        let road = |n: usize| 0.01 * (2.0 * std::f64::consts::PI * freq * n as f64 * h / 2.0).sin();
        let mut s = State::<f64>::default();
        let mut w = 0.0;
        let (settle, measured) = (20 * period, 5 * period);
        let stepper = MrExactW::<false, _> {
            damper: SpencerDamper { law },
        };
        let control_period = damper.semiactive.unwrap().period_steps(h).unwrap();
        s = stepper.settle(&sh, &ln, s);
        for n in 0..settle + measured {
            s = sampled(stepper, &sh, &ln, s, n as u64, control_period);
            let (next, r) = stepper.step_quarter_car(
                &sh,
                &ln,
                &s,
                [road(2 * n), road(2 * n + 1), road(2 * n + 2)],
                h,
            );
            if n >= settle {
                // F = -(m_s z̈_s) - k_s x; trapezoid in time of F ẋ.
                let x = s.zs - s.zu;
                let force = -r.sprung_force - design.ks * x;
                w += force * (s.vs - s.vu) * h;
            }
            s = next;
        }
        assert!(w.is_finite(), "{law:?}: work {w}");
        w / measured as f64 * period as f64
    };
    for freq in [1.0, 4.0, 10.0] {
        let sky = work(ControlLaw::Skyhook, 0.0, freq);
        let off = work(ControlLaw::Passive, 0.0, freq);
        let on = work(ControlLaw::Passive, spencer.v_max, freq);
        eprintln!(
            "{freq} Hz: work per cycle skyhook {sky:.4e} J, 0 V {off:.4e} J, v_max {on:.4e} J"
        );
        assert!(
            sky > 0.0 && off > 0.0 && on > 0.0,
            "{freq} Hz: {sky} {off} {on}"
        );
    }
}

/// Bad `[spencer]` values, gene bounds and genomes are rejected, naming the value and the range.
#[test]
fn bad_values_are_rejected_with_clear_errors() {
    let with = |f: &dyn Fn(&mut Config)| {
        let mut c = Config {
            control: vec![ControlLaw::Skyhook],
            ..Config::default()
        };
        c.study.models = suspgpu::config::Models::Mr;
        f(&mut c);
        c.validate().map_err(|e| e.to_string())
    };
    assert!(with(&|_| {}).is_ok());
    for (name, f, needle) in [
        (
            "eta",
            (|c: &mut Config| c.spencer.eta = -1.0) as fn(&mut Config),
            "spencer eta",
        ),
        ("v_max", |c| c.spencer.v_max = 0.0, "spencer v_max"),
        ("n", |c| c.spencer.n = 3.0, "spencer n"),
        ("c0_a", |c| c.spencer.c0_a = f64::NAN, "spencer c0_a"),
        ("alpha_b", |c| c.spencer.alpha_b = -5.0, "spencer alpha_b"),
        (
            "period NaN",
            |c| c.spencer.control_period = f64::NAN,
            "control period = NaN",
        ),
        (
            "period 0",
            |c| c.spencer.control_period = 0.0,
            "control period = 0",
        ),
        (
            "period negative",
            |c| c.spencer.control_period = -1e-3,
            "control period = -0.001",
        ),
        (
            "period 1e308",
            |c| c.spencer.control_period = 1e308,
            "control period = 1e308 s: must be at most 1 s",
        ),
        (
            "period not a multiple of the step",
            |c| c.integration.dt = Some(3e-4),
            "control period = 1e-3 s: must be a whole number of steps of 3e-4 s",
        ),
        (
            "period below the step",
            |c| {
                c.spencer.control_period = 5e-4;
                c.integration.dt = Some(1e-3);
            },
            "control period = 5e-4 s: must be a whole number of steps of 1e-3 s",
        ),
        (
            "voltage above v_max",
            |c| {
                c.control = vec![ControlLaw::Passive];
                c.search.genome = Genome::StiffnessControl;
                c.search.voltage_bounds = [0.0, 3.0];
            },
            "v_max",
        ),
        (
            "blend bounds",
            |c| {
                c.control = vec![ControlLaw::Hybrid];
                c.search.genome = Genome::StiffnessControl;
                c.search.blend_bounds = [0.0, 1.5];
            },
            "blend bounds",
        ),
        (
            "genome without a law",
            |c| {
                c.control = Vec::new();
                c.search.genome = Genome::StiffnessControl;
            },
            "--control",
        ),
    ] {
        let err = with(&f).expect_err(name);
        assert!(err.contains(needle), "{name}: {err}");
    }
    for (name, f) in [
        (
            "period of 3 steps",
            (|c: &mut Config| c.spencer.control_period = 3e-3) as fn(&mut Config),
        ),
        ("RK4's default step", |c| {
            c.integration.integrator = Integrator::Rk4
        }),
        ("a step of 1e-4 s", |c| c.integration.dt = Some(1e-4)),
    ] {
        assert!(with(&f).is_ok(), "{name}: {:?}", with(&f));
    }
    let d = Design {
        blend: 1.5,
        ..Design::default()
    };
    assert!(d.validate().unwrap_err().to_string().contains("blend"));
}

/// `--genome stiffness-control` adds each law's gains to k_s.
#[test]
fn stiffness_control_genome_holds_the_laws_gains() {
    for law in ControlLaw::ALL {
        let c = Config {
            control: vec![law],
            search: suspgpu::config::SearchConfig {
                genome: Genome::StiffnessControl,
                ..Default::default()
            },
            ..Config::default()
        };
        let genes = c.genes(Model::Mr).unwrap();
        let names: Vec<_> = genes.iter().map(|g| g.parameter).collect();
        let mut want = vec![suspgpu::model::Parameter::Stiffness];
        want.extend_from_slice(law.gains());
        assert_eq!(names, want, "{law:?}");
    }
}

/// `suspgpu run --control hybrid --genome stiffness-control` optimises k_s, G and σ, and writes
/// them into schedule.csv and results.csv under their `Parameter` columns, within their bounds.
#[test]
fn a_controlled_study_writes_its_gains() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args([
            "run",
            "--model",
            "mr",
            "--control",
            "hybrid",
            "--genome",
            "stiffness-control",
            "--speeds",
            "20",
            "--roads",
            "2",
            "--length",
            "20",
            "--population",
            "8",
            "--generations",
            "2",
            "--backend",
            "cpu",
            "--bootstrap",
            "0",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let read = |name: &str| {
        let mut r = csv::Reader::from_path(out.join(name)).unwrap();
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let rows: Vec<Vec<String>> = r
            .records()
            .map(|x| x.unwrap().iter().map(String::from).collect())
            .collect();
        (header, rows)
    };
    for file in ["schedule.csv", "results.csv"] {
        let (header, rows) = read(file);
        assert_eq!(rows.len(), 1, "{file}");
        let value = |col: &str| -> f64 {
            let i = header
                .iter()
                .position(|h| h == col)
                .unwrap_or_else(|| panic!("{file}: no {col}"));
            rows[0][i].parse().unwrap()
        };
        let (g, s) = (value("control_gain_v_s_per_m"), value("blend"));
        assert!(
            (0.0..=500.0).contains(&g) && (0.0..=1.0).contains(&s),
            "{file}: G {g}, σ {s}"
        );
        assert!(value("ks_n_per_m") >= 4_000.0, "{file}");
    }
}

/// Each law monomorphised on every vector unit this CPU has agrees with the portable lanes
/// (fused against separate roundings: f32 1e-6 and f64 1e-12 as tests/vector_units.rs holds the
/// fixed damper), on blocks that mix designs of different gains.
#[test]
fn every_law_agrees_across_vector_units() {
    use suspgpu::eval::cpu::VectorUnits;
    let its: Vec<Item> = items(&spaced(20, 4_000.0, 60_000.0), 2)
        .into_iter()
        .enumerate()
        .map(|(i, it)| Item {
            design: Design {
                voltage: 0.1 * (i % 20) as f64,
                control_gain: 5.0 * (i % 7) as f64,
                blend: 0.05 * (i % 20) as f64,
                ..it.design
            },
            ..it
        })
        .collect();
    for law in ControlLaw::ALL {
        let mut sc = scenario(
            Model::Mr,
            roads(RoadClass::B, 2, 8),
            &[15.0, 35.0],
            Integrator::ExactW,
            1e-3,
        );
        sc.damper = Spencer::default().damper(law);
        sc.length = 40.0;
        let p = prepare(sc);
        for (precision, tol) in [(Precision::F32, 1e-6), (Precision::F64, 1e-12)] {
            let run = |units| {
                CpuEvaluator::with_units(precision, units)
                    .unwrap()
                    .evaluate(&p, &its)
                    .unwrap()
            };
            let reference = run(VectorUnits::Portable);
            assert_none_failed(&format!("{law:?} portable"), &reference);
            for units in VectorUnits::ALL.into_iter().filter(|u| u.available()) {
                let got = run(units);
                let e = crate::common::max_rel(&got, &reference, crate::common::j1)
                    .max(crate::common::max_rel(&got, &reference, crate::common::j2));
                assert!(e < tol, "{law:?} {precision:?} {units:?}: {e:e}");
            }
        }
    }
}

/// `--control-period` reaches the controller: a period that is not a whole number of steps is
/// refused up front, naming both.
#[test]
fn the_control_period_flag_is_checked_against_the_step() {
    let dir = crate::common::cli::Scratch::new("control-period");
    let out = dir.path("out");
    crate::common::cli::usage_error(
        &[
            "run",
            "--model",
            "mr",
            "--control",
            "skyhook",
            "--control-period",
            "0.0011",
            "--speeds",
            "20",
            "--out",
            out.to_str().unwrap(),
        ],
        &["control period", "1.1e-3 s", "steps of 2.5e-4 s"],
    );
    assert!(!out.exists(), "the refused run made its output folder");
}

/// A step at which RK4 on the coil lag would diverge is refused before anything runs (the
/// controller sampling every step), and no output folder is made.
#[test]
fn a_step_too_long_for_the_coil_lag_is_refused_up_front() {
    let dir = crate::common::cli::Scratch::new("coil-dt");
    let out = dir.path("out");
    let out_arg = out.to_str().unwrap();
    crate::common::cli::usage_error(
        &[
            "run",
            "--model",
            "mr",
            "--control",
            "skyhook",
            "--dt",
            "0.03",
            "--control-period",
            "0.03",
            "--speeds",
            "20",
            "--out",
            out_arg,
        ],
        &["dt", "0.03", "coil lag"],
    );
    assert!(!out.exists(), "the refused run made its output folder");
}

/// The step study of examples/step_study.rs in short (class B, 100 m at 10 and 40 m/s, 3 k_s,
/// 2 roads, the study's gains), in f64, against a converged reference: RK4 with the step halved
/// from 1e-5 s, the control period fixed at 1e-3 s, until J1 and J2 move by less than 1e-5.
/// With the zero-order hold every law's scheme keeps its order inside a control period; what
/// is left at the default exact-w step comes from samples where the state error flips the
/// command of a law that switches (MODEL.md §12). So every law within 1e-4 in J
/// (0.15 J1 + 0.85 J2) at its default exact-w step (`Integrator::default_dt`: 1e-3 s for
/// passive, 2.5e-4 s for the feedback laws).
#[test]
fn every_law_keeps_the_step_study_accuracy() {
    let designs: Vec<Item> = items(&[4_000.0, 16_000.0, 60_000.0], 2)
        .into_iter()
        .map(|it| Item {
            design: Design {
                voltage: 0.75,
                control_gain: 50.0,
                blend: 0.5,
                ..it.design
            },
            ..it
        })
        .collect();
    let road_set = roads(RoadClass::B, 2, 7);
    let j = |m: &suspgpu::model::Metrics| suspgpu::model::Weights::default().of(m);
    for law in ControlLaw::ALL {
        let run = |integrator, dt: f64| {
            let mut sc = scenario(Model::Mr, road_set.clone(), &[10.0, 40.0], integrator, dt);
            sc.damper = Spencer::default().damper(law);
            let got = CpuEvaluator::new(Precision::F64)
                .evaluate(&prepare(sc), &designs)
                .unwrap();
            assert_none_failed(&format!("{law:?} {} {dt:e}", integrator.name()), &got);
            got
        };
        let mut dt = 1e-5;
        let mut reference = run(Integrator::Rk4, dt);
        loop {
            dt /= 2.0;
            let finer = run(Integrator::Rk4, dt);
            let change = crate::common::max_rel(&reference, &finer, crate::common::j1).max(
                crate::common::max_rel(&reference, &finer, crate::common::j2),
            );
            reference = finer;
            assert!(
                dt > 1e-6,
                "{law:?}: the reference does not converge ({change:e})"
            );
            if change < 1e-5 {
                break;
            }
        }
        let error = |dt| crate::common::max_rel(&run(Integrator::ExactW, dt), &reference, j);
        let dt = Integrator::ExactW.default_dt(Some(law));
        let default = error(dt);
        eprintln!("{law:?}: J off by {default:.2e} at its default step {dt:e} s");
        assert!(default <= 1e-4, "{law:?} at {dt:e} s: {default:e}");
    }
}
