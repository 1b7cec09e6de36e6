//! The half car's frequency domain (MODEL.md §9) against independent computations: the quarter
//! car where the corners decouple, a state-space model written here with its own quadrature,
//! and the wheelbase filter's closed form. Each tolerance is stated next to its reason.

use crate::common::max_or_nan;
use nalgebra::{Complex, DMatrix};
use std::f64::consts::PI;
use suspgpu::model::frequency::{self, band_integral, FreqSum, LinearResponse, Moments};
use suspgpu::model::half_car::frequency::{
    frequency_domain_summary, variances, HalfCarOutputs, HalfCarResponse,
};
use suspgpu::model::half_car::{HalfCar, HalfCarDesign, FRONT, REAR};
use suspgpu::model::iso2631::wk_gain;
use suspgpu::model::objective::Comfort;
use suspgpu::model::road::{Harmonics, PsdConvention};
use suspgpu::model::{Design, QuarterCar, RoadClass, RoadPsd, Weights, MAX_SPEED};

const FORMS: [FreqSum; 2] = [FreqSum::Continuous, FreqSum::Discrete];

fn psd() -> RoadPsd {
    RoadPsd::new(PsdConvention::Paper, RoadClass::A)
}

/// |got/want − 1|, 0 where both are equal (both 0 included), NaN if either is.
fn rel(got: f64, want: f64) -> f64 {
    if got == want {
        0.0
    } else {
        ((got - want) / want).abs()
    }
}

/// A design that differs between the axles, so that no check passes by symmetry.
fn uneven() -> HalfCarDesign {
    let front = Design::default();
    HalfCarDesign {
        axles: [
            front,
            Design {
                ks: 21_000.0,
                damping: 1_700.0,
                ..front
            },
        ],
    }
}

/// `car` with I_p = m_b a b: dynamic index 1.
fn decoupled(car: HalfCar) -> HalfCar {
    HalfCar {
        pitch_inertia: car.body_mass * car.a() * car.b(),
        ..car
    }
}

/// The default car with its axles at a = b = `half` (m) from G and DI = 1: the car of the
/// wheelbase filter, two equal quarter cars of m_b/2.
fn symmetric(half: f64) -> HalfCar {
    let mut car = HalfCar::default();
    car.axles[FRONT].position = half;
    car.axles[REAR].position = -half;
    decoupled(car)
}

/// The quarter car of mass m_b/2 on one corner of `car` (both corners alike).
fn half_body(car: &HalfCar, design: &Design) -> QuarterCar {
    QuarterCar {
        sprung_mass: car.body_mass / 2.0,
        unsprung_mass: car.axles[FRONT].unsprung_mass,
        tyre_stiffness: car.axles[FRONT].tyre_stiffness,
        damping: design.damping,
    }
}

/// Every output of the half car by name, in one order.
fn named(o: &HalfCarOutputs<f64>) -> Vec<(String, f64)> {
    let mut out = vec![
        ("heave".to_string(), o.heave),
        ("pitch".to_string(), o.pitch),
        ("seat".to_string(), o.seat),
        ("seat_weighted".to_string(), o.seat_weighted),
    ];
    for (axle, a) in ["front", "rear"].iter().zip(&o.axles) {
        for (name, v) in [
            ("body", a.body),
            ("body_weighted", a.body_weighted),
            ("tyre", a.tyre),
            ("travel", a.travel),
        ] {
            out.push((format!("{axle} {name}"), v));
        }
    }
    out
}

/// DI = 1, a ≠ b, a different design at each axle: each corner's body force m_i² ⟨z̈_bi²⟩ (raw
/// and Wk-weighted), tyre load and travel equal the quarter car's of sprung mass m_i, in both
/// forms, at three speeds. Tolerance 1e-12: the two compute the same physics by different
/// algebra (the half car solves for both travels through the body's mobility), so they differ
/// by rounding, and the adaptive band integral may refine the half car's 14 outputs on a few
/// more panels than the quarter car's 4, which changes a result by far less than its 1e-12
/// target (measured 1.9e-15).
#[test]
fn half_car_with_unit_dynamic_index_is_two_quarter_cars() {
    let car = decoupled(HalfCar::default());
    assert!((car.dynamic_index() - 1.0).abs() < 1e-15);
    let design = uneven();
    let response = HalfCarResponse::new(&car, &design);
    let corners = car.corners(&design);
    let (psd, harmonics) = (psd(), Harmonics::default());
    let mut worst = 0.0f64;
    for form in FORMS {
        for v in [10.0, 25.0, 40.0] {
            let half = variances(&response, &psd, &harmonics, v, form).unwrap();
            for (i, corner) in corners.iter().enumerate() {
                let quarter = LinearResponse::new(corner, &design.axles[i]);
                let q = frequency::variances(&quarter, &psd, &harmonics, v, form).unwrap();
                let (m2, a) = (corner.sprung_mass.powi(2), half.axles[i]);
                for (what, got, want) in [
                    ("body force", m2 * a.body, q.sprung),
                    ("weighted body force", m2 * a.body_weighted, q.weighted),
                    ("tyre load", a.tyre, q.tyre),
                    ("travel", a.travel, q.travel),
                ] {
                    let e = rel(got, want);
                    assert!(e < 1e-12, "{form:?} v {v} axle {i} {what}: off by {e:e}");
                    worst = max_or_nan([worst, e]);
                }
            }
        }
    }
    eprintln!("DI = 1 corners against the quarter car: largest relative difference {worst:e}");
}

/// DI = 1 and a = b: J1, J2 and J (raw and Wk comfort) equal the quarter car's with
/// m_s = m_b/2, and so do each axle's RMS terms; tolerance 1e-12 as above.
#[test]
fn half_car_with_unit_dynamic_index_and_equal_arms_has_the_quarter_cars_j() {
    let car = symmetric(1.3);
    let design = Design {
        ks: 24_000.0,
        damping: 1_900.0,
        ..Design::default()
    };
    let half_design = HalfCarDesign { axles: [design; 2] };
    let quarter = half_body(&car, &design);
    let (psd, harmonics) = (psd(), Harmonics::default());
    for comfort_measure in [Comfort::Raw, Comfort::Wk] {
        let weights = Weights {
            comfort_measure,
            ..Weights::default()
        };
        for form in FORMS {
            for v in [10.0, 40.0] {
                let half = frequency_domain_summary(
                    &car,
                    &half_design,
                    &psd,
                    &harmonics,
                    v,
                    form,
                    &weights,
                )
                .unwrap();
                let q = frequency::frequency_domain_summary(
                    &quarter, &design, &psd, &harmonics, v, form, &weights,
                )
                .unwrap();
                let s = &half.summary;
                let mut pairs = vec![("J", s.j, q.j), ("J1", s.j1, q.j1), ("J2", s.j2, q.j2)];
                for a in &half.axles {
                    pairs.push(("tyre load", a.tyre_load_rms, q.j2));
                    pairs.push(("travel", a.travel_rms, q.travel_rms));
                    pairs.push(("lift-off", a.lift_off_fraction, q.lift_off_fraction));
                }
                if comfort_measure == Comfort::Raw {
                    for a in &half.axles {
                        pairs.push(("body force", a.body_force_rms, q.j1));
                    }
                }
                for (what, got, want) in pairs {
                    let e = rel(got, want);
                    assert!(
                        e < 1e-12,
                        "{comfort_measure:?} {form:?} v {v} {what}: {got} vs {want}"
                    );
                }
            }
        }
    }
}

/// One output's row of C and of D.
type Row = (DMatrix<f64>, DMatrix<f64>);

/// The half car as a state-space model of its 8 states (z, θ, z_uf, z_ur and their rates),
/// written from the equations of motion of §9 with its own matrices: ẋ = A x + B u,
/// y = C x + D u, u the road heights under the axles.
struct StateSpace {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    wheelbase: f64,
    /// Rows of y that ISO 2631's Wk weighs (the seat and each body acceleration).
    weighted: Vec<usize>,
}

impl StateSpace {
    /// Outputs in the order of [`named`]: heave, pitch, seat, seat (weighted), then per axle
    /// body, body (weighted), tyre load, travel.
    fn new(car: &HalfCar, design: &HalfCarDesign) -> Self {
        // Generalised coordinates q = (z, θ, z_uf, z_ur); mass, stiffness, damping, road input.
        let mut m = DMatrix::zeros(4, 4);
        let (mut k, mut c) = (DMatrix::zeros(4, 4), DMatrix::zeros(4, 4));
        let mut t = DMatrix::zeros(4, 2);
        m[(0, 0)] = car.body_mass;
        m[(1, 1)] = car.pitch_inertia;
        // Deflection of suspension i, x_i = z + x_i θ − z_ui, as a row over q.
        let mut deflection = Vec::new();
        for (i, axle) in car.axles.iter().enumerate() {
            let mut g = DMatrix::zeros(1, 4);
            g[(0, 0)] = 1.0;
            g[(0, 1)] = axle.position;
            g[(0, 2 + i)] = -1.0;
            k += g.transpose() * &g * design.axles[i].ks;
            c += g.transpose() * &g * design.axles[i].damping;
            k[(2 + i, 2 + i)] += axle.tyre_stiffness;
            t[(2 + i, i)] = axle.tyre_stiffness;
            m[(2 + i, 2 + i)] = axle.unsprung_mass;
            deflection.push(g);
        }
        let m_inv = m.try_inverse().unwrap();
        let mut a = DMatrix::zeros(8, 8);
        a.view_mut((0, 4), (4, 4)).fill_with_identity();
        a.view_mut((4, 0), (4, 4)).copy_from(&(-&m_inv * &k));
        a.view_mut((4, 4), (4, 4)).copy_from(&(-&m_inv * &c));
        let mut b = DMatrix::zeros(8, 2);
        b.view_mut((4, 0), (4, 2)).copy_from(&(&m_inv * &t));
        // Accelerations are rows of A and B: q̈ = (A x + B u)[4..8].
        let acceleration = |weights: &[f64]| -> Row {
            let mut row_c = DMatrix::zeros(1, 8);
            let mut row_d = DMatrix::zeros(1, 2);
            for (j, w) in weights.iter().enumerate() {
                row_c += a.rows(4 + j, 1) * *w;
                row_d += b.rows(4 + j, 1) * *w;
            }
            (row_c, row_d)
        };
        let mut rows: Vec<Row> = vec![
            acceleration(&[1.0]),
            acceleration(&[0.0, 1.0]),
            acceleration(&[1.0, car.seat_offset]),
        ];
        rows.push(rows[2].clone());
        for (i, axle) in car.axles.iter().enumerate() {
            let body = acceleration(&[1.0, axle.position]);
            rows.push(body.clone());
            rows.push(body);
            let mut tyre = (DMatrix::zeros(1, 8), DMatrix::zeros(1, 2));
            tyre.0[(0, 2 + i)] = axle.tyre_stiffness;
            tyre.1[(0, i)] = -axle.tyre_stiffness;
            rows.push(tyre);
            let mut travel = DMatrix::zeros(1, 8);
            travel.view_mut((0, 0), (1, 4)).copy_from(&deflection[i]);
            rows.push((travel, DMatrix::zeros(1, 2)));
        }
        let stack = |cols, pick: fn(&Row, usize) -> f64| {
            DMatrix::from_fn(rows.len(), cols, |r, j| pick(&rows[r], j))
        };
        StateSpace {
            c: stack(8, |row, j| row.0[(0, j)]),
            d: stack(2, |row, j| row.1[(0, j)]),
            a,
            b,
            wheelbase: car.wheelbase(),
            weighted: vec![3, 5, 9],
        }
    }

    /// |y|² per metre of the front road at ω (rad/s), speed v: H = C (iωI − A)⁻¹ B + D per
    /// input, the rear's delayed by L/v, and |Wk|² on the weighted rows.
    fn gains(&self, omega: f64, v: f64) -> Vec<f64> {
        let cx = |m: &DMatrix<f64>| m.map(|x| Complex::new(x, 0.0));
        let shifted =
            DMatrix::<Complex<f64>>::identity(8, 8) * Complex::new(0.0, omega) - cx(&self.a);
        let h = cx(&self.c) * shifted.lu().solve(&cx(&self.b)).unwrap() + cx(&self.d);
        let delay = Complex::from_polar(1.0, -omega * self.wheelbase / v);
        let wk2 = wk_gain(omega / (2.0 * PI)).powi(2);
        (0..h.nrows())
            .map(|r| {
                let g = (h[(r, 0)] + h[(r, 1)] * delay).norm_sqr();
                if self.weighted.contains(&r) {
                    g * wk2
                } else {
                    g
                }
            })
            .collect()
    }
}

/// ∫ f over [lo, hi] by Simpson's rule in ln Ω on `n` (even) intervals, with one Richardson
/// step against n/2 (error O(h⁶)): a quadrature independent of the library's.
fn simpson_log(f: &dyn Fn(f64) -> Vec<f64>, lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let pass = |n: usize| {
        let h = (hi / lo).ln() / n as f64;
        let mut sum = vec![0.0; f(lo).len()];
        for j in 0..=n {
            let w = if j == 0 || j == n {
                1.0
            } else if j % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let omega = lo * (h * j as f64).exp();
            for (s, y) in sum.iter_mut().zip(f(omega)) {
                *s += w * y * omega * h / 3.0;
            }
        }
        sum
    };
    let (fine, coarse) = (pass(n), pass(n / 2));
    fine.iter()
        .zip(coarse)
        .map(|(f, c)| f + (f - c) / 15.0)
        .collect()
}

/// The variances of `gains` (|H(ω)|² at speed v) over the road band by [`simpson_log`], split at
/// the PSD's kink, or by the harmonic sum.
fn reference_variances(
    gains: &dyn Fn(f64) -> Vec<f64>,
    v: f64,
    form: FreqSum,
    intervals: usize,
) -> Vec<f64> {
    let (psd, harmonics) = (psd(), Harmonics::default());
    let integrand = |om: f64| -> Vec<f64> {
        let s = psd.at(om);
        gains(2.0 * PI * v * om)
            .into_iter()
            .map(|g| g * s)
            .collect()
    };
    let add = |a: Vec<f64>, b: Vec<f64>| a.iter().zip(b).map(|(x, y)| x + y).collect::<Vec<_>>();
    match form {
        FreqSum::Continuous => add(
            simpson_log(&integrand, harmonics.d_omega, psd.omega0, intervals),
            simpson_log(&integrand, psd.omega0, harmonics.max_omega(), intervals),
        ),
        FreqSum::Discrete => (1..=harmonics.count)
            .map(|i| {
                let om = i as f64 * harmonics.d_omega;
                integrand(om)
                    .into_iter()
                    .map(|y| y * harmonics.d_omega)
                    .collect::<Vec<f64>>()
            })
            .reduce(add)
            .unwrap(),
    }
}

/// The default car (with the seat 0.4 m ahead of G, so that the seat is not the heave) and an
/// uneven design against the state-space model, every output, both forms, three speeds.
/// Tolerance 1e-9 as asked of it; measured 4.5e-15: the two responses agree to rounding, the
/// reference's Simpson–Richardson rule on 4 000 intervals a segment and the library's band
/// integral are both good to some 1e-14 here.
#[test]
fn half_car_frequency_domain_matches_a_state_space_model() {
    let car = HalfCar {
        seat_offset: 0.4,
        ..HalfCar::default()
    };
    let design = uneven();
    let model = StateSpace::new(&car, &design);
    let response = HalfCarResponse::new(&car, &design);
    let mut worst = 0.0f64;
    for form in FORMS {
        for v in [10.0, 25.0, 40.0] {
            let got = variances(&response, &psd(), &Harmonics::default(), v, form).unwrap();
            let want = reference_variances(&|om| model.gains(om, v), v, form, 4_000);
            for ((name, g), w) in named(&got).into_iter().zip(want) {
                let e = rel(g, w);
                assert!(
                    e < 1e-9,
                    "{form:?} v {v} {name}: {g:e} vs state space {w:e}"
                );
                worst = max_or_nan([worst, e]);
            }
        }
    }
    eprintln!("half car against the state-space model: largest relative difference {worst:e}");
}

/// The wheelbase delay makes |H|² ripple in Ω with period 1/L (the phase is 2πΩL at every
/// speed); the band integral must resolve it. Against the library's own gains integrated by an
/// independent rule fine enough to be exact here (Simpson–Richardson on 20 000 intervals a
/// segment), for the default wheelbase and for L = 10 m (26 ripples over the band), at 10 and
/// 40 m/s: every variance within 1e-11 (measured 1.1e-14; the band integral's target is 1e-12).
#[test]
fn half_car_band_integral_resolves_the_wheelbase_ripple() {
    let mut long = HalfCar::default();
    long.axles[FRONT].position = 4.5;
    long.axles[REAR].position = -5.5;
    long.pitch_inertia = 12_000.0;
    let mut worst = 0.0f64;
    for car in [HalfCar::default(), long] {
        let response = HalfCarResponse::new(&car, &uneven());
        for v in [10.0, 40.0] {
            let got = variances(
                &response,
                &psd(),
                &Harmonics::default(),
                v,
                FreqSum::Continuous,
            )
            .unwrap();
            let own = |om: f64| -> Vec<f64> {
                named(&response.gains(om, v))
                    .into_iter()
                    .map(|p| p.1)
                    .collect()
            };
            let want = reference_variances(&own, v, FreqSum::Continuous, 20_000);
            for ((name, g), w) in named(&got).into_iter().zip(want) {
                let e = rel(g, w);
                assert!(
                    e < 1e-11,
                    "L {} v {v} {name}: off by {e:e}",
                    car.wheelbase()
                );
                worst = max_or_nan([worst, e]);
            }
        }
    }
    eprintln!("band integral against a fine Simpson rule: largest relative difference {worst:e}");
}

/// a = b, identical corners, DI = 1: the heave z̈ is the quarter car's (m_s = m_b/2) body
/// acceleration times |cos(ωL/2v)|, and (L/2) θ̈ is it times |sin(ωL/2v)|, at frequencies
/// around both body modes and the wheel mode and at a heave zero (f = v/2L). Tolerance 1e-12 of
/// the quarter car's response: rounding.
#[test]
fn wheelbase_filter_splits_the_quarter_car_into_heave_and_pitch() {
    let car = symmetric(1.3);
    let l = car.wheelbase();
    let design = HalfCarDesign::default();
    let response = HalfCarResponse::new(&car, &design);
    let quarter = LinearResponse::new(&half_body(&car, &design.axles[FRONT]), &design.axles[FRONT]);
    for v in [10.0, 30.0] {
        for f in [0.3, 0.9, 1.4, 3.0, 7.5, 11.0, 25.0, v / (2.0 * l)] {
            let omega = 2.0 * PI * f;
            let g = response.gains(omega, v);
            let body = quarter.gains(omega).sprung.sqrt() / (car.body_mass / 2.0);
            let phase = omega * l / (2.0 * v);
            let heave = g.heave.sqrt();
            let pitch = g.pitch.sqrt() * l / 2.0;
            for (what, got, want) in [
                ("heave", heave, body * phase.cos().abs()),
                ("pitch", pitch, body * phase.sin().abs()),
            ] {
                assert!(
                    (got - want).abs() <= 1e-12 * body,
                    "v {v} f {f}: {what} {got:e} vs {want:e} (quarter car {body:e})"
                );
            }
        }
    }
}

/// ∫ over 0.5–20 Hz of the heave and pitch gains at speed v: the wheels feel a fixed band of
/// frequencies in time whatever the speed (a road whose wavelengths stretch with v).
fn heave_and_pitch_over_a_fixed_band(response: &HalfCarResponse, v: f64) -> (f64, f64) {
    let g = band_integral(|f| response.gains(2.0 * PI * f, v), 0.5, 20.0, 0.5).unwrap();
    (g.heave, g.pitch)
}

/// As L/v → 0 both wheels meet the same road at once, so nothing pitches the body: a = b,
/// identical corners and the default pitch inertia (DI 0.87, the corners coupled), driven over
/// a fixed band of frequencies in time. From 100 m/s (where ωL/v < 3.3 over the band) the pitch
/// variance falls with speed, as (L/v)² once ωL/v is small (by 100× from 10⁴ to 10⁵ m/s within
/// 0.1 %; measured 99.997), and the heave tends to the quarter
/// car's with m_s = m_b/2 (its deficit is the mean of sin²(ωL/2v), some 1e-4 at 10⁴ m/s). Over
/// a fixed road instead (a fixed band of wavelengths) the phase 2πΩL does not depend on v: see
/// docs/MODEL.md §14.
#[test]
fn pitch_vanishes_as_the_wheelbase_delay_shrinks() {
    let mut car = symmetric(1.3);
    car.pitch_inertia = HalfCar::default().pitch_inertia;
    let design = HalfCarDesign::default();
    let response = HalfCarResponse::new(&car, &design);
    let quarter = LinearResponse::new(&half_body(&car, &design.axles[FRONT]), &design.axles[FRONT]);
    let quarter_heave = band_integral(
        |f| {
            quarter
                .gains(2.0 * PI * f)
                .scaled((car.body_mass / 2.0).powi(-2))
        },
        0.5,
        20.0,
        0.5,
    )
    .unwrap()
    .sprung;
    let speeds = [100.0, 1_000.0, 10_000.0, 100_000.0];
    let pitch: Vec<f64> = speeds
        .iter()
        .map(|&v| heave_and_pitch_over_a_fixed_band(&response, v).1)
        .collect();
    assert!(
        pitch.windows(2).all(|w| w[1] < w[0]),
        "pitch must fall with speed: {pitch:?}"
    );
    let last = pitch[2] / pitch[3];
    assert!(
        (last / 100.0 - 1.0).abs() < 1e-3,
        "10^4 → 10^5 m/s: pitch fell by {last}"
    );
    let heave = heave_and_pitch_over_a_fixed_band(&response, 10_000.0).0;
    let e = rel(heave, quarter_heave);
    assert!(e < 1e-3, "heave at 10^4 m/s off the quarter car's by {e:e}");
}

/// The band integral converges for every speed a study may ask, up to [`MAX_SPEED`] (where the
/// band reaches 2.8 kHz and the body moves some 1e-9 of the road, so that a response formed as
/// a difference of heights would be rounding noise), for the default car and a stiff, lightly
/// damped one, in both forms.
#[test]
fn half_car_frequency_domain_evaluates_at_every_speed_allowed() {
    let stiff = HalfCarDesign {
        axles: [Design {
            ks: 120_000.0,
            damping: 150.0,
            ..Design::default()
        }; 2],
    };
    for design in [HalfCarDesign::default(), stiff] {
        let response = HalfCarResponse::new(&HalfCar::default(), &design);
        for form in FORMS {
            for v in [0.5, 10.0, 100.0, MAX_SPEED] {
                let g = variances(&response, &psd(), &Harmonics::default(), v, form)
                    .unwrap_or_else(|e| panic!("{form:?} v {v}: {e}"));
                assert!(
                    named(&g).iter().all(|(_, x)| *x > 0.0),
                    "{form:?} v {v}: {g:?}"
                );
            }
        }
    }
}

/// Every parameter of the half car and of its design refuses NaN and ±inf (and what is not
/// physical), naming the value.
#[test]
fn half_car_validation_refuses_non_finite_inputs() {
    type Set = fn(&mut HalfCar, f64);
    let fields: [(&str, Set); 7] = [
        ("body_mass", |c, x| c.body_mass = x),
        ("pitch_inertia", |c, x| c.pitch_inertia = x),
        ("a (", |c, x| c.axles[FRONT].position = x),
        ("b (", |c, x| c.axles[REAR].position = -x),
        ("front unsprung_mass", |c, x| {
            c.axles[FRONT].unsprung_mass = x
        }),
        ("rear tyre_stiffness", |c, x| {
            c.axles[REAR].tyre_stiffness = x
        }),
        ("seat_offset", |c, x| c.seat_offset = x),
    ];
    for (name, set) in fields {
        let bad: &[f64] = if name == "seat_offset" {
            &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
        } else {
            &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -1.0]
        };
        for &x in bad {
            let mut car = HalfCar::default();
            set(&mut car, x);
            let e = car.validate().expect_err(name).to_string();
            assert!(e.contains(name), "{name} = {x}: {e}");
        }
    }
    let behind = HalfCar {
        seat_offset: -0.8,
        ..HalfCar::default()
    };
    behind.validate().expect("a seat behind G is allowed");
    for x in [f64::NAN, f64::INFINITY] {
        let mut design = HalfCarDesign::default();
        design.axles[REAR].damping = x;
        let e = design.validate().unwrap_err().to_string();
        assert!(e.contains("rear c"), "{e}");
    }
}
