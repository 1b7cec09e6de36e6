//! Batch evaluation of a design table: `eval --designs` against one `eval --ks ... --json` per
//! design (bit for bit on the CPU path), per-road rows, standard input, JSON lines, `--out`
//! written atomically, bad rows named with nothing written; and the library's chunking.

use crate::common::cli::*;
use std::collections::HashMap;
use suspgpu::config::Config;
use suspgpu::designs::{DesignEvaluator, Metric};
use suspgpu::eval::select::Backend;
use suspgpu::model::{Design, Model};

/// A tiny time-domain workload on the CPU.
const SMALL: [&str; 10] = [
    "--backend",
    "cpu",
    "--speeds",
    "10,20",
    "--roads",
    "3",
    "--length",
    "20",
    "--seed",
    "7",
];

/// The CSV's rows as maps from column name to field.
fn csv_rows(text: &str) -> Vec<HashMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn field(row: &HashMap<String, String>, name: &str) -> f64 {
    row[name]
        .parse()
        .unwrap_or_else(|_| panic!("{name} = {:?} is not a number in {row:?}", row[name]))
}

/// The columns after the genes.
const METRICS: &str =
    "road,J_N,J1_N,J2_N,J_stderr_N,travel_rms_m,travel_peak_m,lift_off_fraction,failed";

/// Column of `eval --designs` and the field of `eval --json` it must equal.
const SAME: [(&str, &str); 8] = [
    ("J_N", "J"),
    ("J1_N", "J1"),
    ("J2_N", "J2"),
    ("J_stderr_N", "J_stderr"),
    ("travel_rms_m", "travel_rms"),
    ("travel_peak_m", "travel_peak"),
    ("lift_off_fraction", "lift_off_fraction"),
    ("failed", "failed"),
];

/// Checks every (design, speed) row of `eval --designs` against `eval` of that design alone.
fn assert_rows_equal_eval(
    rows: &[HashMap<String, String>],
    extra: &[&str],
    per_design: &[Vec<&str>],
) {
    let speeds = 2;
    assert_eq!(rows.len(), per_design.len() * speeds);
    for (d, flags) in per_design.iter().enumerate() {
        let one = json(&ok(&[&["eval", "--json"][..], extra, flags].concat()));
        for (k, r) in results(&one).iter().enumerate() {
            let row = &rows[d * speeds + k];
            assert_eq!(field(row, "design"), d as f64);
            assert_eq!(field(row, "speed_m_s"), num(r, "speed"));
            for (col, key) in SAME {
                assert_eq!(
                    field(row, col).to_bits(),
                    num(r, key).to_bits(),
                    "design {d} speed {k}: {col} = {} but eval gives {key} = {}",
                    row[col],
                    r[key]
                );
            }
        }
    }
}

#[test]
fn mr_designs_equal_eval_bit_for_bit() {
    let dir = Scratch::new("designs_mr");
    let table = dir.file(
        "d.csv",
        "ks,damper_scale\n16000,1\n# a comment line\n 8000 , 0.5\n40000,3\n",
    );
    let out = ok(&[&["eval", "--designs", s(&table)][..], &SMALL].concat());
    assert!(
        out.starts_with(&format!("design,speed_m_s,ks_N_m,damper_scale,{METRICS}\n")),
        "{out}"
    );
    let designs = [
        vec!["--ks", "16000", "--damper-scale", "1"],
        vec!["--ks", "8000", "--damper-scale", "0.5"],
        vec!["--ks", "40000", "--damper-scale", "3"],
    ];
    assert_rows_equal_eval(&csv_rows(&out), &SMALL, &designs);
}

#[test]
fn linear_designs_equal_eval_in_both_domains() {
    let dir = Scratch::new("designs_linear");
    // A missing c takes --c.
    let table = dir.file("d.csv", "ks,c\n16000,1425\n12000,\n30000,4000\n");
    let designs = [
        vec!["--ks", "16000", "--c", "1425"],
        vec!["--ks", "12000", "--c", "900"],
        vec!["--ks", "30000", "--c", "4000"],
    ];
    for method in ["time", "freq"] {
        let extra = [&SMALL[..], &["--model", "linear", "--method", method]].concat();
        let out = ok(&[&["eval", "--designs", s(&table), "--c", "900"][..], &extra].concat());
        let rows = csv_rows(&out);
        assert_eq!(field(&rows[2], "c_N_s_m"), 900.0);
        assert_rows_equal_eval(&rows, &extra, &designs);
    }
}

/// The results carry the genes the model and its law read and no other: a c echoed under the
/// MR model, or a damper scale under the linear one, would read as if it had run.
#[test]
fn the_results_carry_only_the_genes_the_model_reads() {
    let dir = Scratch::new("designs_genes");
    let header = |table: &str, flags: &[&str]| {
        let file = dir.file("g.csv", table);
        let out = ok(&[&["eval", "--designs", s(&file)][..], &SMALL, flags].concat());
        out.lines().next().expect("a header").to_string()
    };
    let genes = |names: &str| format!("design,speed_m_s,ks_N_m,{names}{METRICS}");
    assert_eq!(header("ks\n16000\n", &[]), genes("damper_scale,"));
    for method in ["time", "freq"] {
        let linear = ["--model", "linear", "--method", method];
        assert_eq!(header("ks,c\n16000,900\n", &linear), genes("c_N_s_m,"));
        assert_eq!(header("ks\n16000\n", &linear), genes("c_N_s_m,"));
    }
    let hybrid = ["--control", "hybrid"];
    assert_eq!(
        header("ks,blend\n16000,0.3\n", &hybrid),
        genes("damper_scale,control_gain_V_s_m,blend,")
    );
    assert_eq!(
        header("ks\n16000\n", &["--control", "passive"]),
        genes("damper_scale,voltage_V,")
    );
    assert_eq!(
        header("ks\n16000\n", &["--control", "skyhook"]),
        genes("damper_scale,")
    );
    let file = dir.file("j.csv", "ks,blend\n16000,0.3\n");
    let jsonl = ok(&[
        &["eval", "--designs", s(&file), "--format", "jsonl"][..],
        &SMALL,
        &hybrid,
    ]
    .concat());
    let line = json(jsonl.lines().next().expect("a line"));
    assert_eq!(num(&line, "blend"), 0.3);
    assert_eq!(num(&line, "control_gain_V_s_m"), 50.0);
    assert!(
        line.get("c_N_s_m").is_none() && line.get("voltage_V").is_none(),
        "{line}"
    );
}

#[test]
fn per_road_rows_follow_each_mean() {
    let dir = Scratch::new("designs_per_road");
    let table = dir.file("d.csv", "ks\n16000\n25000\n");
    let out = ok(&[&["eval", "--designs", s(&table), "--per-road"][..], &SMALL].concat());
    let rows = csv_rows(&out);
    let (speeds, roads) = (2, 3);
    assert_eq!(rows.len(), 2 * speeds * (1 + roads), "{out}");
    for (d, ks) in ["16000", "25000"].iter().enumerate() {
        let one = json(&ok(&[&["eval", "--json", "--ks", ks][..], &SMALL].concat()));
        for (k, r) in results(&one).iter().enumerate() {
            let block = &rows[(d * speeds + k) * (1 + roads)..][..1 + roads];
            assert_eq!(block[0]["road"], "", "the mean comes first");
            let realisations = r["realisations"].as_array().expect("realisations");
            for (road, (row, m)) in block[1..].iter().zip(realisations).enumerate() {
                assert_eq!(field(row, "road"), road as f64);
                assert_eq!(row["J_stderr_N"], "");
                assert_eq!(field(row, "J1_N"), num(m, "J1"));
                assert_eq!(field(row, "J2_N"), num(m, "J2"));
                let j = 0.15 * num(m, "J1") + 0.85 * num(m, "J2");
                assert_eq!(field(row, "J_N"), j);
                assert_eq!(field(row, "failed"), 0.0);
            }
            // The mean row is the mean of its roads.
            let mean = block[1..].iter().map(|r| field(r, "J_N")).sum::<f64>() / roads as f64;
            assert!(rel_close(field(&block[0], "J_N"), mean, 1e-12));
            let peak = block[1..]
                .iter()
                .map(|r| field(r, "travel_peak_m"))
                .fold(0.0, f64::max);
            assert_eq!(field(&block[0], "travel_peak_m"), peak);
        }
    }
}

#[test]
fn stdin_jsonl_and_out_file_carry_the_same_numbers() {
    let dir = Scratch::new("designs_io");
    let table = "ks,damper_scale\n16000,1\n9000,2\n";
    let file = dir.file("d.csv", table);
    let csv = ok(&[&["eval", "--designs", s(&file)][..], &SMALL].concat());

    let args = [&["eval", "--designs", "-"][..], &SMALL].concat();
    let mut child = cmd(&args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("spawn suspgpu");
    use std::io::Write;
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(table.as_bytes())
        .expect("write stdin");
    let piped = child.wait_with_output().expect("wait");
    assert_eq!(piped.status.code(), Some(0));
    assert_eq!(
        text(&piped.stdout),
        csv,
        "standard input and the file differ"
    );

    let jsonl = ok(&[
        &["eval", "--designs", s(&file), "--format", "jsonl"][..],
        &SMALL,
    ]
    .concat());
    let lines: Vec<serde_json::Value> = jsonl.lines().map(json).collect();
    let rows = csv_rows(&csv);
    assert_eq!(lines.len(), rows.len());
    for (l, r) in lines.iter().zip(&rows) {
        for (col, _) in SAME {
            assert_eq!(num(l, col), field(r, col), "{col}: {l} vs {r:?}");
        }
        assert!(l["road"].is_null() && l["design"].is_u64(), "{l}");
    }

    let out = dir.path("results.csv");
    let printed = ok(&[
        &["eval", "--designs", s(&file), "--out", s(&out)][..],
        &SMALL,
    ]
    .concat());
    assert!(printed.is_empty(), "--out printed {printed}");
    assert_eq!(std::fs::read_to_string(&out).expect("results.csv"), csv);
}

#[test]
fn bad_rows_are_named_and_nothing_is_written() {
    let dir = Scratch::new("designs_bad");
    let out = dir.path("results.csv");
    std::fs::write(&out, "previous results\n").expect("write");
    let cases: [(&str, &[&str]); 9] = [
        (
            "ks,damper_scale\n16000,1\n16000,-5\n",
            &[":3:", "column damper_scale", "invalid damper_scale = -5"],
        ),
        (
            "ks\n0\n",
            &[":2:", "column ks", "invalid ks = 0", "> 0 N/m"],
        ),
        (
            "ks,damper_scale\n16000,NaN\n",
            &[":2:", "column damper_scale", "NaN"],
        ),
        (
            "ks\n16000\nabc\n",
            &[":3:", "column ks", "'abc' is not a number"],
        ),
        ("ks\n1e400\n", &[":2:", "column ks", "inf"]),
        (
            "ks,cc\n16000,1\n",
            &[":2:", "unknown field `cc`", "`damper_scale`"],
        ),
        ("c\n1000\n", &[":2:", "missing field `ks`"]),
        ("ks,c\n16000,1,2\n", &[":2:", "3 columns", "header has 2"]),
        ("ks\n", &[":1:", "no designs"]),
    ];
    for (i, (table, needles)) in cases.iter().enumerate() {
        let file = dir.file(&format!("bad{i}.csv"), table);
        let args = [
            &["eval", "--designs", s(&file), "--out", s(&out)][..],
            &SMALL,
        ]
        .concat();
        let line = usage_error(&args, needles);
        assert!(line.contains(s(&file)), "the file is not named: {line}");
        assert_eq!(
            std::fs::read_to_string(&out).expect("out"),
            "previous results\n"
        );
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path("")).expect("dir").collect();
    assert_eq!(
        leftovers.len(),
        cases.len() + 1,
        "a temporary file was left behind"
    );
    // Flags that make no sense with a table, or without one.
    let file = dir.file("ok.csv", "ks\n16000\n");
    for flag in [&["--ks", "1"][..], &["--json"], &["--check-accuracy"]] {
        let args = [&["eval", "--designs", s(&file)][..], flag].concat();
        usage_error(&args, &["cannot be used with"]);
    }
    usage_error(&["eval", "--per-road"], &["not provided"]);
    usage_error(&["eval", "--format", "jsonl"], &["not provided"]);
    usage_error(
        &[
            "eval",
            "--designs",
            s(&file),
            "--model",
            "linear",
            "--per-road",
        ],
        &["per-road", "--method time"],
    );
}

/// The library: one call over more designs than one chunk holds equals the same designs in two
/// calls split elsewhere (bit for bit on the CPU), with the shapes the Python package exposes.
#[test]
fn chunks_stitch_into_one_batch() {
    let mut cfg = Config {
        speeds: suspgpu::config::Speeds::parse("20").unwrap(),
        ..Config::default()
    };
    cfg.road.realisations = 8;
    cfg.road.length = 0.5;
    cfg.integration.dt = Some(5e-3);
    let mut ev = DesignEvaluator::open(&cfg, Model::Mr, Backend::Cpu, None).unwrap();
    // 70 000 designs × 8 roads: more trajectories than one chunk (2^19).
    let designs: Vec<Design> = (0..70_000)
        .map(|i| cfg.vehicle.design(5_000.0 + i as f64))
        .collect();
    let all = ev.evaluate(&designs).unwrap();
    let (a, b) = designs.split_at(12_345);
    let (a, b) = (ev.evaluate(a).unwrap(), ev.evaluate(b).unwrap());
    assert_eq!(all.summaries.len(), designs.len());
    assert_eq!(all.per_road.len(), designs.len() * 8);
    assert_eq!(all.summary(Metric::J).len(), designs.len());
    assert_eq!(all.road(Metric::J1).len(), designs.len() * 8);
    assert_eq!(all.summaries, [a.summaries, b.summaries].concat());
    assert_eq!(all.per_road, [a.per_road, b.per_road].concat());
    assert!(all.summaries.iter().all(|s| s.failed == 0 && s.j > 0.0));
    // A bad design is named by its index, and nothing runs.
    let mut bad = designs[..3].to_vec();
    bad[2].damping = -1.0;
    let e = ev.evaluate(&bad).unwrap_err().to_string();
    assert!(e.contains("invalid c[2] = -1"), "{e}");
}

/// A table whose per-road metrics would exceed the memory limit is refused as one evaluation,
/// up front; part by part (what `eval --designs` does) it runs holding one part of at most 2^19
/// trajectories at a time.
#[test]
fn a_table_past_the_memory_limit_runs_part_by_part() {
    let mut cfg = Config {
        speeds: suspgpu::config::Speeds::parse("20").unwrap(),
        ..Config::default()
    };
    cfg.road.realisations = 1_000;
    cfg.road.length = 0.5;
    cfg.integration.dt = Some(5e-3);
    let mut ev = DesignEvaluator::open(&cfg, Model::Mr, Backend::Cpu, None).unwrap();
    // 30 000 designs × 1 000 roads × 72 B: 2.16 GB of per-road metrics, above 2.15 GB.
    let designs: Vec<Design> = (0..30_000)
        .map(|i| cfg.vehicle.design(5_000.0 + i as f64))
        .collect();
    let e = ev.evaluate(&designs).unwrap_err().to_string();
    assert!(e.contains("above the limit of 2.15 GB"), "{e}");
    let mut parts = Vec::new();
    let stopped = ev.evaluate_parts(&designs, &mut |part| {
        parts.push((part.first, part.end(), part.per_road.len()));
        match parts.len() {
            1 => Ok(()),
            _ => Err(suspgpu::Error::invalid("test", "stop", "after two parts")),
        }
    });
    assert!(stopped.is_err());
    assert_eq!(parts, [(0, 524, 524_000), (524, 1_048, 524_000)]);
}
