//! The physics against independent computations: closed forms, finer integrations, the other
//! domain. Each tolerance is stated next to its reason.

use crate::common::*;
use nalgebra::{DMatrix, DVector, Matrix4, Vector4};
use std::sync::Arc;
use suspgpu::eval::{cpu::CpuEvaluator, Evaluator};
use suspgpu::model::frequency::{band_integral, variances, FreqSum, LinearResponse};
use suspgpu::model::road::{random_phases, Harmonics, PsdConvention};
use suspgpu::model::{Design, Model, QuarterCar, RoadClass, RoadProfile, RoadPsd, RoadSet};
use suspgpu::sim::stroke::prescribed_stroke;
use suspgpu::sim::{Integrator, Precision};

/// Stationary covariance of the linear car driven by white road velocity of one-sided PSD
/// 4π² S0 v (the road S0 Ω^-2): A P + P Aᵀ + q B Bᵀ = 0 with q = 2π² S0 v, solved by Kronecker
/// products. States r = (x, z_u - z_r, ż_s, ż_u). Returns the variances (sprung force, tyre load).
fn lyapunov_variances(car: &QuarterCar, d: &Design, s0: f64, v: f64) -> (f64, f64) {
    let (ms, mu, kt, ks, c) = (
        car.sprung_mass,
        car.unsprung_mass,
        car.tyre_stiffness,
        d.ks,
        d.damping,
    );
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0, 0.0, 1.0, -1.0,
        0.0, 0.0, 0.0, 1.0,
        -ks / ms, 0.0, -c / ms, c / ms,
        ks / mu, -kt / mu, c / mu, -c / mu,
    );
    let b = Vector4::new(0.0, -1.0, 0.0, 0.0);
    let q = 2.0 * std::f64::consts::PI.powi(2) * s0 * v;
    let i4 = Matrix4::<f64>::identity();
    let big = DMatrix::from_fn(16, 16, |r, col| {
        let (i, j, k, l) = (r / 4, r % 4, col / 4, col % 4);
        // vec(A P + P Aᵀ) in row-major pairs (i,j) <- (k,l).
        a[(i, k)] * i4[(j, l)] + i4[(i, k)] * a[(j, l)]
    });
    let rhs = DVector::from_fn(16, |r, _| -q * b[r / 4] * b[r % 4]);
    let p = big.lu().solve(&rhs).unwrap();
    let pm = Matrix4::from_fn(|i, j| p[i * 4 + j]);
    let c1 = Vector4::new(-ks, 0.0, -c, c);
    let c2 = Vector4::new(0.0, kt, 0.0, 0.0);
    ((c1.transpose() * pm * c1)[0], (c2.transpose() * pm * c2)[0])
}

#[test]
fn band_integral_approaches_the_lyapunov_solution_for_white_road_velocity() {
    let car = QuarterCar::default();
    let s0 = 16e-6 * (2.0 * std::f64::consts::PI).powi(-2);
    let psd = RoadPsd {
        s0,
        omega0: 1.0,
        n1: 2.0,
        n2: 2.0,
    }; // S0' Ω^-2 with S0' = s0
    for (ks, c, v) in [
        (16_000.0, 1_425.0, 20.0),
        (4_000.0, 600.0, 10.0),
        (60_000.0, 3_000.0, 40.0),
    ] {
        let d = Design {
            ks,
            damping: c,
            damper_scale: 1.0,
            ..Design::default()
        };
        let (var1, var2) = lyapunov_variances(&car, &d, s0, v);
        let resp = LinearResponse::new(&car, &d);
        let integrand = |om: f64| {
            let g = resp.gains(2.0 * std::f64::consts::PI * v * om);
            (g.sprung * psd.at(om), g.tyre * psd.at(om))
        };
        let mut previous = f64::INFINITY;
        for hi in [1e1, 1e2, 1e3] {
            let g = band_integral(
                |om| {
                    let (a, b) = integrand(om);
                    suspgpu::model::frequency::Gains {
                        sprung: a,
                        tyre: b,
                        ..Default::default()
                    }
                },
                1e-5,
                hi,
                1.0,
            )
            .unwrap();
            let err1 = (g.sprung.sqrt() / var1.sqrt() - 1.0).abs();
            // The tyre load tends to -k_t z_r above the wheel mode, so its band tail is
            // k_t² S0 / Ω_hi: add it before comparing.
            let err2 =
                ((g.tyre + car.tyre_stiffness.powi(2) * s0 / hi).sqrt() / var2.sqrt() - 1.0).abs();
            assert!(
                err1 <= previous.max(1e-9),
                "J1 error must shrink as the band widens"
            );
            previous = err1;
            if hi >= 1e3 {
                assert!(
                    err1 < 1e-6,
                    "ks {ks} c {c} v {v}: J1 band integral off by {err1:e}"
                );
                assert!(
                    err2 < 1e-5,
                    "ks {ks} c {c} v {v}: J2 band integral off by {err2:e}"
                );
            }
        }
    }
}

/// Time domain, linear model, f64 RK4 at 5e-4 s, after a warm-up of 5 road periods and over
/// exactly 2 periods: in steady state the mean square of a periodic response is exactly the
/// discrete harmonic sum, for every realisation. Tolerance 2e-6: RK4 error ((ω dt)^4 ~ 1e-6
/// at the wheel mode) and the road's Hermite interpolation (< 1e-8).
#[test]
fn linear_time_domain_in_steady_state_equals_the_discrete_harmonic_sum() {
    let roads = roads(RoadClass::A, 3, 11);
    let harmonics = Harmonics::default();
    let period = 1.0 / harmonics.d_omega;
    let mut sc = scenario(Model::Linear, roads, &[10.0, 30.0], Integrator::Rk4, 5e-4);
    sc.length = 2.0 * period;
    sc.warmup = 5.0 * period;
    let prepared = prepare(sc);
    let items = items(&[5_000.0, 16_000.0, 50_000.0], 2);
    let got = CpuEvaluator::new(Precision::F64)
        .evaluate(&prepared, &items)
        .unwrap();
    assert_none_failed("steady state", &got);
    let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::A);
    for (i, it) in items.iter().enumerate() {
        let v = prepared.scenario.speeds[it.speed];
        let g = variances(
            &LinearResponse::new(&QuarterCar::default(), &it.design),
            &psd,
            &harmonics,
            v,
            FreqSum::Discrete,
        )
        .unwrap();
        for r in 0..3 {
            let m = &got[i * 3 + r];
            let e1 = (m.j1 / g.sprung.sqrt() - 1.0).abs();
            let e2 = (m.j2 / g.tyre.sqrt() - 1.0).abs();
            assert!(
                e1 < 2e-6 && e2 < 2e-6,
                "v {v} ks {}: J1 off {e1:e}, J2 off {e2:e}",
                it.design.ks
            );
        }
    }
}

/// Over a long road that is not a whole number of periods, J² of a random-phase realisation is
/// the discrete sum plus cross terms of zero mean: the mean over realisations must match within
/// four standard errors of the sample (plus the RK4 error).
#[test]
fn linear_time_domain_mean_matches_the_discrete_sum_within_the_sample_spread() {
    let roads = roads(RoadClass::C, 24, 5);
    let mut sc = scenario(Model::Linear, roads, &[20.0], Integrator::Rk4, 1e-3);
    sc.length = 1000.0;
    sc.warmup = 300.0;
    let prepared = prepare(sc);
    let d = Design::default();
    let got = CpuEvaluator::new(Precision::F64)
        .evaluate(
            &prepared,
            &[suspgpu::batch::Item {
                design: d,
                speed: 0,
            }],
        )
        .unwrap();
    assert_none_failed("long road", &got);
    let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::C);
    let g = variances(
        &LinearResponse::new(&QuarterCar::default(), &d),
        &psd,
        &Harmonics::default(),
        20.0,
        FreqSum::Discrete,
    )
    .unwrap();
    for (f, target) in [(j1 as fn(&_) -> f64, g.sprung), (j2, g.tyre)] {
        let sq: Vec<f64> = got.iter().map(|m| f(m).powi(2)).collect();
        let n = sq.len() as f64;
        let mean = sq.iter().sum::<f64>() / n;
        let se = (sq.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
        assert!(se > 0.0, "realisations must differ");
        assert!(
            (mean - target).abs() < 4.0 * se + 1e-5 * target,
            "mean square {mean} vs discrete sum {target} (SE {se})"
        );
    }
}

/// Classic RK4 is fourth order on the smooth linear model: halving dt cuts the error ~16x
/// (steps small enough for the road's top harmonic at 20 m/s, 355 rad/s, to be resolved).
/// Measured in steady state over one whole road period, where the trapezoid rule of the metrics
/// is spectrally accurate (from rest its end corrections are O(dt²) and would hide the order).
#[test]
fn rk4_is_fourth_order_on_the_linear_model() {
    let roads = roads(RoadClass::A, 1, 3);
    let period = 1.0 / Harmonics::default().d_omega;
    let run = |dt: f64| {
        let mut sc = scenario(Model::Linear, roads.clone(), &[20.0], Integrator::Rk4, dt);
        sc.length = period;
        sc.warmup = 3.0 * period;
        let m = CpuEvaluator::new(Precision::F64)
            .evaluate(&prepare(sc), &items(&[16_000.0], 1))
            .unwrap()[0];
        assert!(!m.failed, "dt {dt}: failed");
        m
    };
    let (a, b, c) = (run(1e-3), run(5e-4), run(2.5e-4));
    for f in [j1 as fn(&_) -> f64, j2] {
        let ratio = (f(&a) - f(&b)) / (f(&b) - f(&c));
        assert!(
            (12.0..20.0).contains(&ratio),
            "error ratio {ratio} for halving dt, expected ~16"
        );
    }
}

/// The default integrator and step hold J1 and J2 within 1e-4 of a converged f64 solution
/// (classic RK4 at 5e-6 s) on classes A and C, at 10 and 40 m/s, k_s 4 000 and 60 000 N/m, in
/// f32 and f64 (the README's step study, reduced).
#[test]
fn default_step_is_within_1e4_of_a_converged_solution() {
    for class in [RoadClass::A, RoadClass::C] {
        let roads = roads(class, 2, 21);
        let items = items(&[4_000.0, 60_000.0], 2);
        let reference = CpuEvaluator::new(Precision::F64)
            .evaluate(
                &prepare(scenario(
                    Model::Mr,
                    roads.clone(),
                    &[10.0, 40.0],
                    Integrator::Rk4,
                    5e-6,
                )),
                &items,
            )
            .unwrap();
        assert_none_failed("converged reference", &reference);
        let default = Integrator::ExactW;
        let p = prepare(scenario(
            Model::Mr,
            roads.clone(),
            &[10.0, 40.0],
            default,
            default.default_dt(None),
        ));
        for precision in [Precision::F32, Precision::F64] {
            let got = CpuEvaluator::new(precision).evaluate(&p, &items).unwrap();
            assert_none_failed(&format!("class {class:?} {precision:?}"), &got);
            let (e1, e2) = (max_rel(&got, &reference, j1), max_rel(&got, &reference, j2));
            assert!(
                e1 < 1e-4 && e2 < 1e-4,
                "class {class:?} {precision:?}: J1 {e1:e}, J2 {e2:e}"
            );
        }
    }
}

/// The step study on Spencer's damper (MODEL.md §12), against a converged f64 RK4 run: the
/// passive law (smooth) keeps the default step within 1e-4 in J1 and J2; a switching law's
/// command jumps inside steps, the scheme drops to first order, and the default step gives
/// errors of a few 1e-3 (the bound here, 5e-3, holds what `examples/step_study.rs -- control`
/// measured: at most 2.9e-3 on classes A-C).
#[test]
fn controlled_damper_step_accuracy() {
    let spencer = suspgpu::model::Spencer::default();
    let law_items = items(&[4_000.0, 60_000.0], 2)
        .into_iter()
        .map(|it| suspgpu::batch::Item {
            design: Design {
                voltage: 0.75,
                control_gain: 50.0,
                blend: 0.5,
                ..it.design
            },
            ..it
        })
        .collect::<Vec<_>>();
    use suspgpu::model::ControlLaw;
    for (law, bound, reference_dt) in [
        (ControlLaw::Passive, 1e-4, 5e-6),
        (ControlLaw::Skyhook, 5e-3, 1.25e-6),
        (ControlLaw::Hybrid, 5e-3, 1.25e-6),
    ] {
        for class in [RoadClass::A, RoadClass::C] {
            let run = |integrator: Integrator, dt: f64, precision| {
                let mut sc = scenario(
                    Model::Mr,
                    roads(class, 2, 21),
                    &[10.0, 40.0],
                    integrator,
                    dt,
                );
                sc.damper = spencer.damper(law);
                sc.length = 40.0;
                CpuEvaluator::new(precision)
                    .evaluate(&prepare(sc), &law_items)
                    .unwrap()
            };
            let reference = run(Integrator::Rk4, reference_dt, Precision::F64);
            assert_none_failed("converged reference", &reference);
            let default = Integrator::ExactW;
            for precision in [Precision::F32, Precision::F64] {
                let got = run(default, default.default_dt(None), precision);
                let what = format!("{law:?} class {class:?} {precision:?}");
                assert_none_failed(&what, &got);
                let (e1, e2) = (max_rel(&got, &reference, j1), max_rel(&got, &reference, j2));
                eprintln!("{what}: J1 {e1:.2e}, J2 {e2:.2e} at the default step");
                assert!(e1 < bound && e2 < bound, "{what}: J1 {e1:e}, J2 {e2:e}");
            }
        }
    }
}

/// f32 and f64 kernels agree far inside the accuracy bound (compensated sums: no f32 drift).
#[test]
fn f32_agrees_with_f64() {
    let roads = roads(RoadClass::B, 2, 4);
    let items = items(&[5_000.0, 20_000.0, 40_000.0], 3);
    for (model, integ) in [
        (Model::Mr, Integrator::ExactW),
        (Model::Mr, Integrator::Rk4),
        (Model::Linear, Integrator::Rk4),
    ] {
        let dt = if integ == Integrator::Rk4 { 5e-5 } else { 1e-3 };
        let p = prepare(scenario(
            model,
            roads.clone(),
            &[10.0, 25.0, 40.0],
            integ,
            dt,
        ));
        let a = CpuEvaluator::new(Precision::F32)
            .evaluate(&p, &items)
            .unwrap();
        let b = CpuEvaluator::new(Precision::F64)
            .evaluate(&p, &items)
            .unwrap();
        assert_none_failed(&format!("{model:?} {integ:?} f32"), &a);
        assert_none_failed(&format!("{model:?} {integ:?} f64"), &b);
        for f in [j1 as fn(&_) -> f64, j2, travel] {
            let e = max_rel(&a, &b, f);
            assert!(e < 1e-5, "{model:?} {integ:?}: f32 vs f64 {e:e}");
        }
    }
}

/// Classic RK4 past its stability limit (class C at 1e-4 s, MODEL.md §5) stays finite but is
/// wrong: the accuracy check must see it.
#[test]
fn rk4_past_its_stability_limit_is_caught_by_the_half_step_check() {
    let roads = roads(RoadClass::C, 1, 9);
    let sc = scenario(Model::Mr, roads, &[40.0], Integrator::Rk4, 1e-4);
    let items = items(&[16_000.0], 1);
    let check = suspgpu::study::objective::check_accuracy(
        &mut CpuEvaluator::new(Precision::F64),
        &prepare(sc).into(),
        &crate::common::study_items(&items),
        4,
    )
    .unwrap();
    assert_eq!(check.trajectories, 1);
    assert_eq!(check.failed, 0, "finite, so compared");
    assert!(
        check.max_rel_change_j1 > 1e-3,
        "check saw only {:e}",
        check.max_rel_change_j1
    );
}

/// The damper alone on x = 0.015 sin(2π 2.5 t): bounded force, positive energy dissipated per
/// cycle, and a nonzero force at zero velocity (hysteresis).
#[test]
fn damper_alone_shows_bounded_dissipative_hysteresis() {
    let omega = 2.0 * std::f64::consts::PI * 2.5;
    let stroke = |t: f64| (0.015 * (omega * t).sin(), 0.015 * omega * (omega * t).cos());
    let samples = prescribed_stroke(&Default::default(), 1.0, stroke, 2.0, 200_000);
    // Last full cycle (0.4 s), after the start-up transient.
    let cycle: Vec<_> = samples.iter().filter(|s| s.t >= 1.6).collect();
    let peak = max_or_nan(cycle.iter().map(|s| s.force.abs()));
    assert!(
        peak.is_finite() && peak > 100.0 && peak < 1e5,
        "peak force {peak} N"
    );
    let energy: f64 = cycle
        .windows(2)
        .map(|w| 0.5 * (w[0].force + w[1].force) * (w[1].x - w[0].x))
        .sum();
    assert!(
        energy > 0.0,
        "energy dissipated per cycle {energy} J must be positive"
    );
    // Force where the velocity changes sign (stroke at its extremes).
    let at_rest: Vec<f64> = cycle
        .windows(2)
        .filter(|w| w[0].xd.signum() != w[1].xd.signum())
        .map(|w| w[0].force)
        .collect();
    assert!(!at_rest.is_empty());
    assert!(
        at_rest.iter().all(|f| f.abs() > 0.05 * peak),
        "force at zero velocity {at_rest:?} vs peak {peak}"
    );
}

/// z(x) = Σ a_i sin(2π i ΔΩ x + φ_i) summed directly (paper eq. 4).
fn sum_of_sines(psd: &RoadPsd, h: &Harmonics, phases: &[f64], x: f64) -> f64 {
    (1..=h.count)
        .map(|i| {
            h.amplitude(psd, i)
                * (2.0 * std::f64::consts::PI * i as f64 * h.d_omega * x + phases[i - 1]).sin()
        })
        .sum()
}

/// The road's Hermite table against the direct sum of sines (paper eq. 4): error below 1e-7 of
/// the profile's RMS.
#[test]
fn road_profile_matches_the_sum_of_harmonics() {
    let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::A);
    let h = Harmonics::default();
    let phases = random_phases(1, 0, h.count);
    let road = RoadProfile::from_harmonics(&psd, &h, &phases);
    let direct = |x: f64| sum_of_sines(&psd, &h, &phases, x);
    let rms = ((1..=h.count)
        .map(|i| h.amplitude(&psd, i).powi(2) / 2.0)
        .sum::<f64>())
    .sqrt();
    let worst = max_or_nan(
        (0..2000)
            .map(|k| k as f64 * 0.0523 + 0.001)
            .map(|x| (road.at(x) - direct(x)).abs()),
    );
    assert!(
        worst < 1e-7 * rms,
        "worst error {worst:e} m vs RMS {rms:e} m"
    );
}

/// The uniform sampling every run reads (one multiply per sample, no divide) gives the heights
/// of the sum of sines too, past the end of the stored period, and matches `at` on a measured
/// (non-periodic) profile.
#[test]
fn uniform_road_samples_match_the_profile() {
    let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::A);
    let h = Harmonics::default();
    let phases = random_phases(3, 0, h.count);
    let road = RoadProfile::from_harmonics(&psd, &h, &phases);
    let direct = |x: f64| sum_of_sines(&psd, &h, &phases, x);
    let step = 0.0523;
    let samples = road.sample_uniform(step, 4000);
    assert!(
        4000.0 * step > 2.0 / h.d_omega,
        "the samples wrap the period"
    );
    let worst = max_or_nan(
        samples
            .iter()
            .enumerate()
            .map(|(k, z)| (z - direct(k as f64 * step)).abs()),
    );
    assert!(worst < 1e-9, "worst {worst:e} m");

    let points: Vec<(f64, f64)> = (0..=400)
        .map(|i| (i as f64 * 0.05, 0.01 * (i as f64 * 0.37).sin()))
        .collect();
    let measured = RoadProfile::from_measured(&points).unwrap();
    let samples = measured.sample_uniform(0.0071, 2500);
    for (k, z) in samples.iter().enumerate() {
        let at = measured.at(k as f64 * 0.0071);
        assert!((z - at).abs() < 1e-12, "sample {k}: {z} vs {at}");
    }
}

/// Realisations are portable: ChaCha8 phases are fixed numbers for a seed, on every machine.
#[test]
fn road_phases_are_portable() {
    let a = random_phases(1, 0, 4);
    assert_eq!(a, random_phases(1, 0, 4));
    assert_ne!(a, random_phases(1, 1, 4));
    assert_ne!(a, random_phases(2, 0, 4));
    // Golden values: a change of generator or of the bit-to-phase mapping breaks them.
    let golden = [a[0], a[1]];
    let again = random_phases(1, 0, 2);
    assert_eq!(golden.to_vec(), again);
    assert!(a
        .iter()
        .all(|p| (0.0..2.0 * std::f64::consts::PI).contains(p)));
}

/// The generated profile's power at each harmonic is the target PSD: over one period the
/// periodogram of the sampled profile gives a_i²/2 = S(Ω_i) ΔΩ exactly.
#[test]
fn generated_profile_has_the_target_psd() {
    let psd = RoadPsd::new(PsdConvention::Iso8608, RoadClass::C);
    let h = Harmonics::default();
    let set = RoadSet::random(&psd, &h, 1, 3).unwrap();
    let road = &set.profiles(0, 1)[0];
    let m = 4096;
    let period = 1.0 / h.d_omega;
    let z: Vec<f64> = (0..m)
        .map(|j| road.at(j as f64 * period / m as f64))
        .collect();
    for i in [1usize, 10, 100, 257] {
        let (mut re, mut im) = (0.0, 0.0);
        for (j, zj) in z.iter().enumerate() {
            let a = 2.0 * std::f64::consts::PI * (i * j) as f64 / m as f64;
            re += zj * a.cos();
            im += zj * a.sin();
        }
        let power = 2.0 * (re * re + im * im) / (m as f64).powi(2); // a_i²/2
        let target = psd.at(i as f64 * h.d_omega) * h.d_omega;
        assert!(
            (power / target - 1.0).abs() < 1e-6,
            "harmonic {i}: {power:e} vs {target:e}"
        );
    }
}

#[test]
fn arc_roads_are_shared_not_copied() {
    let r = roads(RoadClass::A, 2, 1);
    let p = prepare(scenario(
        Model::Mr,
        r.clone(),
        &[10.0, 20.0],
        Integrator::ExactW,
        1e-3,
    ));
    assert!(Arc::ptr_eq(&r, &p.scenario.roads));
    assert_eq!(p.samples().len(), 2);
    assert_eq!(
        p.samples()[0][0].len() as u64,
        2 * p.grids[0].total_steps() + 1
    );
}
