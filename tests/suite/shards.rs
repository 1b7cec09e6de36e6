//! Shards: `run --shard K/N` runs a deterministic share of the study's units, and `merge` joins
//! the shards' folders into the unsharded study's results, bit for bit.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const STUDY: &[&str] = &[
    "run",
    "--speeds",
    "10:30",
    "--roads",
    "3",
    "--length",
    "30",
    "--population",
    "8",
    "--generations",
    "4",
    "--bootstrap",
    "30",
    "--backend",
    "cpu",
    "-q",
];

fn suspgpu(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(args)
        .arg("-o")
        .arg(dir)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("suspgpu-shards-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// results.json's runs (without wall times) and notes.
fn results(dir: &Path) -> (serde_json::Value, serde_json::Value) {
    let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for run in json["runs"].as_array_mut().unwrap() {
        run.as_object_mut().unwrap().remove("wall_s");
    }
    (json["runs"].clone(), json["notes"].clone())
}

/// `study` whole and as `n` shards merged: the two output folders and the merge's arguments.
fn whole_and_merged(study: &[&str], name: &str, n: usize) -> (PathBuf, PathBuf, Vec<String>) {
    let whole = scratch(&format!("{name}-whole"));
    let o = suspgpu(study, &whole);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let shards: Vec<PathBuf> = (0..n)
        .map(|k| {
            let dir = scratch(&format!("{name}-s{k}"));
            let shard = format!("{k}/{n}");
            let o = suspgpu(&[study, &["--shard", &shard]].concat(), &dir);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            dir
        })
        .collect();
    let merged = scratch(&format!("{name}-merged"));
    let mut args = vec!["merge".to_string()];
    args.extend(shards.iter().map(|d| d.display().to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = suspgpu(&refs, &merged);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(results(&merged), results(&whole));
    for file in ["results.csv", "schedule.csv"] {
        assert_eq!(
            std::fs::read_to_string(merged.join(file)).unwrap(),
            std::fs::read_to_string(whole.join(file)).unwrap(),
            "{file}"
        );
    }
    (whole, merged, args)
}

#[test]
fn merged_shards_are_the_unsharded_study() {
    let (_, _, args) = whole_and_merged(STUDY, "one-class", 3);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    // Two of three shards, or one twice, are not the study.
    let missing = suspgpu(&refs[..3], &scratch("missing"));
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("shard 2/3 is missing"));
    let twice = suspgpu(&[refs[0], refs[1], refs[1], refs[2]], &scratch("twice"));
    assert!(String::from_utf8_lossy(&twice.stderr).contains("repeats shard"));
}

/// Over several road classes the units are model × objective × class × speed: 4 shards of
/// 2 models × 2 classes × 5 speeds split (speed, class) slots of one run across shards, and the
/// merge puts every slot back in study order.
#[test]
fn merged_shards_of_several_classes_are_the_unsharded_study() {
    let study = [STUDY, &["--class", "A,C"]].concat();
    let (whole, _, _) = whole_and_merged(&study, "classes", 4);
    let schedule = std::fs::read_to_string(whole.join("schedule.csv")).unwrap();
    assert!(schedule.starts_with("model,objective,class,speed_m_s,"));
    assert_eq!(schedule.lines().filter(|l| l.contains(",C,")).count(), 10);
}

/// A Pareto study in shards: each shard runs the fronts of its own units' speeds (NSGA-II seeded
/// by the speed's place in the study), and the merge puts the fronts back in study order, bit
/// for bit the unsharded study's pareto.csv.
#[test]
fn merged_shards_of_a_pareto_study_are_the_unsharded_fronts() {
    let config = scratch("pareto.toml");
    std::fs::write(&config, "[search.nsga2]\npopulation = 8\ngenerations = 3\n").unwrap();
    let pareto = [
        "--objective",
        "pareto",
        "--config",
        config.to_str().unwrap(),
    ];
    let study = [STUDY, &pareto].concat();
    let (whole, merged, _) = whole_and_merged(&study, "pareto", 3);
    let fronts = |d: &Path| std::fs::read_to_string(d.join("pareto.csv")).unwrap();
    assert_eq!(fronts(&merged), fronts(&whole));
    assert!(fronts(&whole)
        .lines()
        .any(|l| l.starts_with("mr,30.0,front,")));
}

#[test]
fn shard_from_slurm_and_kubernetes_variables() {
    let slurm = scratch("slurm");
    let o = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args([STUDY, &["--shard", "--model", "linear"]].concat())
        .arg("-o")
        .arg(&slurm)
        .env("SLURM_ARRAY_TASK_ID", "3")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(slurm.join("results.json")).unwrap())
            .unwrap();
    assert_eq!(
        json["config"]["study"]["shard"],
        serde_json::json!({"index": 2, "count": 3})
    );
    let k8s = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args([STUDY, &["--shard", "--model", "linear"]].concat())
        .arg("-o")
        .arg(scratch("k8s"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env("JOB_COMPLETION_INDEX", "1")
        .output()
        .unwrap();
    assert_eq!(
        k8s.status.code(),
        Some(2),
        "JOB_COMPLETION_INDEX needs --shards N"
    );
    assert!(String::from_utf8_lossy(&k8s.stderr).contains("--shards"));
}

/// The half car's study in shards: its per-axle genes, grid-bootstrap intervals and ride
/// frequencies merge back as the unsharded study's, bit for bit.
#[test]
fn merged_shards_of_the_half_car_are_the_unsharded_study() {
    let study = [STUDY, &["--vehicle", "half-car"]].concat();
    let (whole, _, _) = whole_and_merged(&study, "half-car", 2);
    let schedule = std::fs::read_to_string(whole.join("schedule.csv")).unwrap();
    assert!(schedule.starts_with("model,objective,speed_m_s,kf_n_per_m,kr_n_per_m,"));
}
