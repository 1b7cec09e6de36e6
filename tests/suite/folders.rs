//! One writer per output folder, and shards that add up: two runs into one --out, a plot or a
//! drive into a folder a run holds, an empty shard, and a merge of shards that repeat a slot or
//! hold implausible values.

use crate::common::cli::{cmd, ok, s, text, usage_error, Scratch};
use std::path::Path;
use std::process::{Child, Output, Stdio};
use std::time::{Duration, Instant};

/// A study of the linear model in the time domain: a second or so, or (`long`) minutes.
fn study<'a>(out: &'a str, seed: &'a str, long: bool) -> Vec<&'a str> {
    let (roads, generations) = match long {
        true => ("50", "1000"),
        false => ("2", "3"),
    };
    vec![
        "run",
        "--backend",
        "cpu",
        "-q",
        "--model",
        "linear",
        "--linear-method",
        "time",
        "--speeds",
        "10,20",
        "--roads",
        roads,
        "--length",
        "30",
        "--population",
        "8",
        "--generations",
        generations,
        "--stall-generations",
        generations,
        "--bootstrap",
        "10",
        "--seed",
        seed,
        "--out",
        out,
    ]
}

fn spawn(args: &[&str]) -> Child {
    cmd(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the suspgpu binary starts")
}

/// Waits until `child` holds `dir`: its lock file names its pid.
fn wait_for_lock(dir: &Path, child: &mut Child) {
    let start = Instant::now();
    let pid = child.id().to_string();
    while !std::fs::read_to_string(dir.join(".suspgpu.lock")).is_ok_and(|t| t.trim() == pid) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was seen holding {}",
            dir.display()
        );
        assert!(start.elapsed() < Duration::from_secs(60), "no lock taken");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn seed_of(dir: &Path) -> u64 {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
    json["config"]["search"]["seed"].as_u64().unwrap()
}

/// Two runs started together into one empty folder: one writes its results, the other is
/// refused with exit 2 (held by the first, or, where the first already ended, holding its
/// results), and the results are the winner's alone.
#[test]
fn two_runs_into_one_folder_one_is_refused() {
    let dir = Scratch::new("two_runs");
    let out = dir.path("study");
    let runs: Vec<(u64, Child)> = [1, 2]
        .map(|seed| (seed, spawn(&study(s(&out), &seed.to_string(), false))))
        .into();
    let done: Vec<(u64, u32, Output)> = runs
        .into_iter()
        .map(|(seed, child)| (seed, child.id(), child.wait_with_output().unwrap()))
        .collect();
    let (won, lost): (Vec<_>, Vec<_>) = done.iter().partition(|(_, _, o)| o.status.success());
    assert_eq!(
        won.len(),
        1,
        "one run wins: {:?}",
        done.iter().map(|d| &d.2).collect::<Vec<_>>()
    );
    let (seed, pid, _) = won[0];
    let (_, _, refused) = lost[0];
    let err = text(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    let held = format!("is in use by suspgpu process {pid}");
    assert!(
        err.contains(&held) || err.contains("holds another run's results"),
        "{err}"
    );
    assert_eq!(seed_of(&out), *seed, "the results are not the winner's");
}

/// While a run holds its folder, a plot of it, a second run with --force and a drive into it
/// are refused at once, naming the run's pid; once the run is killed outright, its lock is
/// gone with it and the folder can be taken.
#[test]
fn a_held_folder_is_refused_until_its_holder_dies() {
    let dir = Scratch::new("held");
    let out = dir.path("study");
    let mut holder = spawn(&study(s(&out), "1", true));
    wait_for_lock(&out, &mut holder);
    let held = format!("is in use by suspgpu process {}", holder.id());
    let start = Instant::now();
    usage_error(&["plot", s(&out)], &[&held]);
    let mut force = study(s(&out), "2", false);
    force.push("--force");
    usage_error(&force, &[&held]);
    let schedule = dir.file(
        "schedule.csv",
        "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,30000\nlinear,mixed,40,19000\n",
    );
    let drive = [
        "drive",
        "--schedule",
        s(&schedule),
        "--speed-profile",
        "ramp:15:25:1",
        "--roads",
        "1",
        "--out",
        s(&out),
    ];
    usage_error(&drive, &[&held]);
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "refused at once, not after computing"
    );
    holder.kill().unwrap();
    holder.wait().unwrap();
    ok(&force);
    assert_eq!(seed_of(&out), 2);
}

/// drive --out follows the study's folder rules: never through a link, and a second drive
/// into the folder is refused unless --force.
#[test]
fn drive_out_is_a_safe_folder() {
    let dir = Scratch::new("drive_out");
    let schedule = dir.file(
        "schedule.csv",
        "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,30000\nlinear,mixed,40,19000\n",
    );
    let out = dir.path("drive");
    let args = |out: &Path, force: bool| {
        let mut a: Vec<String> = [
            "drive",
            "--schedule",
            s(&schedule),
            "--speed-profile",
            "ramp:15:25:1",
            "--roads",
            "1",
            "--out",
            s(out),
        ]
        .map(String::from)
        .into();
        if force {
            a.push("--force".into());
        }
        a
    };
    ok(&strs(&args(&out, false)));
    assert!(out.join("drive.csv").is_file() && out.join("drive_trace.csv").is_file());
    usage_error(
        &strs(&args(&out, false)),
        &["holds another run's results", "--force"],
    );
    ok(&strs(&args(&out, true)));
    let link = dir.path("link");
    std::os::unix::fs::symlink(&out, &link).unwrap();
    usage_error(&strs(&args(&link, true)), &["is not a folder"]);
}

/// A shard with no work (shard 5 of 6 of a 3-unit study) is refused up front, naming the
/// study's units; nothing is written.
#[test]
fn a_shard_without_work_is_refused_up_front() {
    let dir = Scratch::new("empty_shard");
    let out = dir.path("shard");
    let args = [
        "run",
        "--model",
        "linear",
        "--speeds",
        "10,20,30",
        "--shard",
        "5/6",
        "--out",
        s(&out),
    ];
    usage_error(
        &args,
        &[
            "invalid shard = 5/6",
            "the study has 3 units",
            "at most 3 shards",
        ],
    );
    assert!(!out.exists(), "a refused shard wrote {}", out.display());
}

/// The three shards of a frequency-domain study of three speeds (shard k holds speed k);
/// returns their folders.
fn shards(dir: &Scratch) -> Vec<String> {
    (0..3)
        .map(|k| {
            let out = dir.path(&format!("s{k}"));
            let shard = format!("{k}/3");
            ok(&[
                "run",
                "--model",
                "linear",
                "--speeds",
                "10,20,30",
                "--shard",
                &shard,
                "-q",
                "--out",
                s(&out),
            ]);
            s(&out).to_string()
        })
        .collect()
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

/// The first speed optimum of results.json's first run.
fn speed(v: &mut serde_json::Value) -> &mut serde_json::Value {
    &mut v["runs"][0]["speeds"][0]
}

/// Rewrites shard `dir`'s results.json by `edit`.
fn tamper(dir: &str, edit: impl Fn(&mut serde_json::Value)) {
    let path = Path::new(dir).join("results.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    edit(&mut json);
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
}

fn merge(shards: &[String], out: &Path) -> Vec<String> {
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().cloned());
    args.extend(["--out".to_string(), s(out).to_string()]);
    args
}

/// A merge checks slots, not counts: a shard whose speed 20 m/s reads 10 m/s repeats a slot and
/// leaves one empty; a negative J or a k_s outside its bounds is no study's result. Each is
/// refused (exit 2) naming the slot or the value, and nothing is written.
#[test]
fn merge_refuses_repeated_slots_and_implausible_values() {
    let dir = Scratch::new("merge_checks");
    let parts = shards(&dir);
    let out = dir.path("merged");
    let args = merge(&parts, &out);
    let refs = strs(&args);
    tamper(&parts[1], |v| speed(v)["speed"] = 10.0.into());
    usage_error(
        &refs,
        &["slot = 10 m/s, class A", "is held twice by the shards"],
    );
    tamper(&parts[1], |v| speed(v)["speed"] = 20.0.into());
    ok(&refs);
    std::fs::remove_dir_all(&out).unwrap();
    tamper(&parts[2], |v| speed(v)["opt"]["J"] = (-1.0).into());
    usage_error(
        &refs,
        &["invalid shard J at 30 m/s = -1", "finite number >= 0"],
    );
    tamper(&parts[2], |v| speed(v)["opt"]["J"] = 1.0.into());
    tamper(&parts[0], |v| speed(v)["optimum"]["ks"] = (-16000.0).into());
    usage_error(
        &refs,
        &[
            "invalid shard ks at 10 m/s = -16000",
            "within the gene's bounds",
        ],
    );
    assert!(!out.exists(), "a refused merge wrote {}", out.display());
}

/// Two resumes of one interrupted study: while the first continues it, the second is refused
/// at once (exit 2, naming the first's pid), and the checkpoint stays for the first.
#[test]
fn a_second_resume_of_a_study_is_refused_while_the_first_runs() {
    let dir = Scratch::new("two_resumes");
    let out = dir.path("study");
    let mut first = spawn(&study(s(&out), "1", true));
    wait_for_lock(&out, &mut first);
    while !out.join("checkpoint.json").exists() {
        assert!(first.try_wait().unwrap().is_none(), "the study ended early");
        std::thread::sleep(Duration::from_millis(10));
    }
    let interrupt = |child: &Child| {
        let pid = child.id().to_string();
        let sent = std::process::Command::new("kill")
            .args(["-INT", &pid])
            .status();
        assert!(sent.unwrap().success());
    };
    interrupt(&first);
    assert_eq!(first.wait().unwrap().code(), Some(130));

    let mut resumed = spawn(&["run", "-q", "--resume", s(&out)]);
    wait_for_lock(&out, &mut resumed);
    let held = format!("is in use by suspgpu process {}", resumed.id());
    usage_error(&["run", "-q", "--resume", s(&out)], &[&held]);
    interrupt(&resumed);
    assert_eq!(resumed.wait().unwrap().code(), Some(130));
    assert!(
        out.join("checkpoint.json").exists(),
        "the first resume keeps the checkpoint"
    );
}
