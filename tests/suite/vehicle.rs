//! The user's own vehicle in every command: the linear damping c and every MR damper parameter
//! from flags and from the config file, validated; `--road-profile` reading `road`'s own output.

use crate::common::cli::*;

/// The first result of `eval ... --json`.
fn first(args: &[&str]) -> serde_json::Value {
    results(&json(&ok(&eval_args(args))))[0].clone()
}

#[test]
fn damping_flag_equals_the_config_file_and_changes_the_result() {
    let dir = Scratch::new("damping");
    let cfg = dir.file("c.toml", "[vehicle]\ndamping = 2500.0\n");
    let base = ["--model", "linear", "--method", "time", "--json"];
    let by_flag = first(&[&base[..], &["--c", "2500"]].concat());
    let by_alias = first(&[&base[..], &["--damping", "2500"]].concat());
    let by_file = first(&[&base[..], &["--config", s(&cfg)]].concat());
    let default = first(&base);
    assert_eq!(num(&by_flag, "c"), 2500.0, "{by_flag}");
    assert_eq!(by_flag["J"], by_file["J"], "{by_flag}\n{by_file}");
    assert_eq!(by_flag["J"], by_alias["J"]);
    assert_ne!(by_flag["J"], default["J"], "c = 2500 gives the default's J");
    // The frequency domain (the independent path) sees the same c: more damping, less travel.
    let freq = |c: &str| {
        num(
            &first(&["--model", "linear", "--c", c, "--json"]),
            "travel_rms",
        )
    };
    assert!(freq("2500") < freq("1425"));
}

#[test]
fn every_damper_flag_equals_the_config_file() {
    let dir = Scratch::new("damper");
    let values = [
        ("alpha", "90000"),
        ("c0", "6000"),
        ("k0", "1500"),
        ("c1", "90000"),
        ("k1", "500"),
        ("gamma", "1500000"),
        ("beta", "2500000"),
        ("a", "150"),
        ("n", "2"),
        ("x0", "0.1"),
    ];
    let toml: String = values
        .iter()
        .map(|(k, v)| format!("{k} = {v}.0\n"))
        .collect();
    let cfg = dir.file(
        "d.toml",
        &format!("[damper]\n{}", toml.replace(".1.0", ".1")),
    );
    let flags: Vec<String> = values
        .iter()
        .flat_map(|(k, v)| [format!("--damper-{}", k.replace('_', "-")), v.to_string()])
        .collect();
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    let by_flag = first(&[&["--json"][..], &flags].concat());
    let by_file = first(&["--json", "--config", s(&cfg)]);
    let default = first(&["--json"]);
    assert_eq!(by_flag["J"], by_file["J"], "{by_flag}\n{by_file}");
    assert_ne!(by_flag["J"], default["J"]);
    // Each flag alone moves the result (none is silently ignored); n must stay 2.
    for (k, v) in values.iter().filter(|(k, _)| *k != "n" && *k != "x0") {
        let one = first(&["--json", &format!("--damper-{k}"), v]);
        assert_ne!(one["J"], default["J"], "--damper-{k} {v} has no effect");
    }
    // A flag overrides the file, also over [damper_paper].
    let paper = dir.file("p.toml", "[damper_paper]\nc0 = 60.0\n");
    let over = first(&["--json", "--config", s(&paper), "--damper-c0", "5300"]);
    assert_eq!(
        over["J"], default["J"],
        "--damper-c0 5300 is the paper's 53 N s/cm"
    );
}

#[test]
fn bad_damping_and_damper_values_are_named() {
    usage_error(
        &eval_args(&["--model", "linear", "--c", "-1"]),
        &["damping", "-1", ">= 0"],
    );
    usage_error(&eval_args(&["--damper-c0", "0"]), &["damper c0", "> 0"]);
    usage_error(
        &eval_args(&["--damper-n", "3"]),
        &["damper n", "3", "n = 2"],
    );
    usage_error(&eval_args(&["--damper-x0", "inf"]), &["damper x0", "inf"]);
    let dir = Scratch::new("bad_damping_file");
    let cfg = dir.file("c.toml", "[vehicle]\ndamping = -5.0\n");
    usage_error(&eval_args(&["--config", s(&cfg)]), &["damping", "-5"]);
    let both = dir.file("b.toml", "[damper]\nc0 = 1.0\n[damper_paper]\nc0 = 1.0\n");
    usage_error(&eval_args(&["--config", s(&both)]), &["[damper_paper]"]);
}

#[test]
fn run_uses_the_configured_damping() {
    let dir = Scratch::new("run_damping");
    let out = dir.path("out");
    ok(&[
        "run",
        "--model",
        "linear",
        "--speeds",
        "20",
        "--generations",
        "2",
        "--population",
        "6",
        "--bootstrap",
        "0",
        "--quiet",
        "--c",
        "2500",
        "--out",
        s(&out),
    ]);
    let text = std::fs::read_to_string(out.join("results.json")).expect("results.json");
    let v = json(&text);
    let speed = &v["runs"][0]["speeds"][0];
    assert_eq!(num(&speed["optimum"], "damping"), 2500.0, "{speed}");
    // The classic design drives with the same c: its J is the frequency-domain eval's.
    let classic = num(&speed["classic"], "J");
    let eval = first(&[
        "--model", "linear", "--c", "2500", "--ks", "16000", "--json",
    ]);
    assert!(
        rel_close(classic, num(&eval, "J"), 1e-12),
        "{classic} vs {eval}"
    );
}

#[test]
fn road_output_reads_back_as_a_profile() {
    let dir = Scratch::new("road_back");
    let road = dir.path("road.csv");
    ok(&[
        "road",
        "--speeds",
        "10",
        "--length",
        "30",
        "--out",
        s(&road),
    ]);
    let text = std::fs::read_to_string(&road).expect("road.csv");
    assert!(text.starts_with("t_s,x_m,z_m\n"), "{}", &text[..40]);
    // The same points without the time column.
    let xz: String = text
        .lines()
        .map(|l| l.split_once(',').expect("three columns").1.to_string() + "\n")
        .collect();
    let two = dir.file("xz.csv", &xz);
    let args = |p: &str| {
        first(&[
            "--road-profile",
            p,
            "--speeds",
            "10,20",
            "--length",
            "30",
            "--json",
        ])
    };
    let (three_cols, two_cols) = (args(s(&road)), args(s(&two)));
    assert_eq!(three_cols, two_cols);
    assert!(num(&three_cols, "J") > 0.0, "{three_cols}");
}
