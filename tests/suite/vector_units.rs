//! The CPU evaluator's vector-unit paths (AVX-512, AVX2, portable arrays) compute the same
//! trajectories: the explicit-register kernels against the plain-array one, and every lane
//! independent of the block it shares.

use crate::common::*;
use suspgpu::eval::cpu::{CpuEvaluator, VectorUnits};
use suspgpu::eval::Evaluator;
use suspgpu::model::{Metrics, Model, RoadClass};
use suspgpu::sim::{Integrator, Precision};

/// The cases: every stepper, and the exact-w back branch both linear (β = γ, the default) and
/// tanh (β > γ).
fn cases() -> Vec<(&'static str, suspgpu::batch::Prepared)> {
    let roads = roads(RoadClass::B, 3, 12);
    let mut tanh_back = scenario(
        Model::Mr,
        roads.clone(),
        &[12.0, 33.0],
        Integrator::ExactW,
        1e-3,
    );
    tanh_back.damper.gamma = 0.4 * tanh_back.damper.beta;
    [
        (
            "linear rk4",
            scenario(
                Model::Linear,
                roads.clone(),
                &[12.0, 33.0],
                Integrator::Rk4,
                1e-4,
            ),
        ),
        (
            "mr rk4",
            scenario(
                Model::Mr,
                roads.clone(),
                &[12.0, 33.0],
                Integrator::Rk4,
                5e-5,
            ),
        ),
        (
            "mr exact-w",
            scenario(Model::Mr, roads, &[12.0, 33.0], Integrator::ExactW, 1e-3),
        ),
        ("mr exact-w, beta > gamma", tanh_back),
    ]
    .into_iter()
    .map(|(name, mut s)| {
        s.length = 30.0;
        (name, prepare(s))
    })
    .collect()
}

/// 37 stiffnesses: per road one full block of 32 (AVX-512 f32) or two of 16, and the rest in
/// blocks that mix roads.
fn designs() -> Vec<suspgpu::batch::Item> {
    let ks: Vec<f64> = (0..37).map(|i| 4_000.0 + 1_500.0 * i as f64).collect();
    items(&ks, 2)
}

fn eval(units: VectorUnits, precision: Precision, p: &suspgpu::batch::Prepared) -> Vec<Metrics> {
    CpuEvaluator::with_units(precision, units)
        .unwrap()
        .evaluate(p, &designs())
        .unwrap()
}

#[test]
fn every_vector_unit_path_matches_the_portable_one() {
    let available: Vec<VectorUnits> = VectorUnits::ALL
        .into_iter()
        .filter(|u| u.available())
        .collect();
    eprintln!("vector units here: {available:?}");
    for (name, p) in cases() {
        // f32: FMA against separate roundings. J1, J2 agree to a few 1e-7; the travel is a
        // difference of absolute heights and loses about a digit more.
        for (precision, tol) in [(Precision::F32, 1e-6), (Precision::F64, 1e-12)] {
            let reference = eval(VectorUnits::Portable, precision, &p);
            assert_none_failed(&format!("{name} {precision:?} portable"), &reference);
            assert!(reference.iter().all(|m| m.j1 > 0.0));
            for &units in &available {
                let got = eval(units, precision, &p);
                assert_none_failed(&format!("{name} {precision:?} {units:?}"), &got);
                for (f, tol) in [(j1 as fn(&_) -> f64, tol), (j2, tol), (travel, 10.0 * tol)] {
                    let e = max_rel(&got, &reference, f);
                    assert!(e < tol, "{name} {precision:?} {units:?}: {e:e}");
                }
                let peak = max_rel(&got, &reference, |m| m.travel_peak);
                let lift = max_abs(&got, &reference, |m| m.lift_off_fraction);
                assert!(
                    peak < 10.0 * tol && lift < 1e-3,
                    "{name} {units:?}: peak {peak:e}, lift {lift:e}"
                );
            }
        }
    }
}

/// A trajectory's numbers do not depend on the block it shares: alone (a block of copies of it)
/// it gives the same bits as inside the whole batch, on every path.
#[test]
fn a_lane_does_not_depend_on_its_neighbours() {
    let (_, p) = cases().swap_remove(2);
    let all = designs();
    for units in VectorUnits::ALL.into_iter().filter(|u| u.available()) {
        let mut ev = CpuEvaluator::with_units(Precision::F32, units).unwrap();
        let batch = ev.evaluate(&p, &all).unwrap();
        assert_none_failed(&format!("{units:?} batch"), &batch);
        let roads = p.realisations();
        for (i, item) in all.iter().enumerate().step_by(7) {
            let alone = ev.evaluate(&p, std::slice::from_ref(item)).unwrap();
            assert_eq!(
                alone,
                batch[i * roads..(i + 1) * roads],
                "{units:?} item {i}"
            );
        }
    }
}

#[test]
fn portable_units_are_always_available() {
    assert!(VectorUnits::Portable.available());
    assert!(VectorUnits::detect().available());
}
