//! Bad and extreme input gets a clear message within seconds, never a hang; exit statuses tell
//! bad input (2) from failures at run time (1).

use crate::common::cli::run_within;
use std::process::{Command, Output};
use std::time::Duration;

/// Runs suspgpu with `args`, failing the test if it takes longer than `limit`.
fn within(limit: Duration, args: &[&str]) -> Output {
    run_within(
        limit,
        Command::new(env!("CARGO_BIN_EXE_suspgpu")).args(args),
    )
}

/// Extreme inputs of the linear model's frequency domain used to bisect without end: each is
/// now an error naming the inputs, within seconds.
#[test]
fn extreme_linear_model_inputs_fail_fast_with_the_inputs_named() {
    let out_dir = std::env::temp_dir().join(format!("suspgpu-robust-{}", std::process::id()));
    let out = out_dir.display().to_string();
    for case in [
        vec!["eval", "--model", "linear", "--psd-s0", "1e308"],
        vec!["eval", "--model", "linear", "--c", "1e30"],
        vec!["run", "--model", "linear", "--sprung-mass", "1e308"],
        vec!["run", "--model", "linear", "--sprung-mass", "1e-308"],
        vec!["run", "--model", "linear", "--tyre-stiffness", "1e308"],
        vec!["run", "--model", "linear", "--ks-bounds", "4000:1e12"],
    ] {
        let mut args = case.clone();
        if args[0] == "run" {
            args.extend(["--quiet", "--out", &out]);
        }
        let o = within(Duration::from_secs(20), &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{case:?}: {err}");
        assert!(err.contains("linear-model inputs"), "{case:?}: {err}");
    }
}

/// An output that cannot be written is a failure at run time (exit 1), found before any
/// computing; bad input is exit 2.
#[test]
fn exit_statuses_tell_bad_input_from_failures() {
    let out = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args([
            "run",
            "--backend",
            "cpu",
            "--quiet",
            "--out",
            "/dev/null/study",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write /dev/null/study"), "{err}");
    assert!(out.stdout.is_empty(), "nothing computed or printed");
    let bad = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["run", "--roads", "0"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

fn short_study(out: &std::path::Path, model: &str, extra: &[&str]) -> Output {
    let out = out.display().to_string();
    let mut args = vec![
        "run",
        "--model",
        model,
        "--speeds",
        "10,20",
        "--roads",
        "2",
        "--length",
        "20",
        "--population",
        "6",
        "--generations",
        "2",
        "--bootstrap",
        "10",
        "--backend",
        "cpu",
        "-q",
        "-o",
        &out,
    ];
    args.extend(extra);
    within(Duration::from_secs(60), &args)
}

/// A used output folder is refused (before computing) unless --force, which replaces the
/// earlier run's files, stale figures included; nothing temporary is left behind.
#[test]
fn output_folders_are_written_as_a_set() {
    let dir = std::env::temp_dir().join(format!("suspgpu-folder-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    assert!(short_study(&dir, "both", &[]).status.success());
    assert!(dir.join("j_linear.svg").exists());
    let again = short_study(&dir, "mr", &[]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert!(again.stdout.is_empty(), "refused before computing");
    assert!(short_study(&dir, "mr", &["--force"]).status.success());
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !names.iter().any(|n| n == "j_linear.svg"),
        "stale figure kept: {names:?}"
    );
    assert!(names.iter().any(|n| n == "j_mr.svg"));
    // The folder's lock file stays (see output::folder::LOCK_FILE).
    assert!(
        !names
            .iter()
            .any(|n| (n.starts_with('.') && n != ".suspgpu.lock") || n.ends_with(".tmp")),
        "temporaries left: {names:?}"
    );
}

/// Output never goes through a device or a folder: /dev/null stays a device.
#[test]
fn output_files_must_be_regular_files() {
    let o = within(
        Duration::from_secs(20),
        &["road", "--speeds", "10", "--out", "/dev/null"],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a regular file"));
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());
}

/// Sizes that cannot fit are refused before anything is allocated, with the estimate and the
/// limit (they used to abort on a failed allocation or panic on a capacity overflow).
#[test]
fn sizes_that_cannot_fit_are_refused_up_front() {
    for (args, says) in [
        (
            vec!["run", "--population", "18446744073709551615"],
            "at most",
        ),
        (vec!["run", "--population", "1000000000"], "at most"),
        (vec!["run", "--bootstrap", "1000000000"], "at most"),
        (vec!["run", "--roads", "1000000"], "GB, above the limit of"),
        (vec!["eval", "--roads", "1000000"], "above the limit"),
        (vec!["bench", "--scale", "10001"], "between 1 and 10000"),
        (
            vec!["bench", "--scale", "10000", "--compare-cpu"],
            "GB, above the limit of",
        ),
        (vec!["eval", "--d-omega", "1e308"], "at most 1000 cycles/m"),
        (
            vec![
                "road",
                "--speeds",
                "10",
                "--dt",
                "1e-9",
                "--out",
                "/tmp/x.csv",
            ],
            "at most 1e9",
        ),
        (
            vec![
                "road",
                "--speeds",
                "10",
                "--length",
                "1e9",
                "--out",
                "/tmp/x.csv",
            ],
            "at most 1e9",
        ),
        (
            vec!["road", "--speeds", "1e-308", "--out", "/tmp/x.csv"],
            "steps at this speed",
        ),
    ] {
        let o = within(Duration::from_secs(10), &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

/// The private runtime folder a process makes for Mesa is gone when it exits.
#[test]
fn no_runtime_folder_is_left_behind() {
    let tmp = std::env::temp_dir().join(format!("suspgpu-tmpdir-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["adapters"])
        .env_remove("XDG_RUNTIME_DIR")
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    assert!(o.status.success());
    let left: Vec<_> = std::fs::read_dir(&tmp).unwrap().collect();
    assert!(left.is_empty(), "left in the temporary folder: {left:?}");
}

/// `eval --designs` holds one part of its table at a time, whatever the table's length: 2 000
/// designs × 7 speeds × 20 000 roads (20 GB of per-road metrics, which it used to refuse, and
/// 2.8e8 trajectories) runs, its rows coming out part by part while the rest is integrated.
#[test]
fn a_design_table_past_the_memory_limit_streams_its_rows() {
    use std::io::{BufRead, BufReader};
    let dir = std::env::temp_dir().join(format!("suspgpu-designs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("designs.csv");
    let rows: String = (0..2000).map(|i| format!("{}\n", 10_000 + i)).collect();
    std::fs::write(&table, format!("ks\n{rows}")).unwrap();
    let args = [
        "eval",
        "--backend",
        "cpu",
        "--model",
        "mr",
        "--roads",
        "20000",
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(args)
        .args(["--length", "2", "--designs", table.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The header and the first design at every speed, long before the table could be done.
    let start = std::time::Instant::now();
    let lines: Vec<String> = BufReader::new(child.stdout.take().unwrap())
        .lines()
        .take(1 + 7)
        .map(Result::unwrap)
        .collect();
    let took = start.elapsed();
    let still_running = child.try_wait().unwrap().is_none();
    let _ = child.kill();
    let _ = child.wait();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(lines.len(), 8, "{lines:?}");
    assert!(lines[0].starts_with("design,speed_m_s,ks_N_m"), "{lines:?}");
    assert!(lines[1..].iter().all(|l| l.starts_with("0,")), "{lines:?}");
    assert!(still_running, "the table ended after {took:?}");
    assert!(
        took < Duration::from_secs(60),
        "the first rows took {took:?}"
    );
}

/// A study whose road tables exceed one chunk (700 roads of 100 m at 1 m/s: 1.6 MB each,
/// 671 to a chunk) runs end to end in chunks: every road has its J, and the reported mean is
/// the mean of those J.
#[test]
fn a_study_in_road_chunks_runs_end_to_end() {
    let dir = std::env::temp_dir().join(format!("suspgpu-chunks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let roads = 700;
    let o = within(
        Duration::from_secs(300),
        &[
            "run",
            "--backend",
            "cpu",
            "--quiet",
            "--model",
            "mr",
            "--speeds",
            "1",
            "--roads",
            &roads.to_string(),
            "--genome",
            "stiffness-damping",
            "--no-polish",
            "--population",
            "4",
            "--generations",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let results: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(results["realisations"], roads);
    let speed = &results["runs"][0]["speeds"][0];
    let j: Vec<f64> = speed["opt_j_per_road"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().expect("a finite J on every road"))
        .collect();
    assert_eq!(j.len(), roads);
    let mean = j.iter().sum::<f64>() / roads as f64;
    let reported = speed["opt"]["J"].as_f64().unwrap();
    assert!(
        mean > 0.0 && ((reported - mean) / mean).abs() < 1e-12,
        "{reported} vs {mean}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Result files get the mode any new file gets under the caller's umask (0644 under 022, 0600
/// under 077), also where they replace an older file, and not the 0600 of a temporary file.
#[cfg(unix)]
#[test]
fn result_files_follow_the_umask() {
    use crate::common::cli::{Scratch, BIN};
    use std::os::unix::fs::PermissionsExt;
    let dir = Scratch::new("umask");
    let out = dir.path("road.csv");
    let mode = |umask: &str| {
        let script = format!("umask {umask} && exec \"$0\" \"$@\"");
        let status = std::process::Command::new("sh")
            .args([
                "-c", &script, BIN, "road", "--speeds", "10", "--length", "20",
            ])
            .arg("--out")
            .arg(&out)
            .env_remove("SUSPGPU_BACKEND")
            .status()
            .expect("sh runs");
        assert!(status.success(), "road under umask {umask}: {status:?}");
        let svg = out.with_extension("svg");
        let modes =
            [&out, &svg].map(|p| std::fs::metadata(p).unwrap().permissions().mode() & 0o777);
        assert_eq!(modes[0], modes[1], "the CSV and its figure");
        modes[0]
    };
    assert_eq!(mode("022"), 0o644);
    // Replacing the 0644 file: the new one takes the umask's mode, not the old one's.
    assert_eq!(mode("077"), 0o600);
    assert_eq!(mode("022"), 0o644);
}

/// A folder that a killed run left with its checkpoint is refused with a pointer to --resume
/// (the folder of a finished run has no checkpoint: the study removes it); one with results only
/// points to --force.
#[test]
fn an_unfinished_runs_folder_points_to_resume() {
    use crate::common::cli::{usage_error, Scratch};
    let dir = Scratch::new("unfinished");
    let out = dir.path("study");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("checkpoint.json"), "{}").unwrap();
    let folder = out.to_str().unwrap();
    let args = ["run", "--backend", "cpu", "--speeds", "10", "--out", folder];
    let resume = format!("--resume {folder}");
    usage_error(&args, &["unfinished run's checkpoint", &resume, "--force"]);
    std::fs::remove_file(out.join("checkpoint.json")).unwrap();
    std::fs::write(out.join("results.json"), "{}").unwrap();
    let line = usage_error(&args, &["holds another run's results", "--force"]);
    assert!(!line.contains("--resume"), "{line}");
}

/// The frequency domain's peak travel is the level the Gaussian travel exceeds 0.27 % of the
/// time, 3 × its RMS (as the constraints read it), in `eval` and in `eval --designs`; never 0
/// beside a non-zero RMS.
#[test]
fn frequency_domain_peak_travel_is_three_rms() {
    use crate::common::cli::{json, num, ok, results, Scratch};
    let v = json(&ok(&[
        "eval", "--model", "linear", "--speeds", "10,30", "--json",
    ]));
    for r in results(&v) {
        let (rms, peak) = (num(r, "travel_rms"), num(r, "travel_peak"));
        assert!(rms > 0.0 && peak == 3.0 * rms, "{r}");
    }
    let dir = Scratch::new("freq_peak");
    let designs = dir.file("designs.csv", "ks,c\n16000,1425\n");
    let designs = designs.to_str().unwrap();
    let csv = ok(&[
        "eval",
        "--model",
        "linear",
        "--speeds",
        "10",
        "--designs",
        designs,
    ]);
    let rows: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = rows[0].split(',').collect();
    let at = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let row: Vec<f64> = rows[1]
        .split(',')
        .map(|x| x.parse().unwrap_or(f64::NAN))
        .collect();
    let (rms, peak) = (row[at("travel_rms_m")], row[at("travel_peak_m")]);
    assert!(
        rms > 0.0 && (peak - 3.0 * rms).abs() <= 1e-12 * peak,
        "{csv}"
    );
}
