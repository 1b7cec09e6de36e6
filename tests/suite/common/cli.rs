//! Running the `suspgpu` binary from the integration tests: a clean environment, exit statuses,
//! the one-line usage errors, scratch folders and JSON fields.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_suspgpu");

/// A command for the binary with a clean environment for backend selection.
pub fn cmd(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .env_remove("SUSPGPU_BACKEND")
        .env("NO_COLOR", "1")
        .current_dir(std::env::temp_dir())
        .stdin(Stdio::null());
    c
}

pub fn run(args: &[&str]) -> Output {
    cmd(args).output().expect("the suspgpu binary runs")
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

pub fn describe(args: &[&str], out: &Output) -> String {
    format!(
        "suspgpu {}\nstatus: {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
        args.join(" "),
        out.status.code(),
        text(&out.stdout),
        text(&out.stderr)
    )
}

/// Runs `args`, expects exit status 0 and no panic; returns stdout.
pub fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert_eq!(out.status.code(), Some(0), "{}", describe(args, &out));
    assert!(
        !text(&out.stderr).contains("panicked"),
        "{}",
        describe(args, &out)
    );
    text(&out.stdout)
}

/// Runs `args` and expects a usage error: exit status 2, nothing on stdout, no panic, exactly one
/// line starting with `error:`, and that line containing every one of `needles`. Returns the
/// error line.
pub fn usage_error(args: &[&str], needles: &[&str]) -> String {
    let out = run(args);
    let what = describe(args, &out);
    assert_eq!(out.status.code(), Some(2), "exit status\n{what}");
    assert!(out.stdout.is_empty(), "partial output on stdout\n{what}");
    let stderr = text(&out.stderr);
    assert!(!stderr.contains("panicked"), "panic\n{what}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(errors.len(), 1, "expected one `error:` line\n{what}");
    let line = errors[0];
    for n in needles {
        assert!(
            line.contains(n),
            "the error line does not contain {n:?}: {line:?}\n{what}"
        );
    }
    line.to_string()
}

/// `eval --backend cpu` with a tiny workload (`--speeds 20 --roads 1 --length 20`) unless the
/// extra arguments set those flags themselves.
pub fn eval_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["eval", "--backend", "cpu"];
    for (flag, value) in [("--speeds", "20"), ("--roads", "1"), ("--length", "20")] {
        if !extra.iter().any(|a| a.starts_with(flag)) {
            args.push(flag);
            args.push(value);
        }
    }
    args.extend_from_slice(extra);
    args
}

/// A fresh scratch folder for one test (process id + test name), removed on drop.
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("suspgpu-cli-{}-{}", std::process::id(), test));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create scratch folder");
        Scratch(dir)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    pub fn file(&self, name: &str, contents: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, contents).expect("write scratch file");
        p
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 temp path")
}

pub fn json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout).unwrap_or_else(|e| panic!("stdout is not JSON ({e}):\n{stdout}"))
}

pub fn num(v: &serde_json::Value, key: &str) -> f64 {
    v.get(key)
        .unwrap_or_else(|| panic!("missing field {key:?} in {v}"))
        .as_f64()
        .unwrap_or_else(|| panic!("field {key:?} is not a number in {v}"))
}

pub fn results(v: &serde_json::Value) -> &Vec<serde_json::Value> {
    v["results"]
        .as_array()
        .unwrap_or_else(|| panic!("`results` is not an array: {v}"))
}

pub fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

/// Runs `cmd`; still running after `limit` (a hang) fails the test.
pub fn run_within(limit: Duration, cmd: &mut Command) -> Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{cmd:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}
