//! SIGINT and SIGTERM stop every stage within seconds, not at the end of the stage: eval of a
//! design table, a drive, the bootstrap scan of a study (one batch: the CPU evaluator's blocks
//! stop), the gene scans of a comparison of laws (the fronts: tests/suite/resume.rs) and a GPU
//! batch (between its submissions). Each exits 130 (143),
//! a study with its checkpoint. The work interrupted would run for minutes; the bound on the
//! stop is generous (it is a behaviour, not a timing).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long a stop may take here (a block or a road in flight ends first; CI shares 2 cores).
const STOP: Duration = Duration::from_secs(10);

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("suspgpu-signals-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Starts suspgpu with `args`, waits until `ready` (at most a minute) and `settle` more, sends
/// `signal`, and returns the exit code and how long it took to stop.
fn stop(
    args: &[&str],
    signal: &str,
    ready: impl Fn() -> bool,
    settle: Duration,
) -> (i32, Duration) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !ready() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "not ready within 60 s: {args:?}"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before the signal: {args:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(settle);
    assert!(
        child.try_wait().unwrap().is_none(),
        "ended before the signal: {args:?}"
    );
    let sent = Instant::now();
    let killed = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let deadline = sent + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("still running 120 s after {signal}: {args:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (status.code().expect("exited, not killed"), sent.elapsed())
}

fn assert_stopped((code, took): (i32, Duration), want: i32, what: &str) {
    assert_eq!(code, want, "{what}");
    assert!(took < STOP, "{what}: stopped {took:?} after the signal");
}

/// A study signalled in a scan that runs for minutes: 1.5 s after its checkpoint first holds
/// `marker` (the GA's two generations are over well within that).
fn study_in_its_scan(dir: &Path, marker: &str, extra: &[&str]) {
    let config = dir.join("scan.toml");
    std::fs::write(
        &config,
        "[search]\nscan_points = 4000\n[study]\ncheckpoint_every = 1\n",
    )
    .unwrap();
    let out = dir.join("out");
    let mut args = vec![
        "run",
        "--quiet",
        "--backend",
        "cpu",
        "--model",
        "mr",
        "--speeds",
        "10,20",
        "--roads",
        "8",
        "--length",
        "600",
        "--population",
        "4",
        "--generations",
        "1",
        "--no-polish",
        "--config",
        config.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let checkpoint = out.join("checkpoint.json");
    let ready = || std::fs::read_to_string(&checkpoint).is_ok_and(|t| t.contains(marker));
    let settle = Duration::from_millis(1500);
    assert_stopped(
        stop(&args, "-INT", ready, settle),
        130,
        &format!("{extra:?}"),
    );
    assert!(checkpoint.exists(), "the study keeps its checkpoint");
}

#[test]
fn the_bootstrap_scan_stops_on_sigint_with_a_checkpoint() {
    // The first generation is in the checkpoint: the bootstrap scan follows the second.
    study_in_its_scan(&scratch("bootstrap"), "\"told\":[[", &["--bootstrap", "50"]);
}

#[test]
fn the_gene_scans_of_a_law_comparison_stop_on_sigint() {
    // The passive law's run is complete: its gene scans follow.
    let laws = ["--control", "passive,skyhook", "--bootstrap", "50"];
    study_in_its_scan(&scratch("laws"), "\"runs\":[{", &laws);
}

#[test]
fn eval_of_a_design_table_stops_on_sigterm() {
    let dir = scratch("designs");
    let table = dir.join("designs.csv");
    let rows: String = (0..300_000)
        .map(|i| format!("{}\n", 8000 + i / 10))
        .collect();
    std::fs::write(&table, format!("ks\n{rows}")).unwrap();
    let out = dir.join("designs-out.csv");
    let args = [
        "eval",
        "--backend",
        "cpu",
        "--model",
        "linear",
        "--speeds",
        "10:40",
        "--designs",
        table.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let settle = Duration::from_millis(1500);
    assert_stopped(stop(&args, "-TERM", || true, settle), 143, "eval --designs");
    assert!(!out.exists(), "an interrupted eval writes no table");
}

#[test]
fn a_drive_stops_on_sigint() {
    let dir = scratch("drive");
    let schedule = dir.join("schedule.csv");
    std::fs::write(
        &schedule,
        "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,30000\nlinear,mixed,40,19000\n",
    )
    .unwrap();
    let out = dir.join("out");
    let args = [
        "drive",
        "--schedule",
        schedule.to_str().unwrap(),
        "--speed-profile",
        "ramp:15:25:600",
        "--roads",
        "8",
        "--out",
        out.to_str().unwrap(),
    ];
    let settle = Duration::from_millis(1500);
    assert_stopped(stop(&args, "-INT", || true, settle), 130, "drive");
    assert!(
        !out.join("drive.csv").exists(),
        "an interrupted drive writes no results"
    );
}

/// The name of a CPU adapter (lavapipe), which the GPU test below is sized for; None (the test
/// skipped, saying so) where there is none. SUSPGPU_REQUIRE_GPU=1 fails where there is no
/// adapter at all.
fn cpu_adapter() -> Option<String> {
    let adapters = suspgpu::eval::select::list_adapters();
    let required = std::env::var("SUSPGPU_REQUIRE_GPU").is_ok_and(|v| v.trim() == "1");
    assert!(
        !(required && adapters.is_empty()),
        "SUSPGPU_REQUIRE_GPU=1 but there is no GPU adapter"
    );
    let found = adapters.into_iter().find(|a| !a.hardware).map(|a| a.name);
    if found.is_none() {
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: no CPU adapter (lavapipe), which the GPU signal test is sized for"
        );
    }
    found
}

/// One GPU batch of some 2e10 trajectory-steps (minutes on lavapipe) stops within seconds of
/// SIGINT: its dispatches go in submissions of about 0.2 s, and the signal is looked for
/// between them, not once the batch is over.
#[test]
fn a_gpu_batch_stops_on_sigint_between_its_submissions() {
    let Some(adapter) = cpu_adapter() else {
        return;
    };
    let dir = scratch("gpu");
    let table = dir.join("designs.csv");
    // 8 000 designs × 7 speeds × 8 roads: 448 000 trajectories, one part of the table.
    let rows: String = (0..8_000).map(|i| format!("{}\n", 8000 + i)).collect();
    std::fs::write(&table, format!("ks\n{rows}")).unwrap();
    let out = dir.join("designs-out.csv");
    let args = [
        "eval",
        "--backend",
        "gpu",
        "--adapter",
        &adapter,
        "--model",
        "mr",
        "--roads",
        "8",
        "--length",
        "1000",
        "--designs",
        table.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let settle = Duration::from_secs(5);
    assert_stopped(stop(&args, "-INT", || true, settle), 130, "a GPU batch");
    assert!(!out.exists(), "an interrupted eval writes no table");
}
