//! The half car on the command line: `--vehicle half-car`, its flags and `[half_car]` reach the
//! model (eval's numbers against the library's frequency domain on a car built here, value by
//! value, and the ride frequencies against their closed form); settings of the other kind and bad
//! values are refused naming them; the quarter car is unchanged.

use crate::common::cli::*;
use std::f64::consts::PI;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::half_car::frequency::{frequency_domain_summary, HalfCarSummary};
use suspgpu::model::half_car::{Axle, HalfCar, HalfCarDesign, FRONT, REAR};
use suspgpu::model::road::{Harmonics, PsdConvention};
use suspgpu::model::{Design, RoadClass, RoadPsd, Weights};

/// eval's numbers are the library's on the same inputs, so they agree to rounding of the JSON
/// round trip (serde_json writes floats in their shortest round-trip form: exact).
const SAME: f64 = 1e-12;

/// A car unlike the default in every value, so that a value that does not arrive (or lands in
/// another field: a for b, front for rear) changes the numbers.
const CAR_FLAGS: [(&str, &str); 9] = [
    ("--body-mass", "820"),
    ("--pitch-inertia", "1300"),
    ("--front-distance", "1.05"),
    ("--rear-distance", "1.55"),
    ("--seat-offset", "0.35"),
    ("--front-unsprung-mass", "55"),
    ("--rear-unsprung-mass", "68"),
    ("--front-tyre-stiffness", "190000"),
    ("--rear-tyre-stiffness", "230000"),
];

/// The same car as a config file writes it.
const CAR_FILE: &str = "vehicle_kind = \"half-car\"

[half_car]
body_mass = 820.0
pitch_inertia = 1300.0
a = 1.05
b = 1.55
seat_offset = 0.35

[half_car.front]
unsprung_mass = 55.0
tyre_stiffness = 190000.0

[half_car.rear]
unsprung_mass = 68.0
tyre_stiffness = 230000.0
";

/// The car of [`CAR_FLAGS`], built here from its numbers: positions x_f = a, x_r = −b.
fn the_car() -> HalfCar {
    let axle = |position, unsprung_mass, tyre_stiffness| Axle {
        position,
        unsprung_mass,
        tyre_stiffness,
    };
    HalfCar {
        body_mass: 820.0,
        pitch_inertia: 1300.0,
        axles: [axle(1.05, 55.0, 190_000.0), axle(-1.55, 68.0, 230_000.0)],
        seat_offset: 0.35,
    }
}

/// A design that differs between the axles (`--kf 18000 --kr 22500 --cf 1300 --cr 1650`).
const DESIGN_FLAGS: [&str; 8] = [
    "--kf", "18000", "--kr", "22500", "--cf", "1300", "--cr", "1650",
];

fn the_design() -> HalfCarDesign {
    let axle = |ks, damping| Design {
        ks,
        damping,
        ..Design::default()
    };
    HalfCarDesign {
        axles: [axle(18_000.0, 1_300.0), axle(22_500.0, 1_650.0)],
    }
}

const SPEEDS: [f64; 2] = [15.0, 35.0];

/// `eval --vehicle half-car --model linear --speeds 15,35 --json` with `extra`: its results.
fn half_car_eval(extra: &[&str]) -> Vec<serde_json::Value> {
    let base = [
        "eval",
        "--vehicle",
        "half-car",
        "--model",
        "linear",
        "--speeds",
        "15,35",
        "--json",
    ];
    let report = json(&ok(&[&base[..], extra].concat()));
    assert_eq!(report["vehicle"], "half-car", "{report}");
    results(&report).clone()
}

/// The library's summary of `car` with `design` at `speed` on eval's default road (the paper's
/// class A, the continuous band form, the paper's weights).
fn library(car: &HalfCar, design: &HalfCarDesign, speed: f64) -> HalfCarSummary {
    frequency_domain_summary(
        car,
        design,
        &RoadPsd::new(PsdConvention::Paper, RoadClass::A),
        &Harmonics::default(),
        speed,
        FreqSum::Continuous,
        &Weights::default(),
    )
    .expect("the library evaluates the car")
}

/// Ride frequency of axle i in closed form: (1/2π) sqrt(k k_t / ((k + k_t) m_i)) with the static
/// corner mass m_f = m_b b/L or m_r = m_b a/L.
fn ride_frequency(car: &HalfCar, design: &HalfCarDesign, axle: usize) -> f64 {
    let (a, b) = (car.axles[FRONT].position, -car.axles[REAR].position);
    let corner = car.body_mass * [b, a][axle] / (a + b);
    let (k, kt) = (design.axles[axle].ks, car.axles[axle].tyre_stiffness);
    (k * kt / ((k + kt) * corner)).sqrt() / (2.0 * PI)
}

/// Every number of eval's `results` against the library's on `car` and `design`.
fn assert_matches(results: &[serde_json::Value], car: &HalfCar, design: &HalfCarDesign) {
    assert_eq!(results.len(), SPEEDS.len());
    for (r, &v) in results.iter().zip(&SPEEDS) {
        assert_eq!(num(r, "speed"), v);
        let want = library(car, design, v);
        let close = |got: f64, want: f64, what: &str| {
            assert!(
                rel_close(got, want, SAME),
                "{what} at {v} m/s: eval {got} vs library {want}"
            )
        };
        let m = &want.summary;
        for (key, want) in [
            ("J", m.j),
            ("J1", m.j1),
            ("J2", m.j2),
            ("a_w", m.a_w),
            ("travel_rms", m.travel_rms),
            ("heave_rms", want.heave_rms),
            ("pitch_rms", want.pitch_rms),
        ] {
            close(num(r, key), want, key);
        }
        for (i, key) in [(FRONT, "kf"), (REAR, "kr")] {
            assert_eq!(num(r, key), design.axles[i].ks, "{key}");
        }
        for (i, key) in [(FRONT, "cf"), (REAR, "cr")] {
            assert_eq!(num(r, key), design.axles[i].damping, "{key}");
        }
        let axles = r["axles"].as_array().expect("axles");
        for (i, name) in [(FRONT, "front"), (REAR, "rear")] {
            let (got, want) = (&axles[i], &want.axles[i]);
            assert_eq!(got["axle"], name);
            close(num(got, "travel_rms"), want.travel_rms, "travel_rms");
            close(
                num(got, "tyre_load_rms"),
                want.tyre_load_rms,
                "tyre_load_rms",
            );
            close(
                num(got, "lift_off_fraction"),
                want.lift_off_fraction,
                "lift_off_fraction",
            );
            close(
                num(got, "ride_frequency_hz"),
                ride_frequency(car, design, i),
                "ride_frequency_hz",
            );
        }
    }
}

#[test]
fn the_default_half_car_is_the_models_default() {
    let got = half_car_eval(&[]);
    assert_matches(&got, &HalfCar::default(), &HalfCarDesign::default());
    // The default car is not symmetric (a = 1.2 m, b = 1.4 m): the rear rides higher.
    let axles = got[0]["axles"].as_array().unwrap();
    assert!(num(&axles[REAR], "ride_frequency_hz") > num(&axles[FRONT], "ride_frequency_hz"));
}

#[test]
fn every_flag_reaches_the_model() {
    let flags: Vec<&str> = CAR_FLAGS.iter().flat_map(|(f, v)| [*f, *v]).collect();
    let got = half_car_eval(&[&flags[..], &DESIGN_FLAGS].concat());
    assert_matches(&got, &the_car(), &the_design());
    // Each flag alone moves the result (none is dropped on the way): J, or for the seat a_w.
    let default = &half_car_eval(&[])[0];
    for (flag, value) in CAR_FLAGS {
        let one = &half_car_eval(&[flag, value])[0];
        let key = if flag == "--seat-offset" { "a_w" } else { "J" };
        assert!(
            one[key] != default[key],
            "{flag} {value} leaves {key} at {}",
            default[key]
        );
    }
}

#[test]
fn the_config_file_gives_the_same_car_as_the_flags() {
    let dir = Scratch::new("half_car_file");
    let cfg = dir.file("car.toml", CAR_FILE);
    // The file chooses the half car itself: no --vehicle.
    let args = [
        &["eval", "--config", s(&cfg), "--model", "linear"][..],
        &["--speeds", "15,35", "--json"],
        &DESIGN_FLAGS,
    ]
    .concat();
    let by_file = json(&ok(&args));
    assert_matches(results(&by_file), &the_car(), &the_design());
    let flags: Vec<&str> = CAR_FLAGS.iter().flat_map(|(f, v)| [*f, *v]).collect();
    let by_flags = half_car_eval(&[&flags[..], &DESIGN_FLAGS].concat());
    assert_eq!(results(&by_file), &by_flags);
    // A flag overrides the file.
    let over = dir.file("over.toml", &CAR_FILE.replace("820.0", "500.0"));
    let args = [
        &["--config", s(&over), "--body-mass", "820"][..],
        &DESIGN_FLAGS,
    ]
    .concat();
    assert_eq!(half_car_eval(&args), by_flags);
}

#[test]
fn a_partial_table_keeps_the_default_car_elsewhere() {
    let dir = Scratch::new("half_car_partial");
    let cfg = dir.file(
        "rear.toml",
        "vehicle_kind = \"half-car\"\n[half_car]\nb = 1.6\n[half_car.rear]\ntyre_stiffness = 240000.0\n",
    );
    let got = half_car_eval(&["--config", s(&cfg)]);
    let mut car = HalfCar::default();
    car.axles[REAR].position = -1.6;
    car.axles[REAR].tyre_stiffness = 240_000.0;
    assert_matches(&got, &car, &HalfCarDesign::default());
}

#[test]
fn the_cars_damping_is_both_axles_default() {
    let got = half_car_eval(&["--c", "2000", "--cr", "900"]);
    let mut design = HalfCarDesign::default();
    design.axles[FRONT].damping = 2_000.0;
    design.axles[REAR].damping = 900.0;
    assert_matches(&got, &HalfCar::default(), &design);
}

#[test]
fn the_commented_example_of_config_default_runs_the_default_half_car() {
    let text = ok(&["config", "--default"]);
    let example = text
        .split_once("# vehicle_kind")
        .map(|(_, rest)| format!("# vehicle_kind{rest}"))
        .expect("config --default shows the half car");
    let uncommented: String = (example.lines())
        .map(|l| l.trim_start_matches('#').trim_start().to_string() + "\n")
        .collect();
    let dir = Scratch::new("half_car_example");
    let cfg = dir.file("example.toml", &uncommented);
    let args = [
        "eval",
        "--config",
        s(&cfg),
        "--model",
        "linear",
        "--speeds",
        "15,35",
        "--json",
    ];
    assert_matches(
        results(&json(&ok(&args))),
        &HalfCar::default(),
        &HalfCarDesign::default(),
    );
}

/// `eval --model linear` (the quarter car) with `extra`.
fn quarter(extra: &[&str]) -> Vec<String> {
    let base = ["eval", "--model", "linear", "--speeds", "20"];
    [&base[..], extra]
        .concat()
        .into_iter()
        .map(String::from)
        .collect()
}

/// `eval --vehicle half-car --model linear` with `extra`.
fn half(extra: &[&str]) -> Vec<String> {
    quarter(&[&["--vehicle", "half-car"][..], extra].concat())
}

fn refused(args: Vec<String>, needles: &[&str]) {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    usage_error(&args, needles);
}

#[test]
fn half_car_settings_are_refused_with_the_quarter_car() {
    for (flag, value) in CAR_FLAGS {
        refused(quarter(&[flag, value]), &[&flag[2..], value, "half car"]);
    }
    for flag in ["--kf", "--kr", "--cf", "--cr"] {
        refused(
            quarter(&[flag, "17000"]),
            &[&flag[2..], "17000", "half car"],
        );
    }
    // A file's [half_car] with the quarter car, named as the file writes it.
    let dir = Scratch::new("half_car_refused");
    for (table, key, value) in [
        ("[half_car]", "body_mass", "800.0"),
        ("[half_car]", "a", "1.0"),
        ("[half_car.rear]", "tyre_stiffness", "250000.0"),
    ] {
        let cfg = dir.file("q.toml", &format!("{table}\n{key} = {value}\n"));
        refused(
            quarter(&["--config", s(&cfg)]),
            &[&format!("{table} {key}"), value.trim_end_matches(".0")],
        );
    }
    // An explicit --vehicle quarter-car overrides the file's half car, and refuses its table.
    let cfg = dir.file("h.toml", CAR_FILE);
    refused(
        quarter(&["--config", s(&cfg), "--vehicle", "quarter-car"]),
        &["[half_car] body_mass", "820"],
    );
}

#[test]
fn quarter_car_settings_are_refused_with_the_half_car() {
    for flag in ["--sprung-mass", "--unsprung-mass", "--tyre-stiffness"] {
        refused(half(&[flag, "300"]), &[&flag[2..], "300", "quarter car"]);
    }
    refused(half(&["--ks", "20000"]), &["ks", "20000", "--kf"]);
    let dir = Scratch::new("quarter_car_refused");
    let cfg = dir.file("s.toml", "[vehicle]\nsprung_mass = 400.0\n");
    refused(
        half(&["--config", s(&cfg)]),
        &["[vehicle] sprung_mass", "400", "quarter car"],
    );
    // The MR model's design flags mean nothing to the linear half car.
    refused(half(&["--damper-scale", "2"]), &["damper-scale"]);
}

#[test]
fn bad_half_car_values_are_named() {
    for (flag, value, name) in [
        ("--body-mass", "-750", "body_mass"),
        ("--pitch-inertia", "0", "pitch_inertia"),
        ("--pitch-inertia", "NaN", "pitch_inertia"),
        ("--front-distance", "0", "a (from G forward"),
        ("--rear-distance", "-1.4", "b (from G back"),
        ("--front-unsprung-mass", "-60", "front unsprung_mass"),
        ("--rear-tyre-stiffness", "inf", "rear tyre_stiffness"),
        ("--seat-offset", "NaN", "seat_offset"),
        ("--kr", "-16000", "rear ks"),
        ("--cf", "NaN", "front c"),
    ] {
        refused(half(&[flag, value]), &[name, value]);
    }
    // b written as a signed position is refused, not read as a car with both axles ahead.
    let dir = Scratch::new("half_car_bad_file");
    let cfg = dir.file(
        "b.toml",
        "vehicle_kind = \"half-car\"\n[half_car]\nb = -1.4\n",
    );
    refused(
        quarter(&["--config", s(&cfg)]),
        &["b (from G back", "-1.4", "> 0"],
    );
    let cfg = dir.file(
        "k.toml",
        "vehicle_kind = \"half-car\"\n[half_car]\nwheelbase = 2.6\n",
    );
    refused(quarter(&["--config", s(&cfg)]), &["wheelbase", "a", "b"]);
}

/// eval runs the half car in the time domain (the MR model's default): at DI = 1 its front axle
/// is the quarter car of the front corner mass m_f on the same roads, which eval of that quarter
/// car gives: the axle's m_f RMS(z̈_bf), RMS tyre load and travel are the quarter car's J1, J2
/// and travel, to 1e-12 in f64, for the paper's damper and for Spencer's under skyhook.
#[test]
fn eval_runs_the_half_car_in_the_time_domain() {
    let car = HalfCar::default();
    let decoupled = format!("{:?}", car.body_mass * car.a() * car.b());
    let m_front = format!("{:?}", car.corner_masses()[FRONT]);
    for law in [None, Some("skyhook")] {
        let control: Vec<&str> = law.map_or(vec![], |l| vec!["--control", l]);
        let common = [
            &["eval", "--model", "mr", "--precision", "f64"][..],
            &["--speeds", "15,35", "--length", "40", "--json"],
            &control,
        ]
        .concat();
        let half = json(&ok(&[
            &common[..],
            &["--vehicle", "half-car", "--pitch-inertia", &decoupled],
            &["--kf", "18000", "--kr", "22500"],
        ]
        .concat()));
        assert_eq!(half["backend"], "cpu", "{half}");
        let quarter = json(&ok(&[
            &common[..],
            &["--sprung-mass", &m_front, "--ks", "18000"],
        ]
        .concat()));
        for (h, q) in results(&half).iter().zip(results(&quarter)) {
            let front = &h["axles"][FRONT];
            for (got, want) in [
                (num(front, "body_force_rms"), num(q, "J1")),
                (num(front, "tyre_load_rms"), num(q, "J2")),
                (num(front, "travel_rms"), num(q, "travel_rms")),
            ] {
                assert!(
                    rel_close(got, want, 1e-12),
                    "{law:?} at {}: half car's front {got} vs quarter car {want}",
                    num(h, "speed")
                );
            }
            assert!(num(h, "J") > 0.0 && num(h, "pitch_rms") > 0.0);
        }
    }
}

#[test]
fn the_quarter_car_is_unchanged() {
    let args = ["eval", "--model", "linear", "--speeds", "10,25", "--json"];
    let default = ok(&args);
    let named = ok(&[&args[..], &["--vehicle", "quarter-car"]].concat());
    assert_eq!(default, named, "--vehicle quarter-car is the default");
    let report = json(&default);
    assert!(report.get("vehicle").is_none(), "{report}");
    // The quarter car's J is the library's quarter car's.
    for (r, v) in results(&report).iter().zip([10.0, 25.0]) {
        let want = suspgpu::model::frequency::frequency_domain_summary(
            &suspgpu::model::QuarterCar::default(),
            &Design::default(),
            &RoadPsd::new(PsdConvention::Paper, RoadClass::A),
            &Harmonics::default(),
            v,
            FreqSum::Continuous,
            &Weights::default(),
        )
        .unwrap();
        assert!(rel_close(num(r, "J"), want.j, SAME), "{r}");
    }
    // Its configuration is written as before: no vehicle kind, no [half_car].
    let bare = ok(&["config"]);
    assert!(
        !bare.contains("vehicle_kind") && !bare.contains("[half_car"),
        "{bare}"
    );
}

#[test]
fn a_design_table_gives_each_designs_eval() {
    let dir = Scratch::new("half_car_table");
    // The second row takes the car's damping (--c) at both axles.
    let table = dir.file(
        "designs.csv",
        "kf,kr,cf,cr\n18000,22500,1300,1650\n# a comment\n16000,16000,,\n",
    );
    let args = [
        "eval",
        "--vehicle",
        "half-car",
        "--model",
        "linear",
        "--speeds",
        "15,35",
        "--c",
        "1500",
        "--designs",
        s(&table),
        "--format",
        "jsonl",
    ];
    let rows: Vec<serde_json::Value> = ok(&args).lines().map(json).collect();
    assert_eq!(rows.len(), 4, "{rows:?}");
    let mut classic = HalfCarDesign::default();
    classic.axles.iter_mut().for_each(|d| d.damping = 1_500.0);
    for (row, (design, index)) in rows.chunks(2).zip([(the_design(), 0), (classic, 1)]) {
        let one = half_car_eval(&[
            "--c",
            "1500",
            "--kf",
            &design.axles[FRONT].ks.to_string(),
            "--kr",
            &design.axles[REAR].ks.to_string(),
            "--cf",
            &design.axles[FRONT].damping.to_string(),
            "--cr",
            &design.axles[REAR].damping.to_string(),
        ]);
        for (r, (e, &v)) in row.iter().zip(one.iter().zip(&SPEEDS)) {
            assert_eq!(num(r, "design"), index as f64);
            assert_eq!(num(r, "speed_m_s"), v);
            assert_eq!(num(r, "cr_N_s_m"), design.axles[REAR].damping);
            // The same numbers as eval of the one design, bit for bit, and the library's.
            assert_eq!(num(r, "J_N"), num(e, "J"), "{r}\n{e}");
            assert_eq!(num(r, "pitch_rms_rad_s2"), num(e, "pitch_rms"));
            let rear = &e["axles"][REAR];
            assert_eq!(num(r, "travel_rms_rear_m"), num(rear, "travel_rms"));
            assert_eq!(
                num(r, "ride_frequency_rear_hz"),
                num(rear, "ride_frequency_hz")
            );
            let want = library(&HalfCar::default(), &design, v).summary.j;
            assert!(rel_close(num(r, "J_N"), want, SAME), "{r} vs {want}");
        }
    }
}

#[test]
fn a_bad_design_table_is_named() {
    let dir = Scratch::new("half_car_bad_table");
    let half = |name: &str, text: &str| {
        let file = dir.file(name, text);
        let args = [
            "eval",
            "--vehicle",
            "half-car",
            "--model",
            "linear",
            "--designs",
            s(&file),
        ];
        args.map(String::from).to_vec()
    };
    refused(
        half("k.csv", "kf,kr\n16000,16000\n16000,-5\n"),
        &["k.csv:3", "column kr", "-5", "> 0"],
    );
    refused(
        half("c.csv", "kf,kr,cf\n16000,16000,NaN\n"),
        &["column cf", "NaN"],
    );
    refused(half("ks.csv", "ks\n16000\n"), &["ks", "kf"]);
    // The quarter car reads no axle columns; the linear model no MR damper scale.
    let file = dir.file("q.csv", "kf,kr\n16000,16000\n");
    refused(quarter(&["--designs", s(&file)]), &["kf"]);
    refused(
        half("m.csv", "kf,kr,damper_scale_front\n16000,16000,2\n"),
        &[
            "m.csv:2",
            "column damper_scale_front",
            "scales the MR damper",
        ],
    );
}
