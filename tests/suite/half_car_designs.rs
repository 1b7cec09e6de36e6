//! The half car's design tables in the time domain (`eval --vehicle half-car --designs`), each
//! against an independent computation: at DI = 1 every axle's columns are the quarter-car table
//! of that corner (sprung mass m_f or m_r, the axle's wheel and tyre) on the road that axle reads,
//! for the paper's damper and for Spencer's under the hybrid law with its genes per axle; the
//! table's rows are the one-design `eval --vehicle half-car --json`'s; on a long harmonic road the
//! time domain equals the frequency-domain table's harmonic sum within the integrator's error;
//! bad rows are named; and the library's one-shot evaluation refuses what would not fit.

use crate::common::cli::*;
use std::collections::HashMap;
use suspgpu::config::Config;
use suspgpu::designs::DesignEvaluator;
use suspgpu::eval::select::Backend;
use suspgpu::model::half_car::{HalfCar, HalfCarDesign};
use suspgpu::model::{Model, VehicleKind};

/// The CSV's rows as maps from column name to field.
fn csv_rows(text: &str) -> Vec<HashMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    lines
        .map(|l| {
            let fields: Vec<&str> = l.split(',').collect();
            assert_eq!(fields.len(), header.len(), "{l}");
            (header.iter().zip(fields))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn field(row: &HashMap<String, String>, name: &str) -> f64 {
    let value = row
        .get(name)
        .unwrap_or_else(|| panic!("no column {name} in {row:?}"));
    value
        .parse()
        .unwrap_or_else(|_| panic!("{name} = {value:?} is not a number in {row:?}"))
}

/// Spacing of the measured road's points, m: a power of two, so that every point's x, the
/// wheelbase and the profile's length are exact and the profile read a wheelbase on has the very
/// grid of the original.
const DX: f64 = 1.0 / 256.0;

/// A body of unusual wheels (so that front and rear, or the half car and the quarter car, do not
/// agree by chance), at DI = 1: I_p = m_b a b; a and b multiples of [`DX`] (308 and 360 of them).
fn decoupled_car() -> (HalfCar, Vec<String>) {
    let mut car = HalfCar::default();
    car.axles[0].position = 308.0 * DX;
    car.axles[1].position = -360.0 * DX;
    car.axles[0].unsprung_mass = 55.0;
    car.axles[1].unsprung_mass = 68.0;
    car.axles[0].tyre_stiffness = 190_000.0;
    car.axles[1].tyre_stiffness = 230_000.0;
    car.pitch_inertia = car.body_mass * car.a() * car.b();
    let flags = [
        ("--vehicle", "half-car".to_string()),
        ("--pitch-inertia", format!("{:?}", car.pitch_inertia)),
        ("--front-distance", format!("{:?}", car.a())),
        ("--rear-distance", format!("{:?}", car.b())),
        ("--front-unsprung-mass", "55".into()),
        ("--rear-unsprung-mass", "68".into()),
        ("--front-tyre-stiffness", "190000".into()),
        ("--rear-tyre-stiffness", "230000".into()),
    ];
    let flags = flags
        .into_iter()
        .flat_map(|(f, v)| [f.to_string(), v])
        .collect();
    (car, flags)
}

/// A measured road (x_m, z_m every [`DX`] from `from` m to 43 m, renumbered from 0): flat for
/// the first 3 m, then a sum of waves. From = the wheelbase gives the road the front axle reads,
/// which on a measured profile starts a wheelbase on (MODEL.md §14); its first cells are flat, so
/// that the profile's one-sided slope at its start is the original's central one (0).
fn profile(from: f64) -> String {
    let mut text = String::from("x_m,z_m\n");
    let first = (from / DX).round() as usize;
    assert_eq!(first as f64 * DX, from, "the start is a point of the road");
    for i in first..=43 * 256 {
        let x = i as f64 * DX;
        let ramp = ((x - 3.0) / 2.0).clamp(0.0, 1.0);
        let w = ramp * ramp * (3.0 - 2.0 * ramp);
        let z = w
            * (0.012 * (2.0 * std::f64::consts::PI * x / 7.3).sin()
                + 0.006 * (2.0 * std::f64::consts::PI * x / 2.1 + 0.4).sin()
                + 0.002 * (2.0 * std::f64::consts::PI * x / 0.53 + 1.1).sin());
        text += &format!("{:?},{z:?}\n", (i - first) as f64 * DX);
    }
    text
}

/// At DI = 1 the corners are two quarter cars (MODEL.md §14), so each axle's columns of a
/// time-domain table equal the quarter-car table of that corner's car on that axle's road: the
/// rear on the profile as given, the front on it a wheelbase on. CPU f64, to 1e-12 (the two runs
/// read the same heights at the same nodes; what differs is the order of a few sums and the
/// positions x + L against x, rounded).
#[test]
fn at_unit_dynamic_index_each_axle_is_the_quarter_car_table_of_its_corner() {
    let dir = Scratch::new("half_car_table_di1");
    let (car, car_flags) = decoupled_car();
    let road = dir.file("road.csv", &profile(0.0));
    let front_road = dir.file("front.csv", &profile(car.wheelbase()));
    let masses = car.corner_masses();
    let common = [
        "eval",
        "--backend",
        "cpu",
        "--precision",
        "f64",
        "--speeds",
        "12,30",
        "--length",
        "40",
        "--per-road",
        "--designs",
        "-",
    ];
    let cases: [(&[&str], [&str; 2], &str); 2] = [
        // The paper's damper, scaled per axle.
        (
            &[],
            ["damper_scale_front", "damper_scale_rear"],
            "damper_scale",
        ),
        // Spencer's damper under the hybrid law, its gain per axle.
        (
            &["--control", "hybrid"],
            ["control_gain_front", "control_gain_rear"],
            "control_gain",
        ),
    ];
    let designs = [
        (18_000.0, 24_000.0, 0.7, 1.6),
        (30_000.0, 12_000.0, 1.3, 0.8),
    ];
    for (law, [front_gene, rear_gene], gene) in cases {
        let scale = |x: f64| if gene == "control_gain" { 40.0 * x } else { x };
        let table = format!(
            "kf,kr,{front_gene},{rear_gene}\n{}",
            (designs.iter())
                .map(|&(kf, kr, gf, gr)| format!("{kf},{kr},{},{}\n", scale(gf), scale(gr)))
                .collect::<String>()
        );
        let table_file = dir.file("half.csv", &table);
        let args: Vec<String> = (common.iter().map(|s| s.to_string()))
            .chain(law.iter().map(|s| s.to_string()))
            .chain(car_flags.iter().cloned())
            .chain(["--road-profile".into(), s(&road).into()])
            .collect();
        let mut half_args: Vec<&str> = args.iter().map(String::as_str).collect();
        *half_args.iter_mut().find(|a| **a == "-").unwrap() = s(&table_file);
        let half = csv_rows(&ok(&half_args));
        assert_eq!(
            half.len(),
            designs.len() * 2 * 2,
            "a mean and one road each"
        );
        for (axle, name) in ["front", "rear"].iter().enumerate() {
            let quarter_table = format!(
                "ks,{gene}\n{}",
                (designs.iter())
                    .map(|&(kf, kr, gf, gr)| match axle {
                        0 => format!("{kf},{}\n", scale(gf)),
                        _ => format!("{kr},{}\n", scale(gr)),
                    })
                    .collect::<String>()
            );
            let quarter_file = dir.file("quarter.csv", &quarter_table);
            let wheel = [
                "--sprung-mass".to_string(),
                format!("{:?}", masses[axle]),
                "--unsprung-mass".into(),
                format!("{:?}", car.axles[axle].unsprung_mass),
                "--tyre-stiffness".into(),
                format!("{:?}", car.axles[axle].tyre_stiffness),
                "--road-profile".into(),
                s(if axle == 0 { &front_road } else { &road }).into(),
            ];
            let quarter_args: Vec<&str> = (common.iter().copied())
                .map(|a| if a == "-" { s(&quarter_file) } else { a })
                .chain(law.iter().copied())
                .chain(wheel.iter().map(String::as_str))
                .collect();
            let quarter = csv_rows(&ok(&quarter_args));
            assert_eq!(quarter.len(), half.len());
            let mut worst: f64 = 0.0;
            for (h, q) in half.iter().zip(&quarter) {
                assert_eq!(h["road"], q["road"]);
                assert_eq!(field(h, "speed_m_s"), field(q, "speed_m_s"));
                for (column, quarter_column) in [
                    ("body_force_rms", "J1_N"),
                    ("tyre_load_rms", "J2_N"),
                    ("travel_rms", "travel_rms_m"),
                    ("travel_peak", "travel_peak_m"),
                    ("lift_off_fraction", "lift_off_fraction"),
                ] {
                    let unit = match column {
                        "body_force_rms" | "tyre_load_rms" => "_N",
                        "lift_off_fraction" => "",
                        _ => "_m",
                    };
                    let got = field(h, &format!("{column}_{name}{unit}"));
                    let want = field(q, quarter_column);
                    let scale = got.abs().max(want.abs());
                    let rel = if scale == 0.0 {
                        0.0
                    } else {
                        (got - want).abs() / scale
                    };
                    worst = worst.max(rel);
                    assert!(
                        rel <= 1e-12,
                        "{law:?} {name} {column}: half car {got} vs quarter car {want} ({rel:e})\n{h:?}"
                    );
                }
            }
            eprintln!("{law:?} {name} axle: largest relative difference {worst:e}");
        }
    }
}

/// A half car's time-domain table gives each design's one-design eval, bit for bit on the CPU (a
/// design's trajectories are the same whatever else shares the batch): J, J1, J2, its standard
/// error, a_w, heave, pitch and every axle's terms; and the car that is not decoupled (DI 0.87)
/// differs from its corners' quarter cars, so the coupling reaches the table.
#[test]
fn a_time_domain_table_gives_each_designs_eval() {
    let dir = Scratch::new("half_car_time_table");
    let table = dir.file(
        "designs.csv",
        "kf,kr,damper_scale_front,damper_scale_rear\n18000,22500,1.4,1.4\n# a comment\n16000,30000,,\n",
    );
    let common = [
        "eval",
        "--backend",
        "cpu",
        "--vehicle",
        "half-car",
        "--speeds",
        "15,35",
        "--roads",
        "3",
        "--length",
        "30",
        "--seed",
        "5",
        "--seat-offset",
        "0.4",
    ];
    let rows = csv_rows(&ok(&[&common[..], &["--designs", s(&table)]].concat()));
    assert_eq!(rows.len(), 4, "{rows:?}");
    let header = ok(&[&common[..], &["--designs", s(&table)]].concat());
    let header = header.lines().next().unwrap();
    assert!(
        header.starts_with("design,speed_m_s,kf_N_m,kr_N_m,damper_scale_front,damper_scale_rear,road,J_N,J1_N,J2_N,J_stderr_N,a_w_m_s2,heave_rms_m_s2,pitch_rms_rad_s2,"),
        "{header}"
    );
    assert!(
        !header.contains("cf_N_s_m"),
        "the MR model reads no c: {header}"
    );
    for (index, (kf, kr, scale)) in [("18000", "22500", "1.4"), ("16000", "30000", "1")]
        .into_iter()
        .enumerate()
    {
        let one = json(&ok(&[
            &common[..],
            &["--kf", kf, "--kr", kr, "--damper-scale", scale, "--json"],
        ]
        .concat()));
        for (row, e) in rows[2 * index..2 * index + 2].iter().zip(results(&one)) {
            assert_eq!(field(row, "design"), index as f64);
            assert_eq!(field(row, "speed_m_s"), num(e, "speed"));
            assert_eq!(
                field(row, "damper_scale_rear"),
                scale.parse::<f64>().unwrap()
            );
            for (column, key) in [
                ("J_N", "J"),
                ("J1_N", "J1"),
                ("J2_N", "J2"),
                ("J_stderr_N", "J_stderr"),
                ("a_w_m_s2", "a_w"),
                ("heave_rms_m_s2", "heave_rms"),
                ("pitch_rms_rad_s2", "pitch_rms"),
                ("failed", "failed"),
            ] {
                assert_eq!(field(row, column), num(e, key), "{column}\n{row:?}\n{e}");
            }
            for (axle, name) in ["front", "rear"].iter().enumerate() {
                let a = &e["axles"][axle];
                for (column, key) in [
                    (format!("body_force_rms_{name}_N"), "body_force_rms"),
                    (format!("tyre_load_rms_{name}_N"), "tyre_load_rms"),
                    (format!("travel_rms_{name}_m"), "travel_rms"),
                    (format!("travel_peak_{name}_m"), "travel_peak"),
                    (format!("lift_off_fraction_{name}"), "lift_off_fraction"),
                    (format!("ride_frequency_{name}_hz"), "ride_frequency_hz"),
                ] {
                    assert_eq!(field(row, &column), num(a, key), "{column}\n{row:?}\n{a}");
                }
            }
        }
    }
}

/// Over a whole number of road periods in steady state the time domain's mean squares are the
/// harmonic sum of the frequency domain (Parseval: each harmonic's amplitude is fixed, only its
/// phase is random), so the linear half car's time-domain table equals the frequency-domain table
/// of `--freq-sum discrete` but for the start's transient, the integrator's error and the road's
/// interpolation. After a warm-up of 6 periods (at 30 m/s 18 s, some 15 time constants of the
/// body's modes) the largest difference of J, J1, J2, heave, pitch and each axle's body force,
/// tyre load and travel, means and single roads, was 1.9e-7 (f64, the default step; the same at a
/// quarter of it, so the road's interpolation, not the integrator); held to 2e-6. After 2 periods
/// the transient left 8.9e-6 in the rear travel. A road half a period too long is off by 6e-3 in
/// pitch. (a_w is left out: the Wk filter's slow states start at rest too, 1.7e-5 after 6
/// periods.)
#[test]
fn a_long_road_in_the_time_domain_is_the_frequency_domains_harmonic_sum() {
    let dir = Scratch::new("half_car_long_road");
    let table = dir.file(
        "designs.csv",
        "kf,kr,cf,cr\n18000,22500,1300,1650\n30000,14000,2500,900\n",
    );
    // The harmonics' spacing ΔΩ = 0.011 cycles/m: the road repeats every 1/ΔΩ m.
    let period = 1.0 / 0.011;
    let (length, warmup) = (format!("{:?}", 4.0 * period), format!("{:?}", 6.0 * period));
    let common = [
        "eval",
        "--vehicle",
        "half-car",
        "--model",
        "linear",
        "--speeds",
        "15,30",
        "--seat-offset",
        "0.4",
        "--designs",
        s(&table),
    ];
    let freq = csv_rows(&ok(&[
        &common[..],
        &["--method", "freq", "--freq-sum", "discrete"],
    ]
    .concat()));
    let time_args = [
        "--method",
        "time",
        "--backend",
        "cpu",
        "--precision",
        "f64",
        "--roads",
        "2",
        "--length",
        &length,
        "--warmup",
        &warmup,
        "--per-road",
    ];
    let time = csv_rows(&ok(&[&common[..], &time_args[..]].concat()));
    let columns = [
        "J_N",
        "J1_N",
        "J2_N",
        "heave_rms_m_s2",
        "pitch_rms_rad_s2",
        "body_force_rms_front_N",
        "body_force_rms_rear_N",
        "tyre_load_rms_front_N",
        "tyre_load_rms_rear_N",
        "travel_rms_front_m",
        "travel_rms_rear_m",
    ];
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for t in &time {
        let f = (freq.iter())
            .find(|f| f["design"] == t["design"] && f["speed_m_s"] == t["speed_m_s"])
            .expect("the same (design, speed) in the frequency domain");
        for column in columns {
            let (got, want) = (field(t, column), field(f, column));
            let rel = (got - want).abs() / want.abs();
            worst = worst.max(rel);
            compared += 1;
            assert!(
                rel < 2e-6,
                "{column}: time {got} vs frequency {want} ({rel:e})\n{t:?}"
            );
        }
    }
    eprintln!("largest relative difference over {compared} values: {worst:e}");
    assert_eq!(compared, 2 * 2 * 3 * columns.len(), "every mean and road");
    // Not a whole number of periods: the sum no longer holds, by far more than the tolerance.
    let off = format!("{:?}", 4.5 * period);
    let short = [
        &common[..],
        &time_args[..8],
        &["--length", &off, "--warmup", &warmup],
    ]
    .concat();
    let rows = csv_rows(&ok(&short));
    let far = (rows.iter().zip(&freq))
        .map(|(t, f)| (field(t, "pitch_rms_rad_s2") / field(f, "pitch_rms_rad_s2") - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!("half a period more: pitch off by {far:e}");
    assert!(far > 1e-3, "{far:e}");
}

/// A bad table is refused before anything runs, the error naming the line, the column and the
/// value: a missing kr column, NaN, a negative value, a gene the model does not read, a law's
/// gene without the law, the quarter car's column.
#[test]
fn a_bad_time_domain_table_is_named() {
    let dir = Scratch::new("half_car_bad_time_table");
    let half = |name: &str, text: &str, extra: &[&str]| {
        let file = dir.file(name, text);
        let args = [
            &[
                "eval",
                "--vehicle",
                "half-car",
                "--backend",
                "cpu",
                "--designs",
            ][..],
            &[s(&file)],
            extra,
        ]
        .concat();
        args.iter().map(|a| a.to_string()).collect::<Vec<_>>()
    };
    let refused = |args: Vec<String>, needles: &[&str]| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        usage_error(&args, needles);
    };
    refused(
        half("nokr.csv", "kf,damper_scale_front\n16000,1\n", &[]),
        &[
            "nokr.csv:1",
            "no column kr",
            "rear stiffness",
            "kf,damper_scale_front",
        ],
    );
    refused(
        half("nan.csv", "kf,kr\n16000,16000\n16000,NaN\n", &[]),
        &["nan.csv:3", "column kr", "invalid kr = NaN"],
    );
    refused(
        half(
            "neg.csv",
            "kf,kr,damper_scale_rear\n16000,16000,-0.5\n",
            &[],
        ),
        &[
            "neg.csv:2",
            "column damper_scale_rear",
            "invalid damper_scale_rear = -0.5",
        ],
    );
    refused(
        half("text.csv", "kf,kr\n16000,soft\n", &[]),
        &["text.csv:2", "column kr", "'soft' is not a number"],
    );
    refused(
        half("c.csv", "kf,kr,cf\n16000,16000,1500\n", &[]),
        &[
            "c.csv:2",
            "column cf",
            "the MR model's damping is the damper's",
        ],
    );
    refused(
        half("law.csv", "kf,kr,control_gain_rear\n16000,16000,40\n", &[]),
        &["law.csv:2", "column control_gain_rear", "--control"],
    );
    refused(
        half(
            "v.csv",
            "kf,kr,voltage_front\n16000,16000,9\n",
            &["--control", "passive"],
        ),
        &["v.csv:2", "column voltage_front", "v_max"],
    );
    refused(half("ks.csv", "ks\n16000\n", &[]), &["no column kf", "ks"]);
    refused(
        half("unknown.csv", "kf,kr,damper_scale\n16000,16000,1\n", &[]),
        &["unknown field `damper_scale`", "damper_scale_front"],
    );
}

/// The library's one-shot evaluation (what the Python package calls) counts the half car's
/// per-road metrics (232 B a road) against the limit and refuses what would not fit, up front;
/// part by part (what `eval --designs` does) the same designs run a part of at most 2^19
/// trajectories at a time.
#[test]
fn a_half_car_table_past_the_memory_limit_runs_part_by_part() {
    assert_eq!(std::mem::size_of::<suspgpu::model::HalfCarMetrics>(), 232);
    let mut cfg = Config {
        speeds: suspgpu::config::Speeds::parse("20").unwrap(),
        vehicle_kind: VehicleKind::HalfCar,
        ..Config::default()
    };
    cfg.road.realisations = 1_000;
    cfg.road.length = 0.5;
    cfg.integration.dt = Some(5e-3);
    let mut ev = DesignEvaluator::open(&cfg, Model::Mr, Backend::Cpu, None).unwrap();
    // 10 000 designs × 1 000 roads × 232 B: 2.32 GB, above 2.15 GB (at the quarter car's 72 B
    // they would fit).
    let designs = vec![HalfCarDesign::default(); 10_000];
    let e = ev.evaluate(&designs).unwrap_err().to_string();
    assert!(
        e.contains("above the limit of 2.15 GB") && e.contains("2.32 GB"),
        "{e}"
    );
    let mut parts = Vec::new();
    let stopped = ev.evaluate_parts(&designs, &mut |part| {
        parts.push((part.first, part.end(), part.per_road.len()));
        assert!(part.summaries.iter().all(|s| s.summary.j > 0.0));
        match parts.len() {
            1 => Ok(()),
            _ => Err(suspgpu::Error::invalid("test", "stop", "after two parts")),
        }
    });
    assert!(stopped.is_err());
    assert_eq!(parts, [(0, 524, 524_000), (524, 1_048, 524_000)]);
    // A quarter car's designs on a half car's scenario are refused, naming both.
    let e = ev
        .evaluate(&[suspgpu::model::Design::default()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("the quarter-car's") && e.contains("opened for the half-car"),
        "{e}"
    );
}
