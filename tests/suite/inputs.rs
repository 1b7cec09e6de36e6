//! Inputs with a bound, messages with a bound, and results of the previous schema: an echoed
//! input is cut, a device or an endless input is refused before it is read, numbers are written
//! in shortest form, and plot reads the results.json of the release before the schema.

use crate::common::cli::{ok, run_within, s, usage_error, Scratch, BIN};
use std::process::Command;
use std::time::{Duration, Instant};

/// A design table whose header holds a 1 MB field name: the error is one short line that
/// still says what is wrong and what is allowed.
#[test]
fn a_huge_header_name_is_cut_in_the_message() {
    let dir = Scratch::new("huge_header");
    let name = "x".repeat(1 << 20);
    let designs = dir.file("designs.csv", &format!("ks,{name}\n16000,1\n"));
    let line = usage_error(
        &["eval", "--backend", "cpu", "--designs", s(&designs)],
        &["unknown field", "bytes cut", "damper_scale"],
    );
    assert!(line.len() < 1000, "{} bytes: {}", line.len(), &line[..200]);
}

/// /dev/zero as --config, --designs or behind a checkpoint's link is refused at once (exit 2),
/// not read until memory runs out.
#[test]
fn devices_are_refused_before_they_are_read() {
    let dir = Scratch::new("devices");
    let study = dir.path("study");
    std::fs::create_dir(&study).unwrap();
    std::os::unix::fs::symlink("/dev/zero", study.join("checkpoint.json")).unwrap();
    for args in [
        vec!["run", "--config", "/dev/zero"],
        vec!["eval", "--backend", "cpu", "--designs", "/dev/zero"],
        vec!["run", "--resume", s(&study)],
    ] {
        let start = Instant::now();
        let o = run_within(Duration::from_secs(10), Command::new(BIN).args(&args));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("is a device, not a file"), "{args:?}: {err}");
        assert!(start.elapsed() < Duration::from_secs(5), "{args:?}");
    }
}

/// An input larger than its bound is refused naming the bound: a 17 MB configuration, and a
/// pipe that never ends as the design table (standard input).
#[test]
fn inputs_larger_than_their_bound_are_refused() {
    let dir = Scratch::new("large");
    let config = dir.file("big.toml", &"#\n".repeat(9 << 20));
    usage_error(
        &["run", "--config", s(&config)],
        &["above the limit of 16777216"],
    );
    let mut child = Command::new("sh")
        .args([
            "-c",
            "yes 16000 | exec \"$0\" eval --backend cpu --designs -",
            BIN,
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(start.elapsed() < Duration::from_secs(60), "still reading");
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("more than the limit of 1073741824 bytes"),
        "{err}"
    );
}

/// Numbers in messages are written in shortest form: 1e308, not 309 digits; 250, not 250.0.
#[test]
fn large_numbers_are_written_in_shortest_form() {
    let line = usage_error(
        &["run", "--target-ci", "1e308"],
        &["invalid target-ci = 1e308: must be in (0, 100] %"],
    );
    assert!(line.len() < 100, "{line}");
    usage_error(&["run", "--target-ci", "250"], &["target-ci = 250:"]);
    // The bounds as given, the gene named (it was `gene x = [NaN, 8.5]`, the log of them).
    usage_error(
        &["run", "--ks-bounds", "-1:5000"],
        &["invalid ks bounds = [-1, 5000]: must stay > 0"],
    );
    usage_error(
        &["run", "--ks-bounds", "1e308:5000"],
        &["invalid ks bounds = [1e308, 5000]: needs finite bounds with min < max"],
    );
}

/// A drive schedule's errors name the line of the row, never line 0.
#[test]
fn drive_schedule_errors_name_their_line() {
    let dir = Scratch::new("drive_lines");
    let schedule = dir.file(
        "schedule.csv",
        "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,30000\nlinear,mixed,10,19000\n",
    );
    let args = [
        "drive",
        "--schedule",
        s(&schedule),
        "--speed-profile",
        "ramp:15:25:1",
    ];
    let line = usage_error(
        &args,
        &[
            "schedule.csv:3:",
            "a second row of linear mixed at 10 m/s (line 2)",
        ],
    );
    assert!(!line.contains(":0:"), "{line}");
    std::fs::write(
        &schedule,
        "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10\n",
    )
    .unwrap();
    let line = usage_error(&args, &["schedule.csv:2:"]);
    assert!(!line.contains(":0:"), "{line}");
}

/// A short frequency-domain study's results.json.
fn study_results(dir: &Scratch) -> serde_json::Value {
    let out = dir.path("study");
    ok(&[
        "run",
        "--model",
        "linear",
        "--speeds",
        "10,20",
        "-q",
        "--out",
        s(&out),
    ]);
    let text = std::fs::read_to_string(out.join("results.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Removes the genes added to every design since schema 1 (voltage, control gain, blend).
fn strip_new_genes(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            if map.contains_key("ks") && map.contains_key("damper_scale") {
                for gene in ["voltage", "control_gain", "blend"] {
                    map.remove(gene);
                }
            }
            map.values_mut().for_each(strip_new_genes);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(strip_new_genes),
        _ => {}
    }
}

/// results.json names its schema; the previous release's file, which names none and whose
/// designs have no voltage, control gain or blend, is read by plot with their defaults, and
/// draws the same figures; a schema this release does not know is refused naming both.
#[test]
fn plot_reads_the_previous_schema_and_refuses_an_unknown_one() {
    let dir = Scratch::new("schema");
    let mut v = study_results(&dir);
    assert_eq!(v["schema"], 2);
    let old = dir.path("old");
    std::fs::create_dir(&old).unwrap();
    v.as_object_mut().unwrap().remove("schema");
    strip_new_genes(&mut v);
    let text = serde_json::to_string_pretty(&v).unwrap();
    assert!(!text.contains("\"voltage\"") && !text.contains("\"schema\""));
    std::fs::write(old.join("results.json"), &text).unwrap();
    let stdout = ok(&["plot", s(&old)]);
    assert!(stdout.contains("j_linear.svg"), "{stdout}");
    let read = suspgpu::cli::plot::read_results(&old.join("results.json")).unwrap();
    let design = read.runs[0].speeds[0].optimum.corners()[0];
    let default = suspgpu::model::Design::default();
    assert_eq!(
        (design.voltage, design.control_gain, design.blend),
        (default.voltage, default.control_gain, default.blend)
    );
    assert_eq!(
        std::fs::read(old.join("j_linear.svg")).unwrap(),
        std::fs::read(dir.path("study").join("j_linear.svg")).unwrap()
    );
    v["schema"] = 99.into();
    std::fs::write(old.join("results.json"), v.to_string()).unwrap();
    usage_error(
        &["plot", s(&old)],
        &[
            "invalid results.json schema = 99",
            "reads schema 1",
            "and 2",
        ],
    );
}
