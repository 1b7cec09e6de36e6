//! What is recorded is what ran: results.json's configuration is the one the study used, a
//! setting the chosen configuration does not use is refused (exit 2, naming it), a list that
//! names an entry twice is refused, and `eval` runs a law's settings as given.

use crate::common::cli::*;

/// A short study into `out`: the linear model in the frequency domain at 20 m/s unless `extra`
/// sets the model or the speeds.
fn study<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["run", "--backend", "cpu", "--quiet", "--out", out];
    for (flag, value) in [("--model", "linear"), ("--speeds", "20")] {
        if !extra.contains(&flag) {
            args.extend_from_slice(&[flag, value]);
        }
    }
    args.extend_from_slice(&[
        "--population",
        "6",
        "--generations",
        "2",
        "--bootstrap",
        "0",
    ]);
    args.extend_from_slice(extra);
    args
}

#[test]
fn results_json_records_the_weights_the_study_ran() {
    let dir = Scratch::new("recorded-weights");
    let out = dir.path("out");
    ok(&study(s(&out), &["--weights", "0.5,0.5"]));
    let v = json(&std::fs::read_to_string(out.join("results.json")).expect("results.json"));
    let w = &v["config"]["weights"];
    assert_eq!(
        (num(w, "comfort"), num(w, "road_holding")),
        (0.5, 0.5),
        "{w}"
    );
    assert_eq!(v["config"]["study"]["objective"], "custom");
    let run = &v["runs"][0];
    assert_eq!(
        &run["weights"], w,
        "the run's weights are the configuration's"
    );
    let opt = &run["speeds"][0]["opt"];
    let (j, j1, j2) = (num(opt, "J"), num(opt, "J1"), num(opt, "J2"));
    assert!(rel_close(j, 0.5 * j1 + 0.5 * j2, 1e-12), "{opt}");
    // The paper's mixed objective runs its own weights: with --weights it is a contradiction.
    let refused = dir.path("refused");
    usage_error(
        &study(
            s(&refused),
            &["--weights", "0.5,0.5", "--objective", "mixed"],
        ),
        &["weights", "0.5,0.5", "--objective mixed", "0.15,0.85"],
    );
    assert!(!refused.exists(), "the refused study made its folder");
}

#[test]
fn a_flag_the_configuration_does_not_use_is_refused() {
    let dir = Scratch::new("recorded-unused");
    let out = dir.path("out");
    let run = |extra: &[&str], needles: &[&str]| {
        usage_error(&study(s(&out), extra), needles);
        assert!(!out.exists(), "{extra:?} made the output folder");
    };
    run(&["--control", "skyhook"], &["control", "--model linear"]);
    run(&["--max-roads", "0"], &["max-roads", "--target-ci"]);
    run(&["--max-roads", "512"], &["max-roads", "--target-ci"]);
    run(&["--pareto-objectives", "J1,J2"], &["pareto-objectives"]);
    run(
        &["--control-period", "0.002"],
        &["control-period", "--control"],
    );
    run(&["--shards", "2"], &["shards", "--shard"]);
    run(
        &["--shard", "0/1", "--shards", "1"],
        &["shards", "drop --shards"],
    );
    run(
        &["--model", "mr", "--linear-method", "time"],
        &["linear-method", "--model mr"],
    );
    run(
        &["--model", "mr", "--c", "2000"],
        &["invalid c = 2000", "linear model"],
    );
    run(
        &["--optimizer", "brent", "--no-polish"],
        &["no-polish", "brent"],
    );
    let file = dir.file("max-roads.toml", "[study]\nmax_roads = 100\n");
    run(&["--config", s(&file)], &["max-roads = 100", "--target-ci"]);
    let file = dir.file("spencer.toml", "[spencer]\nv_max = 2.0\n");
    run(&["--config", s(&file)], &["spencer", "--control"]);
    for (extra, needles) in [
        (&["--control-period", "0.001"][..], &["control-period"][..]),
        (
            &["--model", "linear", "--control", "skyhook"],
            &["control", "--model linear"],
        ),
        (
            &["--model", "mr", "--c", "2000"],
            &["invalid c = 2000", "MR model's damping"],
        ),
        (
            &["--model", "linear", "--damper-scale", "2"],
            &["damper-scale", "linear model"],
        ),
        (
            &["--model", "mr", "--voltage", "1"],
            &["voltage", "passive", "--control"],
        ),
        (
            &[
                "--model",
                "mr",
                "--control",
                "skyhook-continuous",
                "--blend",
                "0.3",
            ],
            &["blend", "hybrid", "skyhook-continuous reads control_gain"],
        ),
        (
            &[
                "--model",
                "mr",
                "--control",
                "skyhook",
                "--control-gain",
                "10",
            ],
            &["control-gain", "skyhook reads no setting"],
        ),
        (
            &["--model", "mr", "--control", "passive", "--voltage", "3"],
            &["voltage", "v_max = 2.25"],
        ),
    ] {
        usage_error(&eval_args(extra), needles);
    }
    let table = dir.file("c.csv", "ks,c\n16000,2000\n");
    usage_error(
        &eval_args(&["--model", "mr", "--designs", s(&table)]),
        &[
            "c.csv:2",
            "column c",
            "the MR model's damping is the damper's",
        ],
    );
    let table = dir.file("blend.csv", "ks,blend\n16000,0.3\n");
    usage_error(
        &eval_args(&[
            "--model",
            "mr",
            "--control",
            "skyhook",
            "--designs",
            s(&table),
        ]),
        &["column blend", "hybrid"],
    );
}

#[test]
fn a_list_that_names_an_entry_twice_is_refused() {
    let dir = Scratch::new("recorded-twice");
    let out = dir.path("out");
    let many = vec!["skyhook"; 1000].join(",");
    let file = dir.file(
        "laws.toml",
        "control = [\"passive\", \"hybrid\", \"passive\"]\n",
    );
    for (extra, needles) in [
        (
            vec!["--model", "mr", "--control", "passive,skyhook,passive"],
            vec!["control", "passive twice"],
        ),
        (
            vec!["--model", "mr", "--control", &many],
            vec!["control", "skyhook twice"],
        ),
        (vec!["--config", s(&file)], vec!["passive twice"]),
        (vec!["--speeds", "10,20,10"], vec!["speeds", "10 m/s twice"]),
        (vec!["--class", "A,B,A"], vec!["class", "twice"]),
    ] {
        usage_error(&study(s(&out), &extra), &needles);
        assert!(!out.exists(), "{extra:?} made the output folder");
    }
    usage_error(
        &eval_args(&["--speeds", "20,20"]),
        &["speeds", "20 m/s twice"],
    );
}

/// `J` of `eval ... --json` at its one speed.
fn eval_j(extra: &[&str]) -> f64 {
    let args = eval_args(&[extra, &["--json"]].concat());
    num(&results(&json(&ok(&args)))[0], "J")
}

#[test]
fn eval_runs_a_laws_settings_from_flags_and_from_design_columns() {
    let hybrid = ["--model", "mr", "--control", "hybrid"];
    let default = eval_j(&hybrid);
    let set = eval_j(&[&hybrid[..], &["--control-gain", "10", "--blend", "0.3"]].concat());
    assert_ne!(set, default, "G = 10, σ = 0.3 ran as G = 50, σ = 0.5");
    let explicit = eval_j(&[&hybrid[..], &["--control-gain", "50", "--blend", "0.5"]].concat());
    assert_eq!(explicit, default, "the defaults are G = 50, σ = 0.5");
    let dir = Scratch::new("recorded-columns");
    let table = dir.file(
        "d.csv",
        "ks,control_gain,blend\n16000,10,0.3\n16000,50,0.5\n",
    );
    let csv = ok(&eval_args(
        &[&hybrid[..], &["--designs", s(&table)]].concat(),
    ));
    let mut reader = csv::Reader::from_reader(csv.as_bytes());
    let header = reader.headers().unwrap().clone();
    let at = header
        .iter()
        .position(|h| h == "J_N")
        .expect("a J_N column");
    let js: Vec<f64> = reader
        .records()
        .map(|r| r.unwrap()[at].parse().unwrap())
        .collect();
    assert!(rel_close(js[0], set, 1e-12), "{js:?} vs {set}");
    assert!(rel_close(js[1], default, 1e-12), "{js:?} vs {default}");
}

#[test]
fn eval_of_the_passive_law_ignores_the_searchs_voltage_bounds() {
    let dir = Scratch::new("recorded-vmax");
    let cfg = dir.file("v.toml", "[spencer]\nv_max = 2.0\n");
    let passive = ["--model", "mr", "--control", "passive", "--config", s(&cfg)];
    let off = eval_j(&passive);
    let on = eval_j(&[&passive[..], &["--voltage", "1.5"]].concat());
    assert_ne!(on, off, "1.5 V ran as 0 V");
    usage_error(
        &eval_args(&[&passive[..], &["--voltage", "2.1"]].concat()),
        &["voltage", "v_max = 2 V"],
    );
}

#[test]
fn a_config_files_car_damping_is_refused_where_the_model_reads_none() {
    let dir = Scratch::new("recorded-car-damping");
    let cfg = dir.file("c.toml", "[vehicle]\ndamping = 2000.0\n");
    usage_error(
        &eval_args(&["--model", "mr", "--config", s(&cfg)]),
        &["[vehicle] damping", "2000"],
    );
    let linear = eval_j(&["--model", "linear", "--config", s(&cfg)]);
    let classic = eval_j(&["--model", "linear"]);
    assert_ne!(
        linear, classic,
        "the linear model ran without the file's damping"
    );
}
