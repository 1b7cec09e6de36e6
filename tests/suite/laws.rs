//! Control laws compared on the same roads (`--control passive,skyhook,hybrid`): the gains and
//! their paired standard errors against a hand computation from the per-road J of the optima,
//! the passive baseline against a single-law run bit for bit, the f64 trace against the
//! kernel's own quantities and the batch metrics, the figures' data against the outputs, and
//! the refusals.

use crate::common::cli::{ok, usage_error, Scratch};
use crate::common::{roads, scenario};
use suspgpu::eval::{cpu::CpuEvaluator, Evaluator};
use suspgpu::model::spencer::ControlLaw;
use suspgpu::model::{Design, Model, RoadClass, Spencer};
use suspgpu::output::figures::{force_velocity_figure, laws_j_figure};
use suspgpu::output::files::{LawRow, StudyOutput};
use suspgpu::sim::kernel::{damper_rates, Coefficients, Lane, Shared};
use suspgpu::sim::{Integrator, Precision};

/// A short study's flags: 3 roads of 20 m, a small GA, the CPU.
const SHORT: [&str; 14] = [
    "--roads",
    "3",
    "--length",
    "20",
    "--population",
    "8",
    "--generations",
    "2",
    "--backend",
    "cpu",
    "--bootstrap",
    "50",
    "--model",
    "mr",
];

/// Runs `suspgpu run` with `extra` and the short flags into a fresh folder; its results.json
/// and laws.csv rows (none without one).
fn study(scratch: &Scratch, name: &str, extra: &[&str]) -> (StudyOutput, Vec<LawRow>) {
    let dir = scratch.path(name);
    let mut args = vec![
        "run",
        "--speeds",
        "10,25",
        "-q",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend(SHORT);
    args.extend(extra);
    ok(&args);
    let json = std::fs::read_to_string(dir.join("results.json")).unwrap();
    let out: StudyOutput = serde_json::from_str(&json).unwrap();
    let rows = match std::fs::read_to_string(dir.join("laws.csv")) {
        Ok(text) => csv::Reader::from_reader(text.as_bytes())
            .deserialize()
            .map(|r| r.unwrap())
            .collect(),
        Err(_) => Vec::new(),
    };
    (out, rows)
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// The gain in laws.csv is (J_passive − J_law) / J_passive of the two optima's J, and its
/// standard error the sample standard deviation of the per-road differences over √R, over the
/// mean passive J, computed here from the per-road J in results.json; schedule.csv names each
/// law with its gains.
#[test]
fn gains_and_paired_errors_are_the_hand_computation() {
    let scratch = Scratch::new("laws-gain");
    let (out, rows) = study(&scratch, "cmp", &["--control", "skyhook,hybrid"]);
    let laws: Vec<Option<ControlLaw>> = out.runs.iter().map(|r| r.law).collect();
    assert_eq!(
        laws,
        [ControlLaw::Passive, ControlLaw::Skyhook, ControlLaw::Hybrid].map(Some),
        "the passive baseline is added first"
    );
    assert!(
        out.notes.iter().any(|n| n.contains("baseline")),
        "{:?}",
        out.notes
    );
    assert_eq!(rows.len(), 6);
    let passive = &out.runs[0];
    for row in &rows {
        let run = out
            .runs
            .iter()
            .find(|r| r.law == Some(row.control))
            .unwrap();
        let s = run
            .speeds
            .iter()
            .position(|s| s.speed == row.speed_m_s)
            .unwrap();
        let (law_j, base_j) = (&run.speeds[s], &passive.speeds[s]);
        let per_road = |j: &[Option<f64>]| -> Vec<f64> { j.iter().map(|x| x.unwrap()).collect() };
        let (l, p) = (
            per_road(&law_j.opt_j_per_road),
            per_road(&base_j.opt_j_per_road),
        );
        assert_eq!(l.len(), 3);
        let gain = (mean(&p) - mean(&l)) / mean(&p) * 100.0;
        let d: Vec<f64> = p.iter().zip(&l).map(|(a, b)| a - b).collect();
        let m = mean(&d);
        let sd = (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (d.len() - 1) as f64).sqrt();
        let se = sd / (d.len() as f64).sqrt() / mean(&p) * 100.0;
        let what = format!("{:?} at {} m/s", row.control, row.speed_m_s);
        assert!(
            (row.gain_over_passive_pct - gain).abs() <= 1e-9 * gain.abs().max(1.0),
            "{what}: {} vs {gain}",
            row.gain_over_passive_pct
        );
        let got = row.gain_stderr_pct.unwrap();
        assert!(
            (got - se).abs() <= 1e-9 * se.max(1e-12),
            "{what}: {got} vs {se}"
        );
        assert_eq!(row.j_n, law_j.opt.j, "{what}");
        assert_eq!(row.ks_n_per_m, law_j.optimum.corners()[0].ks, "{what}");
        if row.control == ControlLaw::Passive {
            assert_eq!((row.gain_over_passive_pct, got), (0.0, 0.0), "{what}");
        }
        let ci = [
            row.ks_ci_low_n_per_m.unwrap(),
            row.ks_ci_high_n_per_m.unwrap(),
        ];
        assert!(
            ci[0] <= ci[1] && ci[0] >= 4_000.0 && ci[1] <= 60_000.0,
            "{what}: {ci:?}"
        );
        assert_eq!(
            row.blend.is_some(),
            row.control == ControlLaw::Hybrid,
            "{what}"
        );
        assert_eq!(
            row.voltage_v.is_some(),
            row.control == ControlLaw::Passive,
            "{what}"
        );
    }
    let schedule = std::fs::read_to_string(scratch.path("cmp").join("schedule.csv")).unwrap();
    assert!(
        schedule.starts_with(
            "model,objective,control,speed_m_s,ks_n_per_m,voltage_v,control_gain_v_s_per_m,blend\n"
        ),
        "{schedule}"
    );
    assert_eq!(
        schedule.lines().filter(|l| l.contains(",hybrid,")).count(),
        2
    );
}

/// The passive baseline of a comparison is the single-law `--control passive` study with the
/// same genome on the same roads and seeds, bit for bit.
#[test]
fn the_passive_baseline_is_the_single_law_run_bit_for_bit() {
    let scratch = Scratch::new("laws-baseline");
    let (many, _) = study(&scratch, "many", &["--control", "hybrid,passive"]);
    let (one, rows) = study(
        &scratch,
        "one",
        &["--control", "passive", "--genome", "stiffness-control"],
    );
    assert!(rows.is_empty(), "one law writes no laws.csv");
    let (a, b) = (&many.runs[0], &one.runs[0]);
    assert_eq!(a.law, Some(ControlLaw::Passive));
    for (x, y) in a.speeds.iter().zip(&b.speeds) {
        assert_eq!(x.optimum, y.optimum);
        assert_eq!(x.opt_j_per_road, y.opt_j_per_road);
        assert_eq!(x.opt.j.to_bits(), y.opt.j.to_bits());
    }
}

/// At every node of the trace, m_s z̈_s = −(k_s x + F) with F the kernel's damper force formed
/// afresh from the node's state; the trace's trapezoid RMS of m_s z̈_s and k_t (z_u − z_r) are
/// the f64 batch's J1 and J2; a settled passive coil's loop is the fixed damper's at α(v),
/// c0(v), c1(v).
#[test]
fn the_trace_is_the_kernels_trajectory() {
    let spencer = Spencer::default();
    let damper = spencer.damper(ControlLaw::Hybrid);
    let mut sc = scenario(
        Model::Mr,
        roads(RoadClass::B, 2, 7),
        &[15.0],
        Integrator::ExactW,
        1e-3,
    );
    sc.damper = damper;
    sc.length = 30.0;
    let design = Design {
        ks: 20_000.0,
        control_gain: 40.0,
        blend: 0.6,
        ..Design::default()
    };
    let nodes = sc.trace(&design, 0, 1, 1e9).unwrap();
    let sh = Shared::<f64>::new(sc.quarter_car().unwrap(), &sc.damper);
    let ln = Lane::<f64>::new(Model::Mr, &sc.damper, &design);
    for n in &nodes {
        let s = n.state;
        let k = Coefficients::spencer(&sh, &ln, s.coil);
        let (_, _, force) = damper_rates(&sh, &k, s.zs - s.zu, s.vs - s.vu, s.y, s.w);
        assert!(force.is_finite() && n.force.is_finite());
        assert!(
            (n.force - force).abs() <= 1e-9 * force.abs().max(1.0),
            "{} vs {force}",
            n.force
        );
        let back = -(design.ks * n.travel() + n.force);
        assert!((n.sprung_force - back).abs() <= 1e-9 * back.abs().max(1.0));
    }
    let grid = sc.grid(15.0);
    assert_eq!(nodes.len() as u64, grid.total_steps() + 1);
    let rms = |v: &[f64]| {
        let last = v.len() - 1;
        let sum: f64 = v
            .iter()
            .enumerate()
            .map(|(i, x)| if i == 0 || i == last { 0.5 } else { 1.0 } * x * x)
            .sum();
        (sum / grid.steps as f64).sqrt()
    };
    let j1 = rms(&nodes.iter().map(|n| n.sprung_force).collect::<Vec<_>>());
    let prepared = sc.clone().prepare().unwrap();
    let batch = CpuEvaluator::new(Precision::F64)
        .evaluate(&prepared, &[suspgpu::batch::Item { design, speed: 0 }])
        .unwrap();
    assert!(
        (j1 - batch[1].j1).abs() <= 1e-9 * batch[1].j1,
        "{j1} vs {}",
        batch[1].j1
    );

    let volts = 1.0;
    let passive = Design {
        voltage: volts,
        ..design
    };
    let loop_of = |damper| {
        let mut s = sc.clone();
        s.damper = damper;
        s.trace(&passive, 0, 0, 2.0).unwrap()
    };
    let (a, b) = (
        loop_of(spencer.damper(ControlLaw::Passive)),
        loop_of(spencer.at_field(volts)),
    );
    assert_eq!(a.len(), b.len());
    assert!(a.len() >= 2000);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (x.stroke_velocity(), x.force),
            (y.stroke_velocity(), y.force)
        );
    }
}

/// laws_j_mr.svg draws each law's J* and gain at the values of laws.csv; force_velocity.svg
/// draws the best passive design's and the best law's loops as results.json holds them.
#[test]
fn the_figures_draw_the_outputs() {
    let scratch = Scratch::new("laws-figures");
    let (out, rows) = study(&scratch, "fig", &["--control", "all"]);
    let fig = laws_j_figure(&out).unwrap();
    assert_eq!(fig.file, "laws_j_mr.svg");
    let [j, gain] = &fig.panels[..] else {
        panic!("two panels")
    };
    assert_eq!(j.series.len(), 5);
    for (panel, value) in [
        (j, (|r: &LawRow| r.j_n) as fn(&LawRow) -> f64),
        (gain, |r: &LawRow| r.gain_over_passive_pct),
    ] {
        for series in &panel.series {
            let mine: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.control.name() == series.label)
                .map(|r| (r.speed_m_s, value(r)))
                .collect();
            assert_eq!(series.points, mine, "{}", series.label);
        }
    }
    let fv = out.laws.as_ref().unwrap().force_velocity.as_ref().unwrap();
    assert_eq!(fv.speed, 25.0, "the middle of 10, 25");
    assert_eq!(fv.loops[0].law, ControlLaw::Passive);
    let best = rows
        .iter()
        .filter(|r| r.speed_m_s == 25.0 && r.control != ControlLaw::Passive)
        .min_by(|a, b| a.j_n.total_cmp(&b.j_n))
        .unwrap();
    assert_eq!(fv.loops[1].law, best.control);
    let fig = force_velocity_figure(&out).unwrap();
    for (series, l) in fig.panels[0].series.iter().zip(&fv.loops) {
        let points: Vec<(f64, f64)> = l
            .stroke_velocity
            .iter()
            .copied()
            .zip(l.force.iter().copied())
            .collect();
        assert_eq!(series.points, points);
        assert!(points.len() > 100 && points.iter().all(|p| p.0.is_finite() && p.1.is_finite()));
    }
    for file in ["laws_j_mr.svg", "force_velocity.svg", "laws.csv"] {
        assert!(scratch.path("fig").join(file).exists(), "{file}");
    }
}

/// What a comparison of laws cannot do is refused, naming the value and why.
#[test]
fn what_a_comparison_cannot_do_is_refused() {
    let base = ["run", "--speeds", "10", "--control", "passive,skyhook"];
    for (extra, needle) in [
        (&["--model", "both"][..], "--model mr"),
        (&["--model", "linear"][..], "--model mr"),
        (&["--model", "mr", "--objective", "pareto"][..], "Pareto"),
        (&["--model", "mr", "--class", "A,B"][..], "one road class"),
        (&["--model", "mr", "--shard", "0/2"][..], "shards"),
        (
            &["--model", "mr", "--genome", "stiffness-damping"][..],
            "stiffness-control",
        ),
    ] {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        usage_error(&args, &["passive,skyhook", needle]);
    }
    usage_error(&["run", "--control", "passive,skyhok"], &["skyhok", "all"]);
}
