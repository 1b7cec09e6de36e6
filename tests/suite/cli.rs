//! End-to-end tests of the `suspgpu` binary: exit statuses, JSON and table output, and the error
//! messages for bad input (one `error:` line that names the bad value and what is allowed, nothing
//! on stdout, no panic).
//!
//! Every time-domain command is run with `--backend cpu` and a tiny workload so that the suite
//! needs no GPU and stays fast on 2 cores.

use crate::common::cli::*;
use std::process::Stdio;

// ---------------------------------------------------------------------------------------------
// 1. Frequency-domain eval, JSON.

#[test]
fn eval_linear_freq_json() {
    let stdout = ok(&[
        "eval", "--model", "linear", "--method", "freq", "--ks", "16000", "--speeds", "10:40",
        "--json",
    ]);
    let v = json(&stdout);
    assert_eq!(v["model"], "linear", "{v}");
    assert!(v["backend"].is_string(), "{v}");
    let rs = results(&v);
    assert_eq!(rs.len(), 7, "{v}");
    for (i, r) in rs.iter().enumerate() {
        for key in [
            "speed",
            "ks",
            "J",
            "J1",
            "J2",
            "travel_rms",
            "lift_off_fraction",
            "dt",
            "steps",
            "realisations",
        ] {
            assert!(r.get(key).is_some(), "result {i} lacks {key:?}: {r}");
        }
        assert_eq!(num(r, "speed"), 10.0 + 5.0 * i as f64, "{r}");
        assert_eq!(num(r, "ks"), 16000.0, "{r}");
        let (j, j1, j2) = (num(r, "J"), num(r, "J1"), num(r, "J2"));
        assert!(j.is_finite() && j > 0.0 && j1 > 0.0 && j2 > 0.0, "{r}");
        assert!(
            rel_close(j, 0.15 * j1 + 0.85 * j2, 1e-12),
            "J != 0.15 J1 + 0.85 J2: {r}"
        );
        assert!(num(r, "travel_rms") > 0.0, "{r}");
        let lift = num(r, "lift_off_fraction");
        assert!((0.0..=1.0).contains(&lift), "{r}");
        assert!(r["realisations"].is_array(), "{r}");
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Time-domain eval of the MR model, JSON, seeded.

fn mr_eval(seed: &str) -> String {
    ok(&[
        "eval",
        "--model",
        "mr",
        "--speeds",
        "10,20",
        "--roads",
        "2",
        "--seed",
        seed,
        "--length",
        "20",
        "--backend",
        "cpu",
        "--json",
    ])
}

#[test]
fn eval_mr_time_json_is_consistent_and_seeded() {
    let first = mr_eval("1");
    let v = json(&first);
    assert_eq!(v["model"], "mr", "{v}");
    assert_eq!(v["backend"], "cpu", "{v}");
    let rs = results(&v);
    assert_eq!(rs.len(), 2, "{v}");
    for (r, speed) in rs.iter().zip([10.0, 20.0]) {
        assert_eq!(num(r, "speed"), speed, "{r}");
        assert!(num(r, "dt") > 0.0, "{r}");
        assert!(num(r, "steps") > 0.0, "{r}");
        let reals = r["realisations"].as_array().expect("realisations array");
        assert_eq!(reals.len(), 2, "{r}");
        let n = reals.len() as f64;
        let m1 = reals.iter().map(|x| num(x, "J1")).sum::<f64>() / n;
        let m2 = reals.iter().map(|x| num(x, "J2")).sum::<f64>() / n;
        assert!(m1 > 0.0 && m2 > 0.0, "{r}");
        assert!(rel_close(num(r, "J1"), m1, 1e-9), "J1 != mean(J1): {r}");
        assert!(rel_close(num(r, "J2"), m2, 1e-9), "J2 != mean(J2): {r}");
        assert!(
            rel_close(num(r, "J"), 0.15 * m1 + 0.85 * m2, 1e-9),
            "J != 0.15 mean(J1) + 0.85 mean(J2): {r}"
        );
    }
    // Seeded: the same run gives the same bytes; another seed gives other roads.
    assert_eq!(first, mr_eval("1"), "two runs with --seed 1 differ");
    let other = json(&mr_eval("2"));
    let j = |v: &serde_json::Value| results(v).iter().map(|r| num(r, "J")).collect::<Vec<_>>();
    assert_ne!(j(&v), j(&other), "--seed 2 gave the same J as --seed 1");
}

// ---------------------------------------------------------------------------------------------
// 3. Readable table.

fn assert_table(stdout: &str, speeds: &[f64]) {
    let lines: Vec<&str> = stdout.lines().collect();
    let header = lines
        .iter()
        .position(|l| l.contains("v [m/s]"))
        .unwrap_or_else(|| panic!("no header line with units:\n{stdout}"));
    for unit in ["v [m/s]", "ks [N/m]", "J [N]", "J1 [N]", "J2 [N]", "dt [s]"] {
        assert!(
            lines[header].contains(unit),
            "header lacks {unit:?}:\n{stdout}"
        );
    }
    // Data rows start with the speed; footer lines (preload, accuracy) do not.
    let rows: Vec<&str> = lines[header + 1..]
        .iter()
        .copied()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|t| t.parse::<f64>().is_ok())
        })
        .collect();
    assert_eq!(rows.len(), speeds.len(), "one line per speed:\n{stdout}");
    for (row, v) in rows.iter().zip(speeds) {
        let first: f64 = row
            .split_whitespace()
            .next()
            .and_then(|t| t.parse().ok())
            .unwrap_or_else(|| panic!("row does not start with a speed: {row:?}"));
        assert_eq!(first, *v, "{stdout}");
    }
}

#[test]
fn eval_table_freq_has_units_and_one_line_per_speed() {
    let stdout = ok(&["eval", "--model", "linear", "--speeds", "10:40"]);
    assert_table(&stdout, &[10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]);
}

#[test]
fn eval_table_time_has_units_and_one_line_per_speed() {
    let stdout = ok(&eval_args(&["--model", "mr", "--speeds", "10,20"]));
    assert_table(&stdout, &[10.0, 20.0]);
}

// ---------------------------------------------------------------------------------------------
// 4. Bad input: exit 2, one `error:` line naming the value and what is allowed.

macro_rules! bad_eval {
    ($(#[$m:meta])* $name:ident, [$($arg:expr),*], [$($needle:expr),*]) => {
        $(#[$m])*
        #[test]
        fn $name() {
            usage_error(&eval_args(&[$($arg),*]), &[$($needle),*]);
        }
    };
}

bad_eval!(
    bad_sprung_mass_zero,
    ["--sprung-mass", "0"],
    ["sprung_mass", "0", "> 0 kg"]
);
bad_eval!(
    bad_sprung_mass_negative_eq,
    ["--sprung-mass=-5"],
    ["sprung_mass", "-5", "> 0 kg"]
);
bad_eval!(
    bad_sprung_mass_negative,
    ["--sprung-mass", "-5"],
    ["sprung_mass", "-5", "> 0"]
);
bad_eval!(
    bad_unsprung_mass_nan,
    ["--unsprung-mass", "nan"],
    ["unsprung_mass", "NaN", "finite"]
);
bad_eval!(bad_speeds_zero, ["--speeds", "0"], ["speeds", "'0'", "> 0"]);
bad_eval!(
    bad_speeds_negative_range_eq,
    ["--speeds=-10:40"],
    ["speeds", "-10:40", "> 0"]
);
bad_eval!(
    bad_speeds_negative_range,
    ["--speeds", "-10:40"],
    ["speeds", "-10:40", "> 0"]
);
bad_eval!(
    bad_speeds_reversed,
    ["--speeds", "40:10"],
    ["speeds", "40:10", "end must not be below start"]
);
bad_eval!(
    bad_speeds_text,
    ["--speeds", "abc"],
    ["speeds", "abc", "> 0"]
);
bad_eval!(
    bad_speeds_zero_step,
    ["--speeds", "10:40:0"],
    ["speeds", "10:40:0", "> 0"]
);
bad_eval!(
    bad_speeds_empty_item,
    ["--speeds", "10,,20"],
    ["speeds", "10,,20"]
);
bad_eval!(
    bad_speeds_too_many,
    ["--speeds", "1:1e18"],
    ["speeds", "1:1e18", "10000"]
);
bad_eval!(
    bad_speeds_count_overflow,
    ["--speeds", "1:1e20"],
    ["speeds", "1:1e20", "10000"]
);
bad_eval!(bad_class_unknown, ["--class", "Z"], ["Z", "A, B, C"]);
bad_eval!(
    bad_roads_zero,
    ["--roads", "0"],
    ["roads", "0", "between 1 and"]
);
bad_eval!(bad_dt_zero, ["--dt", "0"], ["dt", "0", "> 0 s"]);
bad_eval!(
    bad_dt_negative_eq,
    ["--dt=-1e-3"],
    ["dt", "-0.001", "> 0 s"]
);
bad_eval!(bad_dt_negative, ["--dt", "-1e-3"], ["dt", "> 0"]);
bad_eval!(bad_length_zero, ["--length", "0"], ["length", "0", "> 0 m"]);
bad_eval!(
    bad_length_nan,
    ["--length", "nan"],
    ["length", "NaN", "> 0 m"]
);
bad_eval!(
    bad_warmup_negative_eq,
    ["--warmup=-1"],
    ["warm-up", "-1", ">= 0"]
);
bad_eval!(bad_ks_zero, ["--ks", "0"], ["ks", "0", "> 0 N/m"]);
bad_eval!(bad_ks_inf, ["--ks", "inf"], ["ks", "inf", "finite"]);
bad_eval!(
    bad_weights_three,
    ["--weights", "1,2,3"],
    ["weights", "1,2,3", "w1,w2"]
);
bad_eval!(
    bad_weights_both_zero,
    ["--weights", "0,0"],
    ["weights", "0,0", "> 0"]
);
bad_eval!(
    bad_weights_negative_eq,
    ["--weights=-1,1"],
    ["w1", "-1", ">= 0"]
);
bad_eval!(bad_weights_negative, ["--weights", "-1,1"], ["-1", ">= 0"]);
bad_eval!(
    bad_mr_with_freq,
    ["--model", "mr", "--method", "freq"],
    ["freq", "linear model only"]
);
bad_eval!(
    bad_damper_scale_zero,
    ["--damper-scale", "0"],
    ["damper_scale", "0", "> 0"]
);
bad_eval!(
    bad_harmonics_zero,
    ["--harmonics", "0"],
    ["harmonics", "0", "between 1 and"]
);
bad_eval!(
    bad_tyre_stiffness_zero,
    ["--tyre-stiffness", "0"],
    ["tyre_stiffness", "0", "> 0 N/m"]
);

#[test]
fn class_is_case_insensitive() {
    ok(&[
        "eval", "--model", "linear", "--class", "c", "--speeds", "20",
    ]);
}

/// Only a study spans several road classes; a list elsewhere, or one the study cannot mean, is
/// a usage error naming why.
#[test]
fn class_lists_outside_a_study_are_refused() {
    usage_error(
        &eval_args(&["--model", "linear", "--class", "A,B"]),
        &["class", "only `suspgpu run`"],
    );
    usage_error(
        &["run", "--class", "A,B", "--psd-s0", "1e-5", "-q"],
        &["class", "A,B", "custom PSD"],
    );
    usage_error(&["run", "--class", "A,B,a", "-q"], &["names a class twice"]);
}

/// A study over classes writes a class column and its files read back: `plot` redraws the
/// figures from results.json, with one k_s* curve per class.
#[test]
fn study_over_classes_writes_a_class_column_that_plot_reads() {
    let dir = Scratch::new("classes");
    let out = dir.path("run");
    ok(&[
        "run",
        "--model",
        "linear",
        "--class",
        "A,C",
        "--speeds",
        "10,20",
        "-q",
        "-o",
        s(&out),
    ]);
    let schedule = std::fs::read_to_string(out.join("schedule.csv")).unwrap();
    let classes: Vec<&str> = schedule
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap())
        .collect();
    assert_eq!(classes, ["A", "A", "C", "C"], "{schedule}");
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(results.starts_with("model,objective,class,speed_m_s,"));
    std::fs::remove_file(out.join("ks_opt.svg")).unwrap();
    ok(&["plot", s(&out)]);
    let svg = std::fs::read_to_string(out.join("ks_opt.svg")).unwrap();
    for class in ["class A", "class C"] {
        assert!(
            svg.contains(&format!("k_s*, linear mixed, {class} (freq)")),
            "{class}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 5. CSV errors.

fn bad_road_file(flag: &str, test: &str, contents: &str, needles: &[&str]) {
    let dir = Scratch::new(test);
    let file = dir.file("road.csv", contents);
    let mut all = vec![s(&file)];
    all.extend_from_slice(needles);
    usage_error(&eval_args(&[flag, s(&file)]), &all);
}

#[test]
fn phases_malformed_number_names_file_and_line() {
    bad_road_file(
        "--road-phases",
        "phases_malformed",
        "0.1,0.2,0.3\n0.4,0.5,0.6\n0.7,x.y,0.9\n",
        &[":3:", "x.y", "not a finite number"],
    );
}

#[test]
fn phases_ragged_rows_name_line_and_both_counts() {
    bad_road_file(
        "--road-phases",
        "phases_ragged",
        "0.1,0.2,0.3\n0.4,0.5\n",
        &[":2:", "2 phases", "first row has 3"],
    );
}

#[test]
fn phases_empty_file() {
    bad_road_file("--road-phases", "phases_empty", "", &["empty"]);
}

#[test]
fn profile_empty() {
    bad_road_file(
        "--road-profile",
        "profile_empty",
        "x_m,z_m\n",
        &["at least 2 points", "found 0"],
    );
}

#[test]
fn profile_non_increasing_x_names_line() {
    bad_road_file(
        "--road-profile",
        "profile_nonincreasing",
        "x_m,z_m\n0,0\n0.02,0\n0.01,0\n",
        &[":4:", "0.01", "increase"],
    );
}

#[test]
fn profile_gap_over_5_cm_names_line() {
    bad_road_file(
        "--road-profile",
        "profile_gap",
        "0,0\n0.02,0\n0.2,0\n",
        &[":3:", "0.2", "0.05 m"],
    );
}

#[test]
fn profile_wrong_column_count() {
    bad_road_file(
        "--road-profile",
        "profile_columns",
        "0,0\n0.02,0,1\n",
        &[":2:", "2 columns", "found 3"],
    );
}

#[test]
fn road_files_missing_name_the_path() {
    let dir = Scratch::new("missing_files");
    let missing = dir.path("does-not-exist.csv");
    for flag in ["--road-phases", "--road-profile"] {
        usage_error(&eval_args(&[flag, s(&missing)]), &[s(&missing)]);
    }
}

// ---------------------------------------------------------------------------------------------
// 6. Valid road files.

fn profile_30m() -> String {
    let mut t = String::from("x_m,z_m\n");
    for i in 0..=1500 {
        let x = i as f64 * 0.02;
        t.push_str(&format!("{x:.2},{}\n", 0.01 * x.sin()));
    }
    t
}

fn realisation_counts(stdout: &str) -> Vec<usize> {
    results(&json(stdout))
        .iter()
        .map(|r| r["realisations"].as_array().expect("realisations").len())
        .collect()
}

#[test]
fn phases_file_runs_with_its_realisations() {
    let dir = Scratch::new("phases_ok");
    let file = dir.file("phases.csv", "0.1,0.2,0.3,0.4,0.5\n1,2,3,4,5\n");
    let stdout = ok(&eval_args(&["--road-phases", s(&file), "--json"]));
    assert_eq!(realisation_counts(&stdout), vec![2]);
}

#[test]
fn profile_file_runs_as_one_realisation() {
    let dir = Scratch::new("profile_ok");
    let file = dir.file("profile.csv", &profile_30m());
    let stdout = ok(&eval_args(&["--road-profile", s(&file), "--json"]));
    assert_eq!(realisation_counts(&stdout), vec![1]);
    let v = json(&stdout);
    let r = &results(&v)[0];
    assert!(num(r, "J").is_finite() && num(r, "J") > 0.0, "{r}");
}

#[test]
fn profile_shorter_than_length_is_refused() {
    let dir = Scratch::new("profile_short");
    let file = dir.file("profile.csv", &profile_30m());
    usage_error(
        &eval_args(&["--road-profile", s(&file), "--length", "40"]),
        &["40", "30.000 m"],
    );
}

#[test]
fn phases_and_profile_together_are_refused() {
    let dir = Scratch::new("phases_and_profile");
    let phases = dir.file("phases.csv", "0.1,0.2\n");
    let profile = dir.file("profile.csv", &profile_30m());
    usage_error(
        &eval_args(&["--road-phases", s(&phases), "--road-profile", s(&profile)]),
        &["--road-phases", "--road-profile", "not both"],
    );
}

// ---------------------------------------------------------------------------------------------
// 7. Configuration files.

#[test]
fn default_config_round_trips() {
    let dir = Scratch::new("config_default");
    for (name, args) in [
        ("commented.toml", &["config", "--default"][..]),
        ("bare.toml", &["config"][..]),
    ] {
        let toml = ok(args);
        assert!(toml.contains("[vehicle]"), "{toml}");
        let file = dir.file(name, &toml);
        ok(&["eval", "--config", s(&file), "--model", "linear"]);
    }
}

#[test]
fn config_unknown_key_names_key_and_file() {
    let dir = Scratch::new("config_unknown");
    let file = dir.file("c.toml", "[vehicle]\nsprung_mas = 300\n");
    usage_error(
        &["eval", "--config", s(&file), "--model", "linear"],
        &[s(&file), "sprung_mas"],
    );
}

#[test]
fn config_missing_file_names_path() {
    let dir = Scratch::new("config_missing");
    let file = dir.path("nope.toml");
    usage_error(
        &["eval", "--config", s(&file), "--model", "linear"],
        &[s(&file)],
    );
}

#[test]
fn run_config_population_zero_is_refused() {
    let dir = Scratch::new("config_population");
    let file = dir.file("c.toml", "[search.ga]\npopulation = 0\n");
    let out = dir.path("out");
    usage_error(
        &[
            "run",
            "--config",
            s(&file),
            "--model",
            "linear",
            "--quiet",
            "--out",
            s(&out),
        ],
        &["population", "0"],
    );
    assert!(!out.exists(), "the output folder was created");
}

#[test]
fn run_reversed_ks_bounds_are_refused() {
    let dir = Scratch::new("ks_bounds");
    let out = dir.path("out");
    usage_error(
        &[
            "run",
            "--model",
            "linear",
            "--quiet",
            "--out",
            s(&out),
            "--ks-bounds",
            "60000:4000",
        ],
        &["ks bounds", "60000", "4000", "min < max"],
    );
    assert!(!out.exists(), "the output folder was created");
}

// ---------------------------------------------------------------------------------------------
// 8. Clap's own consistency check.

#[test]
fn clap_debug_assert() {
    use clap::CommandFactory;
    suspgpu::cli::Cli::command().debug_assert();
}

#[test]
fn help_and_version() {
    assert!(ok(&["--help"]).contains("eval"));
    assert!(ok(&["eval", "--help"]).contains("--speeds"));
    assert!(ok(&["--version"]).contains(env!("CARGO_PKG_VERSION")));
}

// ---------------------------------------------------------------------------------------------
// 9. Benchmark.

#[test]
fn bench_tiny_json() {
    let v = json(&ok(&["bench", "--scale", "1", "--json", "--dt", "1e-2"]));
    for key in ["traj_steps_per_s", "wall_s", "trajectories", "steps"] {
        assert!(num(&v, key) > 0.0, "{key} not > 0: {v}");
    }
    for key in ["backend", "adapter"] {
        assert!(v[key].is_string(), "{key} not a string: {v}");
    }
}

#[test]
fn bench_bad_dt_and_scale() {
    usage_error(
        &["bench", "--scale", "1", "--json", "--dt", "0"],
        &["dt", "0", "> 0"],
    );
    usage_error(
        &["bench", "--scale", "0", "--json", "--dt", "1e-2"],
        &["scale", "0"],
    );
}

// ---------------------------------------------------------------------------------------------
// Robustness.

/// `suspgpu eval ... | head -1`: a closed stdout must not make the tool panic.
#[test]
fn closed_stdout_does_not_panic() {
    let args = eval_args(&["--model", "mr", "--json"]);
    let mut child = cmd(&args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn suspgpu");
    drop(child.stdout.take()); // close the reading end before the tool prints
    let out = child.wait_with_output().expect("wait for suspgpu");
    let stderr = text(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "{stderr}");
}
