//! Never a silent wrong answer (issue 23, item 1): inputs whose every trajectory must fail are
//! refused up front (exit 2) with the value, the limit and what to do; a design whose every road
//! fails is an error naming it (exit 1); a row with failed roads says so and is not resolved.

use crate::common::cli::{eval_args, run, s, text, usage_error, Scratch, BIN};
use std::io::Write;
use std::process::{Command, Stdio};
use suspgpu::study::results::SpeedOptimum;
use suspgpu::study::weighted::mark_resolved;

/// Runs `args` and expects a failure at run time: exit 1, nothing on stdout, and an `error:`
/// line holding every one of `needles`.
fn runtime_error(args: &[&str], needles: &[&str]) {
    let out = run(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?}: {}", text(&out.stdout));
    let line = err.lines().find(|l| l.starts_with("error:")).unwrap_or("");
    for n in needles {
        assert!(line.contains(n), "{args:?}: {n:?} not in {err}");
    }
}

const STABILITY: [&str; 3] = ["invalid dt", "past the stability limit", "use --dt"];

#[test]
fn eval_refuses_a_step_past_the_stability_limit() {
    for extra in [
        ["--dt", "0.5"],
        ["--dt", "1e308"],
        ["--ks", "1e308"],
        ["--damper-scale", "1e308"],
        ["--damper-scale", "1e-308"],
        ["--tyre-stiffness", "1e308"],
    ] {
        let args = eval_args(&["--speeds", "10,20", "--roads", "2", extra[0], extra[1]]);
        usage_error(
            &args,
            &["invalid dt", "past the stability limit", "at 10 m/s"],
        );
    }
    let line = usage_error(&eval_args(&["--dt", "0.5"]), &STABILITY);
    assert!(
        line.contains("5e-1 s") && line.contains("damping rate"),
        "{line}"
    );
    let line = usage_error(&eval_args(&["--ks", "1e308"]), &STABILITY);
    assert!(
        line.contains("k_s = 1e308 N/m") && line.contains("wheel-hop mode"),
        "{line}"
    );
    assert!(line.contains("--ks and --damper-scale"), "{line}");
}

/// Classic RK4 on the MR damper's w at steps it goes wrong at while staying finite (measured:
/// J1 off by 6.7e-4 and w 7.6 % past its bound on class C at 5e-5 s; J1 by 6e-4 and w 0.6 %
/// past it with a tenth of the damper's force on class A at 7e-5 s, in f64 as in f32) is
/// refused with the limit and the w mode named; a step below the limit runs.
#[test]
fn eval_refuses_rk4_where_the_bouc_wen_w_goes_wrong() {
    let rk4 = ["--model", "mr", "--integrator", "rk4", "--speeds", "10,40"];
    for extra in [
        &["--class", "C", "--dt", "5e-5"][..],
        &["--damper-scale", "0.1", "--dt", "7e-5"],
        &[
            "--damper-scale",
            "0.1",
            "--dt",
            "7e-5",
            "--precision",
            "f64",
        ],
    ] {
        let args = eval_args(&[&rk4[..], extra].concat());
        let line = usage_error(&args, &STABILITY);
        assert!(line.contains("Bouc-Wen w mode"), "{line}");
    }
    let below = eval_args(&[&rk4[..], &["--class", "C", "--dt", "2.5e-5"]].concat());
    crate::common::cli::ok(&below);
}

#[test]
fn eval_refuses_overflowing_parameters() {
    usage_error(
        &eval_args(&["--sprung-mass", "1e-308"]),
        &["past the stability limit of 0", "body mode", "overflows"],
    );
    usage_error(
        &eval_args(&["--weights", "1e308,1e308"]),
        &["weight w1", "at most 1e6"],
    );
    usage_error(
        &eval_args(&["--d-omega", "1e-308"]),
        &["road", "the road overflows", "--d-omega"],
    );
}

#[test]
fn a_design_whose_every_road_fails_is_an_error_naming_it() {
    let args = eval_args(&["--speeds", "10", "--roads", "2", "--psd-s0", "10"]);
    runtime_error(
        &args,
        &["every road (2) failed", "k_s = 1.6e4 N/m", "at 10 m/s"],
    );
}

#[test]
fn a_design_table_refuses_an_unstable_row() {
    let mut child = Command::new(BIN)
        .args([
            "eval",
            "--backend",
            "cpu",
            "--designs",
            "-",
            "--speeds",
            "10",
        ])
        .args(["--roads", "2", "--length", "20"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("suspgpu runs");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(b"ks\n1e308\n")
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        out.stdout.is_empty() && err.contains("the design table"),
        "{err}"
    );
    assert!(
        err.contains("k_s = 1e308 N/m") && err.contains("stability limit"),
        "{err}"
    );
}

/// A small MR study: `extra` on 2 roads, 2 speeds, a population of 8 for 3 generations.
fn study(dir: &Scratch, extra: &[&str]) -> Vec<String> {
    let out = dir.path("out");
    let mut args: Vec<String> = ["run", "--backend", "cpu", "--quiet", "--population", "8"]
        .into_iter()
        .chain(["--generations", "3", "--roads", "2", "--model", "mr"])
        .chain(["--speeds", "10,20", "--length", "20", "--out", s(&out)])
        .map(String::from)
        .collect();
    args.extend(extra.iter().map(|a| a.to_string()));
    args
}

#[test]
fn a_study_refuses_bounds_and_weights_that_overflow_and_fails_loudly_on_a_road_that_breaks_every_design(
) {
    let dir = Scratch::new("finite-study");
    let args = study(&dir, &["--ks-bounds", "4000:1e308"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    usage_error(
        &args,
        &[
            "past the stability limit",
            "a corner of the search bounds",
            "k_s = 1e308",
        ],
    );
    let args = study(&dir, &["--objective", "custom", "--weights", "1e308,1e308"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    usage_error(&args, &["weight w1", "at most 1e6"]);
    let args = study(&dir, &["--psd-s0", "10"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    runtime_error(&args, &["every road (2) failed", "at 10 m/s", "mr mixed"]);
    assert!(!dir.path("out").join("results.csv").exists());
}

/// A drive of `profile` with `extra`, on a schedule whose rows have k_s `ks`.
fn drive(dir: &Scratch, ks: &str, profile: &str, extra: &[&str]) -> Vec<String> {
    let schedule = dir.file(
        "schedule.csv",
        &format!("model,objective,speed_m_s,ks_n_per_m\nmr,mixed,10,{ks}\nmr,mixed,40,20000\n"),
    );
    let mut args: Vec<String> = ["drive", "--schedule", s(&schedule), "--roads", "2"]
        .into_iter()
        .chain(["--speed-profile", profile])
        .map(String::from)
        .collect();
    args.extend(extra.iter().map(|a| a.to_string()));
    args
}

#[test]
fn drive_refuses_what_would_give_inf_or_nan() {
    let dir = Scratch::new("finite-drive");
    let knots = |v: &str| {
        s(&dir.file(
            &format!("knots-{v}.csv"),
            &format!("t_s,v_m_s\n0,10\n2,{v}\n"),
        ))
        .to_string()
    };
    let (fast, slow) = (knots("1e308"), knots("1e-308"));
    for (ks, profile, extra, says) in [
        (
            "30000",
            "ramp:10:40:2",
            vec!["--actuator-tau", "1e308"],
            "at most 1e6 s",
        ),
        (
            "30000",
            "ramp:10:40:2",
            vec!["--ks-bounds", "1000:1e308"],
            "stability limit",
        ),
        (
            "30000",
            "ramp:10:1e308:2",
            vec![],
            "faster than any road vehicle",
        ),
        ("30000", "ramp:1e-308:10:2", vec![], "the car barely moves"),
        (
            "30000",
            fast.as_str(),
            vec![],
            "faster than any road vehicle",
        ),
        ("30000", slow.as_str(), vec![], "the car barely moves"),
        (
            "30000",
            "ramp:10:40:1e-300",
            vec![],
            "a drive needs at least 1 s",
        ),
        ("1e308", "ramp:10:40:2", vec![], "the schedule's rows"),
    ] {
        let args = drive(&dir, ks, profile, &extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = run(&args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {says:?} not in {err}");
    }
}

#[test]
fn road_refuses_a_psd_that_overflows() {
    let dir = Scratch::new("finite-road");
    let csv = dir.path("road.csv");
    let args = [
        "road",
        "--speeds",
        "10",
        "--psd-s0",
        "1e308",
        "--out",
        s(&csv),
    ];
    usage_error(&args, &["the road overflows", "--psd-s0"]);
    assert!(!csv.exists());
}

/// A speed whose optimum lost roads, between two that did not.
fn optimum(speed: f64, ks: f64, failed: usize) -> SpeedOptimum {
    let summary = serde_json::json!({"J": 1.0, "J1": 1.0, "J2": 1.0, "J_stderr": 0.0,
        "travel_rms": 0.0, "travel_peak": 0.0, "lift_off_fraction": 0.0, "failed": failed});
    serde_json::from_value(serde_json::json!({
        "speed": speed, "optimum": {"ks": ks, "damping": 1425.0, "damper_scale": 1.0,
            "voltage": 0.0, "control_gain": 50.0, "blend": 0.5},
        "opt": summary, "ks_classic": 16000.0, "classic": summary, "improvement_pct": 0.0,
        "improvement_stderr_pct": null, "ks_ci": [ks - 1.0, ks + 1.0], "ks_scan": ks,
        "resolved": null, "realisations": 8, "evaluations": 1, "generations": 1, "history": []
    }))
    .expect("a speed optimum")
}

#[test]
fn a_speed_with_failed_roads_is_not_resolved() {
    let mut speeds = vec![
        optimum(10.0, 30_000.0, 0),
        optimum(20.0, 20_000.0, 2),
        optimum(30.0, 10_000.0, 0),
    ];
    mark_resolved(&mut speeds);
    let resolved: Vec<Option<bool>> = speeds.iter().map(|s| s.resolved).collect();
    assert_eq!(resolved, vec![Some(true), Some(false), Some(true)]);
}
