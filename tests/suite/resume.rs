//! Interrupt and resume: SIGINT or SIGTERM stops a study after the batch in flight with a
//! checkpoint and its complete runs marked partial (exit 130 / 143); `run --resume DIR` then
//! gives the results of an uninterrupted run, bit for bit.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A study long enough to be interrupted: no resolution cache, so every generation integrates;
/// `extra` flags on top.
fn study_args(dir: &Path, config: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "run",
        "--model",
        "mr",
        "--speeds",
        "10,30",
        "--roads",
        "3",
        "--length",
        "30",
        "--population",
        "20",
        "--generations",
        "300",
        "--stall-generations",
        "300",
        "--bootstrap",
        "20",
        "--quiet",
        "--backend",
        "cpu",
        "--config",
    ]
    .map(String::from)
    .to_vec();
    args.push(config.display().to_string());
    args.push("--out".into());
    args.push(dir.display().to_string());
    args.extend(extra.iter().map(|a| a.to_string()));
    args
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("suspgpu-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn config_file(name: &str) -> PathBuf {
    let path = scratch(name).with_extension("toml");
    std::fs::write(
        &path,
        "[search.ga]\nresolution = 0.0\n[study]\ncheckpoint_every = 1\n",
    )
    .unwrap();
    path
}

/// The runs of a results.json without their wall times.
fn runs(dir: &Path) -> (serde_json::Value, bool) {
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for run in json["runs"].as_array_mut().unwrap() {
        run.as_object_mut().unwrap().remove("wall_s");
    }
    (json["runs"].clone(), json["partial"].as_bool().unwrap())
}

/// Starts the study, waits for its first checkpoint, sends `signal`; returns the exit code.
fn interrupt(dir: &Path, config: &Path, signal: &str, extra: &[&str]) -> i32 {
    let mut child = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(study_args(dir, config, extra))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !dir.join("checkpoint.json").exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no checkpoint within 60 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let sent = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    child.wait().unwrap().code().expect("exited, not killed")
}

/// Runs the study whole, then interrupted and resumed, with `extra` flags; returns the runs of
/// results.json, asserting both agree.
fn resumes_to_the_uninterrupted_results(name: &str, extra: &[&str]) -> serde_json::Value {
    let config = config_file(&format!("{name}-int"));
    let whole = scratch(&format!("{name}-whole"));
    let status = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(study_args(&whole, &config, extra))
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    assert!(
        !whole.join("checkpoint.json").exists(),
        "a complete study keeps no checkpoint"
    );

    let dir = scratch(&format!("{name}-interrupted"));
    assert_eq!(interrupt(&dir, &config, "-INT", extra), 130);
    assert!(dir.join("checkpoint.json").exists());
    let (_, partial) = runs(&dir);
    assert!(
        partial,
        "results of an interrupted study are marked partial"
    );

    let resumed = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["run", "--resume"])
        .arg(&dir)
        .env("SUSPGPU_BACKEND", "cpu")
        .output()
        .unwrap();
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert!(!dir.join("checkpoint.json").exists());
    let (got, partial) = runs(&dir);
    assert!(!partial);
    assert_eq!(
        got,
        runs(&whole).0,
        "resumed results differ from the uninterrupted run"
    );
    got
}

#[test]
fn an_interrupted_study_resumes_to_the_uninterrupted_results() {
    resumes_to_the_uninterrupted_results("plain", &[]);
}

/// Under a peak-travel limit near the classic design's (about 8 mm on these roads) the journal
/// holds violations too, and replaying them restores the optimisers bit for bit.
#[test]
fn a_constrained_study_resumes_to_the_uninterrupted_results() {
    let runs = resumes_to_the_uninterrupted_results("limits", &["--max-travel-peak", "0.008"]);
    let speeds = runs[0]["speeds"].as_array().unwrap();
    assert!(
        speeds.iter().all(|s| s["feasibility"].is_object()),
        "{runs}"
    );
}

#[test]
fn sigterm_exits_143_with_a_checkpoint() {
    let config = config_file("term-config");
    let dir = scratch("term");
    assert_eq!(interrupt(&dir, &config, "-TERM", &[]), 143);
    assert!(dir.join("checkpoint.json").exists());
    let resume_with_flags = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["run", "--roads", "5", "--resume"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(
        resume_with_flags.status.code(),
        Some(2),
        "--resume takes no study flags"
    );
}
