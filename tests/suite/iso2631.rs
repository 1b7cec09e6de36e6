//! ISO 2631-1 comfort: the Wk weighting against the standard's definition computed here, the
//! kernel's discrete cascade against it, and a_w of the linear model in the time domain against
//! the frequency domain. Each tolerance is stated next to its reason.

use crate::common::*;
use suspgpu::eval::{cpu::CpuEvaluator, Evaluator};
use suspgpu::model::frequency::frequency_domain_summary;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::iso2631::{wk_digital_gain, wk_gain};
use suspgpu::model::road::Harmonics;
use suspgpu::model::{Design, Model, QuarterCar, RoadClass, RoadPsd, Weights};
use suspgpu::sim::kernel::{weigh, Weighting, WkState};
use suspgpu::sim::{Integrator, Precision, Real};

/// |Wk(f)|² from Annex A written in real arithmetic in Hz, section by section: the squared
/// magnitudes of the standard's four transfer functions at s = j2πf (the 2π cancels in each).
fn wk_squared_by_hand(f: f64) -> f64 {
    let (f1, f2, f3, f4, f5, f6): (f64, f64, f64, f64, f64, f64) =
        (0.4, 100.0, 12.5, 12.5, 2.37, 3.35);
    let (q1, q2, q4, q5, q6) = (0.5f64.sqrt(), 0.5f64.sqrt(), 0.63, 0.91, 0.91);
    let quad = |fc: f64, q: f64| (fc * fc - f * f).powi(2) + (f * fc / q).powi(2);
    let high_pass = f.powi(4) / quad(f1, q1);
    let low_pass = f2.powi(4) / quad(f2, q2);
    let transition = (1.0 + (f / f3).powi(2)) / (quad(f4, q4) / f4.powi(4));
    let step = quad(f5, q5) / quad(f6, q6);
    high_pass * low_pass * transition * step
}

/// The one-third-octave centre frequencies 0.5 … 80 Hz, exact (10^(k/10)).
fn third_octaves() -> Vec<f64> {
    (-3..=19).map(|k| 10f64.powf(k as f64 / 10.0)).collect()
}

#[test]
fn wk_matches_the_standard_at_the_third_octave_centres() {
    for f in third_octaves() {
        let want = wk_squared_by_hand(f).sqrt();
        let got = wk_gain(f);
        // Two evaluations of one formula: rounding only.
        assert!(
            (got / want - 1.0).abs() < 1e-12,
            "|Wk({f:.3} Hz)| = {got}, by hand {want}"
        );
    }
}

/// ISO 2631-1 Table 3 lists |Wk| × 1000 at the nominal centres, rounded to integers; the first
/// three are also MODEL.md's check values. Tolerance 1e-3: the table's rounding (5e-4) plus
/// its nominal frequencies (16 Hz stands for 15.85 Hz).
#[test]
fn wk_matches_table_3() {
    for (f, table) in [
        (0.5, 0.418),
        (1.0, 0.482),
        (4.0, 0.967),
        (6.3, 1.054),
        (16.0, 0.768),
        (80.0, 0.132),
    ] {
        let got = wk_gain(f);
        assert!(
            (got - table).abs() < 1e-3,
            "|Wk({f} Hz)| = {got}, Table 3 {table}"
        );
    }
}

/// The steady-state gain of the kernel's cascade (`weigh`, in `T`) on a sampled sine of f Hz,
/// step dt: ten whole periods after the 0.4 Hz high-pass has settled, projected on sin and cos.
fn measured_gain<T: Real + suspgpu::sim::simd::Pack<Scalar = T>>(f: f64, dt: f64) -> f64 {
    let wk = Weighting::<T>::new(dt);
    let mut state = WkState::<T>::at_rest();
    let omega = 2.0 * std::f64::consts::PI * f;
    let per_period = 1.0 / (f * dt);
    // Settling: the high-pass's time constant is Q1 / (π f1) = 0.56 s; 12 s is 21 of them.
    let settle = (12.0 / dt) as usize;
    let tail = (10.0 * per_period).round() as usize;
    let (mut sin_sum, mut cos_sum) = (0.0, 0.0);
    for n in 0..settle + tail {
        let t = n as f64 * dt;
        let out = weigh(&wk, &mut state, T::of((omega * t).sin())).to_f64();
        if n >= settle {
            sin_sum += out * (omega * t).sin();
            cos_sum += out * (omega * t).cos();
        }
    }
    2.0 * sin_sum.hypot(cos_sum) / tail as f64
}

/// The discrete cascade against |Wk| below 50 Hz at the default steps. At dt = 1e-3 s the
/// bilinear transform, prewarped at each section's corner, warps other frequencies by
/// tan(πf dt)/(πf dt) relative to that corner: 0.8 % at 50 Hz against the 12.5 Hz corner, where
/// Wk falls as 1/f, so up to 1 % at 50 Hz and 0.2 % below 20 Hz. At 2.5e-5 s the warp is 1600
/// times smaller. The kernel's own update (f64 and f32) is measured on a sine, so the check
/// covers its arithmetic, not only the coefficients.
#[test]
fn the_discrete_cascade_follows_wk_below_50_hz() {
    for (dt, tol_below_20, tol_below_50) in [(1e-3, 2e-3, 1e-2), (2.5e-5, 1e-5, 1e-5)] {
        for f in third_octaves().into_iter().filter(|&f| f < 51.0) {
            let want = wk_gain(f);
            let tol = if f < 21.0 { tol_below_20 } else { tol_below_50 };
            let z = wk_digital_gain(f, dt);
            assert!(
                (z / want - 1.0).abs() < tol,
                "dt {dt:e}, {f:.2} Hz: discrete {z} vs {want}"
            );
        }
    }
    // The update itself, on samples: frequencies with whole samples per period at both steps,
    // so the window holds whole periods and nothing leaks; f32 rounds the coefficients and the
    // samples to 6e-8 relative.
    for dt in [1e-3, 2.5e-5] {
        for f in [0.5, 2.0, 8.0, 31.25] {
            let want = wk_digital_gain(f, dt);
            for (what, got) in [
                ("f64", measured_gain::<f64>(f, dt)),
                ("f32", measured_gain::<f32>(f, dt)),
            ] {
                assert!(
                    (got / want - 1.0).abs() < 1e-4,
                    "{what} dt {dt:e}, {f} Hz: measured {got} vs {want}"
                );
            }
        }
    }
}

/// a_w of the linear model driven over long roads (100 m warm-up, then 2 km; 6 realisations,
/// f64, RK4 at 2.5e-4 s) against the frequency domain's harmonic sum. These roads repeat every
/// 1/ΔΩ = 90.9 m, so once the start-up transient is gone (its slowest part, the 0.4 Hz
/// high-pass, decays with 0.56 s; the warm-up lasts 2.5 s even at 40 m/s) every realisation
/// tends to the harmonic sum whatever its phases; the partial last period (2 km is 22 periods)
/// and what is left of the transient spread the realisations. Tolerance: 4 standard errors of
/// the mean over the realisations, plus 2e-4 for the discretisation (the cascade's warp at this
/// step is (πf dt)²/3 < 2e-4 up to 100 Hz, and RK4's error is far smaller). Measured: within
/// 1e-6 at 10 and 25 m/s, 3e-5 at 40 m/s (harmonics up to 113 Hz).
#[test]
fn time_domain_a_w_of_the_linear_model_matches_the_frequency_domain() {
    let car = QuarterCar::default();
    let psd = RoadPsd::new(suspgpu::model::road::PsdConvention::Paper, RoadClass::A);
    let harmonics = Harmonics::default();
    let speeds = [10.0, 25.0, 40.0];
    let realisations = 6;
    let mut sc = scenario(
        Model::Linear,
        roads(RoadClass::A, realisations, 31),
        &speeds,
        Integrator::Rk4,
        2.5e-4,
    );
    sc.length = 2000.0;
    sc.warmup = 100.0;
    let p = prepare(sc);
    for ks in [8_000.0, 30_000.0] {
        let design = Design::default().with_ks(ks);
        let its = items(&[ks], speeds.len());
        let m = CpuEvaluator::new(Precision::F64)
            .evaluate(&p, &its)
            .unwrap();
        assert_none_failed("long roads", &m);
        for (s, &v) in speeds.iter().enumerate() {
            let per_road: Vec<f64> = m[s * realisations..(s + 1) * realisations]
                .iter()
                .map(|x| x.a_w)
                .collect();
            let mean = suspgpu::stats::mean(&per_road);
            let se = suspgpu::stats::standard_error(&per_road);
            let fd = frequency_domain_summary(
                &car,
                &design,
                &psd,
                &harmonics,
                v,
                FreqSum::Discrete,
                &Weights::default(),
            )
            .unwrap()
            .a_w;
            let err = (mean / fd - 1.0).abs();
            let tol = 4.0 * se / fd + 2e-4;
            eprintln!(
                "ks {ks} v {v}: a_w time {mean:.6} (se {:.1e} rel) freq {fd:.6}: off {err:.2e}, tolerance {tol:.2e}",
                se / fd
            );
            assert!(
                fd.is_finite() && fd > 0.0 && err < tol,
                "ks {ks}, v {v}: time-domain a_w {mean} vs frequency domain {fd}"
            );
        }
    }
}

/// `--comfort wk` makes J1 the sprung mass times a_w, in a study's results.csv (optimum and
/// classic design, linear model in the frequency domain and MR model in the time domain) and in
/// `eval`; the default keeps the paper's raw J1, which differs. The reaction columns are the
/// reaction of the a_w column.
#[test]
fn comfort_wk_makes_j1_the_sprung_mass_times_a_w() {
    use crate::common::cli::{json, num, ok, results, Scratch};
    use suspgpu::model::iso2631::reaction_text;
    use suspgpu::output::files::ResultRow;
    let ms = QuarterCar::default().sprung_mass;
    let study = |comfort: &str| -> Vec<ResultRow> {
        let dir = Scratch::new(&format!("comfort-{comfort}"));
        let out = dir.path("study");
        ok(&[
            "run",
            "--comfort",
            comfort,
            "--speeds",
            "10,30",
            "--roads",
            "2",
            "--length",
            "20",
            "--population",
            "6",
            "--generations",
            "2",
            "--quiet",
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ]);
        csv::Reader::from_path(out.join("results.csv"))
            .unwrap()
            .deserialize()
            .collect::<Result<_, _>>()
            .unwrap()
    };
    let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-12;
    let wk = study("wk");
    assert_eq!(wk.len(), 4, "linear and MR at two speeds");
    for r in &wk {
        for (j1, a_w, reaction) in [
            (r.j1_n, r.a_w_m_s2, &r.reaction),
            (r.j1_classic_n, r.a_w_classic_m_s2, &r.reaction_classic),
        ] {
            assert!(a_w.is_finite() && a_w > 0.0, "{r:?}");
            assert!(
                close(j1, ms * a_w),
                "J1 {j1} != m_s a_w {}: {r:?}",
                ms * a_w
            );
            assert_eq!(*reaction, reaction_text(a_w));
        }
    }
    for r in study("raw") {
        assert!(r.a_w_m_s2.is_finite() && r.a_w_m_s2 > 0.0, "{r:?}");
        assert!(
            (r.j1_n / (ms * r.a_w_m_s2) - 1.0).abs() > 1e-3,
            "raw J1 should not be m_s a_w: {r:?}"
        );
    }
    let v = json(&ok(&[
        "eval",
        "--model",
        "linear",
        "--comfort",
        "wk",
        "--speeds",
        "10:40",
        "--json",
    ]));
    for r in results(&v) {
        assert!(close(num(r, "J1"), ms * num(r, "a_w")), "{r}");
    }
}
