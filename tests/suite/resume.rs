//! Interrupt and resume: SIGINT or SIGTERM stops a study after the batch in flight with a
//! checkpoint and its complete runs marked partial (exit 130 / 143); `run --resume DIR` then
//! gives the results of an uninterrupted run, bit for bit, and refuses a checkpoint edited since.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A study long enough to be interrupted: no resolution cache, so every generation integrates;
/// `extra` flags on top (one of the flags below given there replaces its value here).
fn study_args(dir: &Path, config: &Path, extra: &[&str]) -> Vec<String> {
    let base = [
        ("--model", "mr"),
        ("--speeds", "10,30"),
        ("--roads", "3"),
        ("--length", "30"),
        ("--population", "20"),
        ("--generations", "300"),
        ("--stall-generations", "300"),
        ("--bootstrap", "20"),
        ("--backend", "cpu"),
    ];
    let mut args = vec!["run".to_string(), "--quiet".to_string()];
    for (flag, value) in base.into_iter().filter(|(f, _)| !extra.contains(f)) {
        args.extend([flag.to_string(), value.to_string()]);
    }
    args.extend(["--config".to_string(), config.display().to_string()]);
    args.extend(["--out".to_string(), dir.display().to_string()]);
    args.extend(extra.iter().map(|a| a.to_string()));
    args
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("suspgpu-resume-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn config_file(name: &str) -> PathBuf {
    config_file_with(name, "")
}

/// [`config_file`] with `more` TOML tables.
fn config_file_with(name: &str, more: &str) -> PathBuf {
    let path = scratch(name).with_extension("toml");
    std::fs::write(
        &path,
        format!("[search.ga]\nresolution = 0.0\n[study]\ncheckpoint_every = 1\n{more}"),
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

/// Runs `cmd` to its end, failing the test with its stderr unless it succeeds.
fn succeed(cmd: &mut Command) {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The study of `extra` into `dir`, uninterrupted.
fn whole(dir: &Path, config: &Path, extra: &[&str]) {
    succeed(Command::new(env!("CARGO_BIN_EXE_suspgpu")).args(study_args(dir, config, extra)));
}

/// `run --resume DIR` on the backend its checkpoint names (SUSPGPU_BACKEND unset), to its end.
fn resume(dir: &Path) {
    succeed(
        Command::new(env!("CARGO_BIN_EXE_suspgpu"))
            .args(["run", "--quiet", "--resume"])
            .arg(dir)
            .env_remove("SUSPGPU_BACKEND"),
    );
}

/// Starts the study, waits for its first checkpoint, sends `signal`; returns the exit code.
fn interrupt(dir: &Path, config: &Path, signal: &str, extra: &[&str]) -> i32 {
    interrupt_when(dir, config, signal, extra, |_| true)
}

/// Starts the study, waits for a checkpoint whose text satisfies `ready`, sends `signal`;
/// returns the exit code.
fn interrupt_when(
    dir: &Path,
    config: &Path,
    signal: &str,
    extra: &[&str],
    ready: impl Fn(&str) -> bool,
) -> i32 {
    let mut child = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(study_args(dir, config, extra))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let checkpoint = dir.join("checkpoint.json");
    while !std::fs::read_to_string(&checkpoint).is_ok_and(|text| ready(&text)) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no checkpoint ready within 60 s"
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
    self::whole(&whole, &config, extra);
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

    resume(&dir);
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

/// The half car under a peak-travel limit: its per-axle genes and the car's violations replay
/// bit for bit, and a feasible optimum keeps the limit at each axle.
#[test]
fn a_constrained_half_car_study_resumes_to_the_uninterrupted_results() {
    let limit = 0.012;
    let runs = resumes_to_the_uninterrupted_results(
        "half-car",
        &[
            "--vehicle",
            "half-car",
            "--max-travel-peak",
            &limit.to_string(),
        ],
    );
    for s in runs[0]["speeds"].as_array().unwrap() {
        if s["feasibility"]["feasible"].as_bool().unwrap() {
            for axle in s["opt"]["body"]["axles"].as_array().unwrap() {
                assert!(axle["travel_peak"].as_f64().unwrap() <= limit, "{s}");
            }
        }
    }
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

/// The fronts stop on SIGINT like every other stage, with a checkpoint holding what NSGA-II was
/// told, and a resume gives the uninterrupted study's fronts and runs bit for bit.
#[test]
fn interrupted_fronts_resume_to_the_uninterrupted_fronts() {
    let config = config_file_with(
        "fronts-config",
        "[search.nsga2]\npopulation = 20\ngenerations = 200\n",
    );
    let extra = [
        "--objective",
        "pareto",
        "--generations",
        "3",
        "--stall-generations",
        "3",
        "--bootstrap",
        "0",
    ];
    let whole = scratch("fronts-whole");
    self::whole(&whole, &config, &extra);

    let dir = scratch("fronts-interrupted");
    let in_the_fronts = |text: &str| text.contains("\"fronts_told\":[[");
    assert_eq!(
        interrupt_when(&dir, &config, "-INT", &extra, in_the_fronts),
        130
    );
    let (_, partial) = runs(&dir);
    assert!(partial, "an interrupted study's results are marked partial");
    let checkpoint = std::fs::read_to_string(dir.join("checkpoint.json")).unwrap();
    assert!(
        in_the_fronts(&checkpoint),
        "the checkpoint keeps the fronts' generations"
    );
    assert!(!dir.join("pareto.csv").exists(), "no front was complete");

    resume(&dir);
    assert_eq!(runs(&dir), runs(&whole));
    let fronts = |d: &Path| std::fs::read_to_string(d.join("pareto.csv")).unwrap();
    assert_eq!(
        fronts(&dir),
        fronts(&whole),
        "resumed fronts differ from the uninterrupted run"
    );
}

/// A checkpoint names the backend it ran on; where that backend is gone the resume is refused
/// (exit 2, naming it and the way on), and `--backend` moves it on with a note.
#[test]
fn a_resume_whose_backend_is_gone_is_refused_or_moved_with_a_note() {
    let config = config_file("moved-config");
    let dir = scratch("moved");
    assert_eq!(interrupt(&dir, &config, "-INT", &[]), 130);
    let path = dir.join("checkpoint.json");
    let mut checkpoint: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(
        checkpoint["backend"]["backend"], "cpu",
        "{}",
        checkpoint["backend"]
    );
    checkpoint["backend"] = serde_json::json!({
        "backend": "gpu",
        "device": "No Such Adapter 9000 (DiscreteGpu, Vulkan)"
    });
    std::fs::write(&path, checkpoint.to_string()).unwrap();

    let refused = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["run", "--quiet", "--resume"])
        .arg(&dir)
        .env_remove("SUSPGPU_BACKEND")
        .output()
        .unwrap();
    let message = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{message}");
    assert!(
        message.contains("No Such Adapter 9000") && message.contains("--backend"),
        "{message}"
    );

    let moved = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["run", "--quiet", "--backend", "cpu", "--resume"])
        .arg(&dir)
        .output()
        .unwrap();
    let message = String::from_utf8_lossy(&moved.stderr);
    assert!(moved.status.success(), "{message}");
    assert!(message.contains("may differ in the last bits"), "{message}");
    assert!(!runs(&dir).1, "the moved study completes");
}

/// A study interrupted on the GPU resumes there, without flags, to the uninterrupted GPU run's
/// results bit for bit (the CPU's would differ in the last bits).
#[test]
fn a_gpu_study_resumes_on_the_gpu() {
    if let Err(e) = suspgpu::eval::select::find_adapter(None, false) {
        let required = std::env::var("SUSPGPU_REQUIRE_GPU").is_ok_and(|v| v.trim() == "1");
        assert!(
            !required,
            "SUSPGPU_REQUIRE_GPU=1 but there is no GPU adapter: {e}"
        );
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED: no GPU adapter ({e}); set SUSPGPU_REQUIRE_GPU=1 to fail instead"
        );
        return;
    }
    let config = config_file("gpu-config");
    let extra = [
        "--backend",
        "gpu",
        "--generations",
        "40",
        "--stall-generations",
        "40",
    ];
    let whole = scratch("gpu-whole");
    self::whole(&whole, &config, &extra);

    let dir = scratch("gpu-interrupted");
    assert_eq!(interrupt(&dir, &config, "-INT", &extra), 130);
    resume(&dir);
    assert_eq!(
        runs(&dir),
        runs(&whole),
        "the resume ran elsewhere than the GPU"
    );
}

/// An edit of a checkpoint: what it changes, the change, and what the refusal says.
type Edit = (&'static str, fn(&mut serde_json::Value), &'static str);

/// A checkpoint edited by hand (a road seed, a generation of the journal) is refused on resume
/// (exit 2, saying it was edited or damaged): its results would match neither study. So is one
/// without its digest; the unedited one resumes.
#[test]
fn an_edited_checkpoint_is_refused() {
    let config = config_file("edited-config");
    let dir = scratch("edited");
    assert_eq!(interrupt(&dir, &config, "-INT", &[]), 130);
    let path = dir.join("checkpoint.json");
    let written = std::fs::read_to_string(&path).unwrap();
    let checkpoint: serde_json::Value = serde_json::from_str(&written).unwrap();
    assert!(
        checkpoint["config"]["road"]["seed"].is_u64(),
        "{checkpoint}"
    );
    let told = checkpoint["journal"]["told"].as_array();
    assert!(told.is_some_and(|t| !t.is_empty()), "{checkpoint}");
    let edits: [Edit; 3] = [
        (
            "the road seed",
            |c| c["config"]["road"]["seed"] = serde_json::json!(2),
            "edited or damaged",
        ),
        (
            "a generation of the journal",
            |c| {
                c["journal"]["told"].as_array_mut().unwrap().pop();
            },
            "edited or damaged",
        ),
        (
            "the digest",
            |c| {
                c.as_object_mut().unwrap().remove("digest");
            },
            "has no digest",
        ),
    ];
    for (what, edit, why) in edits {
        let mut edited = checkpoint.clone();
        edit(&mut edited);
        std::fs::write(&path, edited.to_string()).unwrap();
        let refused = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
            .args(["run", "--quiet", "--resume"])
            .arg(&dir)
            .output()
            .unwrap();
        let message = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{what}: {message}");
        assert!(message.contains(why), "{what}: {message}");
    }
    std::fs::write(&path, &written).unwrap();
    resume(&dir);
    assert!(!runs(&dir).1, "the unedited checkpoint resumes to the end");
}
