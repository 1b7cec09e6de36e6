//! The GPU evaluator: shader validation and struct layouts (plain CPU tests, no adapter), GPU
//! against CPU equivalence on whatever adapter wgpu finds (lavapipe in CI), independence of the
//! steps per dispatch and of batch splitting, the step-counter check, the road cache, backend
//! selection and the CPU fallback.
//!
//! Tests that need an adapter and find none print "SKIPPED: no GPU adapter" and pass, unless
//! `SUSPGPU_REQUIRE_GPU=1` (CI sets it), where they fail.

use crate::common::{
    assert_none_failed, items, max_abs, max_or_nan, max_rel, prepare, roads, scenario, spaced,
};
use std::sync::OnceLock;
use suspgpu::batch::{Item, Prepared};
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::eval::gpu::{
    layout, source, Fault, GpuConfig, GpuEvaluator, StepsPerDispatch, MAX_STEPS_PER_DISPATCH,
    SHADER,
};
use suspgpu::eval::select::{
    self, adapter_table, find_adapter, list_adapters_with, open_with, Backend, Fallback, Options,
};
use suspgpu::eval::Evaluator;
use suspgpu::model::{BoucWen, ControlLaw, Design, Model, RoadClass, Spencer, VehicleKind};
use suspgpu::sim::{Integrator, Precision};
use suspgpu::Error;

// ---------------------------------------------------------------------------------------------
// Helpers

/// One device for the whole test process (as one run of suspgpu has one); each test builds its
/// own evaluator on it.
fn device() -> Option<&'static (wgpu::Device, wgpu::Queue, wgpu::AdapterInfo)> {
    static DEVICE: OnceLock<Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), String>> =
        OnceLock::new();
    let d = DEVICE.get_or_init(|| {
        let filter = std::env::var("SUSPGPU_TEST_ADAPTER").ok();
        let (adapter, _) = find_adapter(filter.as_deref(), false).map_err(|e| e.to_string())?;
        let (device, queue) =
            suspgpu::eval::gpu::request_device(&adapter).map_err(|e| e.to_string())?;
        Ok((device, queue, adapter.get_info()))
    });
    match d {
        Ok(d) => Some(d),
        Err(e) => {
            if std::env::var("SUSPGPU_REQUIRE_GPU").is_ok_and(|v| v.trim() == "1") {
                panic!("SUSPGPU_REQUIRE_GPU=1 but there is no GPU adapter: {e}");
            }
            // Straight to stderr, past the harness's capture, so that it shows for passing tests.
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "SKIPPED: no GPU adapter ({e}); set SUSPGPU_REQUIRE_GPU=1 to fail instead"
            );
            None
        }
    }
}

/// An evaluator on the shared device, holding the lock that serialises the GPU tests: the
/// device's error and loss callbacks are device-wide, so a deliberate fault in one test must not
/// be seen by another running beside it.
pub(crate) struct Serial {
    pub(crate) _turn: std::sync::MutexGuard<'static, ()>,
    pub(crate) gpu: GpuEvaluator,
}

impl std::ops::Deref for Serial {
    type Target = GpuEvaluator;
    fn deref(&self) -> &GpuEvaluator {
        &self.gpu
    }
}

impl std::ops::DerefMut for Serial {
    fn deref_mut(&mut self) -> &mut GpuEvaluator {
        &mut self.gpu
    }
}

/// A GPU evaluator with `config` on the shared device, or None (skipped).
pub(crate) fn gpu(config: GpuConfig) -> Option<Serial> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let (device, queue, info) = device()?;
    Some(Serial {
        _turn: turn,
        gpu: GpuEvaluator::new(device.clone(), queue.clone(), info.clone(), config).unwrap(),
    })
}

// ---------------------------------------------------------------------------------------------
// Shader validation and layouts: no adapter needed.

fn shader_files() -> Vec<(std::path::PathBuf, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut out: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "wgsl"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect();
    out.sort();
    out
}

fn parse(path: &str, text: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(text)
        .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(text, path)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{}", e.emit_to_string_with_path(text, path)));
    module
}

/// Every vehicle's shader, named for errors, parsed and validated.
fn vehicle_shaders() -> Vec<(VehicleKind, naga::Module)> {
    <VehicleKind as clap::ValueEnum>::value_variants()
        .iter()
        .map(|&v| {
            (
                v,
                parse(&format!("vehicle.wgsl ({})", v.name()), &source(v)),
            )
        })
        .collect()
}

/// The vehicle shader is what the evaluator embeds; it is only WGSL once written out for a
/// vehicle (every vehicle's validates), and the quarter car's keeps the file's lines.
#[test]
fn every_shader_parses_and_validates() {
    let files = shader_files();
    let v = files
        .iter()
        .find(|(p, _)| p.ends_with("vehicle.wgsl"))
        .expect("shaders/vehicle.wgsl");
    assert_eq!(v.1, SHADER);
    for (path, text) in files.iter().filter(|(p, _)| !p.ends_with("vehicle.wgsl")) {
        parse(&path.display().to_string(), text);
    }
    assert!(naga::front::wgsl::parse_str(SHADER).is_err());
    assert_eq!(vehicle_shaders().len(), 2);
    let quarter = source(VehicleKind::QuarterCar);
    assert_eq!(quarter.lines().count(), SHADER.lines().count());
    let directive = |l: &str| l.trim_start().starts_with("#per_corner");
    assert!(!quarter.lines().any(directive));
    assert!(!source(VehicleKind::HalfCar).lines().any(directive));
}

#[test]
fn shader_has_the_entry_point_and_constants_the_host_uses() {
    for (vehicle, m) in vehicle_shaders() {
        let ep = m
            .entry_points
            .iter()
            .find(|e| e.name == "integrate")
            .expect("entry point integrate");
        assert_eq!(ep.stage, naga::ShaderStage::Compute);
        let overrides: Vec<&str> = m
            .overrides
            .iter()
            .filter_map(|(_, o)| o.name.as_deref())
            .collect();
        for name in ["WG", "STEPPER", "BACK_TANH", "LAW", "WK"] {
            assert!(
                overrides.contains(&name),
                "{vehicle:?}: override {name} missing: {overrides:?}"
            );
        }
    }
}

#[test]
fn host_structs_match_the_shader_layout() {
    for (vehicle, m) in vehicle_shaders() {
        structs_match(vehicle, &m);
    }
}

/// The layouts of [`layout::table`] for `vehicle` against its shader's.
fn structs_match(vehicle: VehicleKind, m: &naga::Module) {
    let gctx = m.to_ctx();
    for host in layout::table(vehicle) {
        let ty = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(host.name))
            .unwrap_or_else(|| panic!("WGSL struct {} missing", host.name))
            .1;
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{} is not a struct", host.name)
        };
        assert_eq!(
            *span as usize, host.size,
            "{vehicle:?}: size of {} (WGSL {span}, Rust {})",
            host.name, host.size
        );
        let wgsl: Vec<(String, usize, usize)> = members
            .iter()
            .map(|mem| {
                (
                    mem.name.clone().unwrap(),
                    mem.offset as usize,
                    m.types[mem.ty].inner.size(gctx) as usize,
                )
            })
            .collect();
        let rust: Vec<(String, usize, usize)> = host
            .members
            .iter()
            .map(|&(n, o, s)| (n.to_string(), o, s))
            .collect();
        assert_eq!(wgsl, rust, "{vehicle:?}: members of {}", host.name);
    }
}

#[test]
fn config_is_validated() {
    let bad = |c: GpuConfig| c.validate().is_err();
    assert!(GpuConfig::default().validate().is_ok());
    for steps in [
        StepsPerDispatch::Fixed(0),
        StepsPerDispatch::Fixed(65_535),
        StepsPerDispatch::Budget(std::time::Duration::ZERO),
    ] {
        assert!(bad(GpuConfig {
            steps_per_dispatch: steps,
            ..GpuConfig::default()
        }));
    }
    assert!(bad(GpuConfig {
        workgroup_size: Some(0),
        ..GpuConfig::default()
    }));
}

// ---------------------------------------------------------------------------------------------
// GPU against CPU

/// Per trajectory, the GPU (f32) against the CPU in f32 and in f64, on `its` of `p`: no
/// trajectory fails on any path, and the differences are within the tolerances stated below.
/// Returns the largest relative differences of J1 and J2 against f32, then against f64.
fn against_cpu(what: &str, g: &mut GpuEvaluator, p: &Prepared, its: &[Item]) -> [f64; 4] {
    let got = g.evaluate(p, its).unwrap();
    let f32s = CpuEvaluator::new(Precision::F32).evaluate(p, its).unwrap();
    let f64s = CpuEvaluator::new(Precision::F64).evaluate(p, its).unwrap();
    assert_eq!(got.len(), its.len() * p.realisations(), "{what}");
    assert_none_failed(&format!("{what}, GPU"), &got);
    assert_none_failed(&format!("{what}, CPU f32"), &f32s);
    assert_none_failed(&format!("{what}, CPU f64"), &f64s);
    for (i, (a, b)) in got.iter().zip(&f32s).enumerate() {
        assert_eq!(a.steps, b.steps, "{what}: steps of trajectory {i}");
    }
    // f32 against f32: the same arithmetic up to fused and reordered operations.
    let j1 = max_rel(&got, &f32s, |m| m.j1);
    let j2 = max_rel(&got, &f32s, |m| m.j2);
    // Travel x = z_s - z_u cancels in f32 (z ~ cm, x ~ mm): looser.
    let tr = max_rel(&got, &f32s, |m| m.travel_rms);
    let pk = max_rel(&got, &f32s, |m| m.travel_peak);
    // A node that sits on the lift-off threshold may flip: a few nodes' weight.
    let lift = max_abs(&got, &f32s, |m| m.lift_off_fraction);
    // f32 against f64 at the same step: the accuracy bound of the f32 path.
    let j1_64 = max_rel(&got, &f64s, |m| m.j1);
    let j2_64 = max_rel(&got, &f64s, |m| m.j2);
    // The ISO 2631-1 a_w: the Wk cascade on both backends, held to J1's tolerances.
    let aw = max_rel(&got, &f32s, |m| m.a_w);
    let aw_64 = max_rel(&got, &f64s, |m| m.a_w);
    eprintln!(
        "{what}: gpu vs cpu f32: J1 {j1:.2e} J2 {j2:.2e} a_w {aw:.2e} travel_rms {tr:.2e} peak {pk:.2e} lift {lift:.1e}; vs cpu f64: J1 {j1_64:.2e} J2 {j2_64:.2e} a_w {aw_64:.2e}"
    );
    for (path, ms) in [("GPU", &got), ("CPU f32", &f32s), ("CPU f64", &f64s)] {
        assert!(
            ms.iter().all(|m| m.a_w.is_finite() && m.a_w > 0.0),
            "{what}, {path}: a_w not a positive number"
        );
    }
    assert!(
        aw <= 1e-5 && aw_64 <= 1e-4,
        "{what}: a_w GPU vs CPU f32 {aw:e}, vs f64 {aw_64:e}"
    );
    assert!(
        j1 <= 1e-5 && j2 <= 1e-5,
        "{what}: GPU vs CPU f32 J1 {j1:e} J2 {j2:e}"
    );
    assert!(
        tr <= 1e-4 && pk <= 1e-4,
        "{what}: travel {tr:e} peak {pk:e}"
    );
    assert!(
        lift <= 1e-3,
        "{what}: lift-off fraction differs by {lift:e}"
    );
    assert!(
        j1_64 <= 1e-4 && j2_64 <= 1e-4,
        "{what}: GPU vs CPU f64 J1 {j1_64:e} J2 {j2_64:e}"
    );
    [j1, j2, j1_64, j2_64]
}

/// [`against_cpu`] on classes A and C: 32 k_s values 4 000..60 000 N/m x speeds 10, 20, 30,
/// 40 m/s x 2 roads x 2 classes = 512 trajectories.
fn equivalence(model: Model, integrator: Integrator) {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let speeds = [10.0, 20.0, 30.0, 40.0];
    let its = items(&spaced(32, 4_000.0, 60_000.0), speeds.len());
    let mut worst = [0.0f64; 4];
    let mut trajectories = 0;
    for (class, seed) in [(RoadClass::A, 11), (RoadClass::C, 12)] {
        let dt = match (integrator, class) {
            (Integrator::ExactW, _) => Integrator::ExactW.default_dt(None),
            (Integrator::Rk4, RoadClass::C) => 5e-5,
            (Integrator::Rk4, _) => 1e-4,
        };
        let p = prepare(scenario(
            model,
            roads(class, 2, seed),
            &speeds,
            integrator,
            dt,
        ));
        trajectories += its.len() * p.realisations();
        let what = format!("{model:?} {} class {class:?} dt {dt:e}", integrator.name());
        let diffs = against_cpu(&what, &mut g, &p, &its);
        worst = std::array::from_fn(|i| max_or_nan([worst[i], diffs[i]]));
    }
    assert_eq!(trajectories, 512);
    eprintln!(
        "{model:?} {}: worst gpu vs f32 J1 {:.2e} J2 {:.2e}, vs f64 J1 {:.2e} J2 {:.2e}",
        integrator.name(),
        worst[0],
        worst[1],
        worst[2],
        worst[3]
    );
}

#[test]
fn gpu_matches_cpu_mr_rk4() {
    equivalence(Model::Mr, Integrator::Rk4);
}

#[test]
fn gpu_matches_cpu_mr_exact_w() {
    equivalence(Model::Mr, Integrator::ExactW);
}

#[test]
fn gpu_matches_cpu_linear_rk4() {
    equivalence(Model::Linear, Integrator::Rk4);
}

/// The exact-w back branch as a tanh (β > γ; the published damper has β = γ, where it is
/// linear): its own pipeline (`BACK_TANH`), and the only user of `atanh`.
#[test]
fn gpu_matches_cpu_exact_w_with_beta_above_gamma() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let mut sc = scenario(
        Model::Mr,
        roads(RoadClass::C, 2, 21),
        &[10.0, 30.0],
        Integrator::ExactW,
        1e-3,
    );
    sc.damper = BoucWen {
        beta: 3.0e6,
        gamma: 1.0e6,
        ..BoucWen::default()
    };
    sc.length = 40.0;
    let its = items(&spaced(16, 4_000.0, 60_000.0), 2);
    against_cpu("exact-w, beta > gamma", &mut g, &prepare(sc), &its);
}

/// Spencer's damper under every control law (the shader's `LAW` pipelines), its controller
/// sampling every 1e-3 s: 12 k_s with mid-range gains x 2 speeds x 2 roads, held to
/// [`against_cpu`]'s tolerances on class C on both integrators at their default steps for
/// the law (`Integrator::default_dt`: exact-w 1e-3 s passive, 2.5e-4 s the feedback laws;
/// RK4 1e-5 s, where the controller samples every 100 steps). At RK4's 2.5e-5 s of the fixed
/// damper, this damper is at RK4's stability limit on class C, and f32 rounding grows until it
/// flips a skyhook sample (GPU vs CPU f32 1.7e-3 in J1; MODEL.md §12).
#[test]
fn gpu_matches_cpu_every_control_law() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let cases = [Integrator::ExactW, Integrator::Rk4]
        .into_iter()
        .flat_map(|i| ControlLaw::ALL.map(|l| (l, i, i.default_dt(Some(l)))));
    for (law, integrator, dt) in cases {
        let class = RoadClass::C;
        let mut sc = scenario(
            Model::Mr,
            roads(class, 2, 31),
            &[10.0, 30.0],
            integrator,
            dt,
        );
        sc.damper = Spencer::default().damper(law);
        sc.length = if integrator == Integrator::Rk4 {
            10.0
        } else {
            40.0
        };
        let its: Vec<Item> = items(&spaced(12, 4_000.0, 60_000.0), 2)
            .into_iter()
            .map(|it| Item {
                design: Design {
                    voltage: 1.2,
                    control_gain: 40.0,
                    blend: 0.4,
                    ..it.design
                },
                ..it
            })
            .collect();
        let what = format!("{} {} class {class:?}", law.name(), integrator.name());
        against_cpu(&what, &mut g, &prepare(sc), &its);
    }
}

/// A short class C run with a warm-up, exact-w: 24 k_s x 2 speeds x 3 roads.
fn short_case() -> (Prepared, Vec<Item>) {
    short_case_on(5)
}

/// [`short_case`] on the roads of `seed`.
fn short_case_on(seed: u64) -> (Prepared, Vec<Item>) {
    let mut sc = scenario(
        Model::Mr,
        roads(RoadClass::C, 3, seed),
        &[10.0, 25.0],
        Integrator::ExactW,
        1e-3,
    );
    sc.length = 20.0;
    sc.warmup = 5.0;
    (prepare(sc), items(&spaced(24, 4_000.0, 60_000.0), 2))
}

#[test]
fn results_do_not_depend_on_steps_per_dispatch_or_splitting() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let (p, its) = short_case();
    let reference = g.evaluate(&p, &its).unwrap();
    assert_eq!(g.last_run().sub_batches, 1);
    // The warm-up path agrees with the CPU too.
    let cpu = CpuEvaluator::new(Precision::F32)
        .evaluate(&p, &its)
        .unwrap();
    assert_none_failed("GPU reference", &reference);
    assert_none_failed("CPU f32", &cpu);
    assert!(max_rel(&reference, &cpu, |m| m.j1) <= 1e-5);
    assert!(max_rel(&reference, &cpu, |m| m.j2) <= 1e-5);
    for k in [1, 7, 333, 2_499, 2_500, 65_000] {
        g.set_config(GpuConfig {
            steps_per_dispatch: StepsPerDispatch::Fixed(k),
            ..GpuConfig::default()
        })
        .unwrap();
        let got = g.evaluate(&p, &its).unwrap();
        assert_eq!(got, reference, "K = {k}");
        assert_eq!(
            g.last_run().dispatches as u64,
            p.grids[0].total_steps().div_ceil(k as u64),
            "K = {k}"
        );
    }
    // Tiny bindings: several road pages (a 10 m/s table is 20 kB) and sub-batches of 13.
    for (sub, bytes) in [(13, None), (1_000, Some(32 << 10)), (13, Some(32 << 10))] {
        g.set_config(GpuConfig {
            steps_per_dispatch: StepsPerDispatch::Fixed(600),
            max_sub_batch: Some(sub),
            max_binding_bytes: bytes,
            ..GpuConfig::default()
        })
        .unwrap();
        let got = g.evaluate(&p, &its).unwrap();
        let s = g.last_run().clone();
        assert_eq!(got, reference, "sub-batch {sub}, binding {bytes:?}: {s:?}");
        assert!(s.sub_batches > 1, "{s:?}");
        if bytes.is_some() {
            assert!(s.road_pages > 1, "{s:?}");
        }
    }
    // Another workgroup size.
    g.set_config(GpuConfig {
        workgroup_size: Some(32),
        ..GpuConfig::default()
    })
    .unwrap();
    assert_eq!(g.evaluate(&p, &its).unwrap(), reference, "workgroup 32");
}

/// K from a time budget (what hardware adapters run; forced here): a probe dispatch first,
/// then K from its pace, and the same numbers as a fixed K. The budget is tiny so that K
/// falls below the run length; nothing about speed is asserted.
#[test]
fn steps_per_dispatch_from_a_time_budget() {
    // A fresh evaluator: its first batch has no pace and probes.
    let Some(mut g) = gpu(GpuConfig {
        steps_per_dispatch: StepsPerDispatch::Budget(std::time::Duration::from_micros(500)),
        ..GpuConfig::default()
    }) else {
        return;
    };
    let (p, its) = short_case();
    let mut runs = Vec::new();
    for batch in 0..3 {
        runs.push(g.evaluate(&p, &its).unwrap());
        let s = g.last_run();
        eprintln!("budget batch {batch}: {s:?}");
        assert!(
            (1..=MAX_STEPS_PER_DISPATCH).contains(&s.steps_per_dispatch),
            "{s:?}"
        );
        // The probe may finish this short run; later batches take K from the budget.
        assert!(batch == 0 || s.dispatches >= 2, "{s:?}");
    }
    g.set_config(GpuConfig::default()).unwrap();
    let reference = g.evaluate(&p, &its).unwrap();
    for (batch, got) in runs.iter().enumerate() {
        assert_eq!(*got, reference, "batch {batch}");
    }
}

/// The read-back Kahan compensation words are not all zero: a driver that folded
/// (s + y) - s to y (a fast-math reassociation) would zero them and lose the compensation
/// silently.
#[test]
fn the_kahan_compensation_survives_the_driver() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let (p, its) = short_case();
    g.evaluate(&p, &its).unwrap();
    let s = g.last_run();
    eprintln!(
        "{} of {} trajectories compensated",
        s.compensated, s.trajectories
    );
    assert!(10 * s.compensated >= 9 * s.trajectories, "{s:?}");
}

/// Every batch is timed by phase; GPU timestamps exactly where the device has them.
#[test]
fn batches_are_timed_by_phase() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let (p, its) = short_case();
    g.evaluate(&p, &its).unwrap();
    let ph = g.phases().expect("the GPU path times its phases");
    eprintln!("{ph:?}");
    assert!(
        ph.kernel_s > 0.0 && ph.plan_s > 0.0 && ph.upload_s > 0.0,
        "{ph:?}"
    );
    let stamps = g
        .device_handle()
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY);
    assert_eq!(ph.gpu_kernel_s.is_some(), stamps, "{ph:?}");
    assert!(ph.gpu_kernel_s.is_none_or(|s| s > 0.0), "{ph:?}");
}

#[test]
fn a_short_step_count_is_an_error_not_numbers() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let (p, its) = short_case();
    let good = g.evaluate(&p, &its).unwrap();
    assert_none_failed("without a fault", &good);
    for fault in [Fault::SkipLastDispatch, Fault::ExpectExtraStep] {
        g.set_config(GpuConfig {
            steps_per_dispatch: StepsPerDispatch::Fixed(1_000),
            fault: Some(fault),
            ..GpuConfig::default()
        })
        .unwrap();
        match g.evaluate(&p, &its) {
            Err(Error::Gpu(msg)) => {
                assert!(msg.contains("steps, expected"), "{fault:?}: {msg}");
                eprintln!("{fault:?}: {msg}");
            }
            other => panic!("{fault:?}: expected Error::Gpu, got {other:?}"),
        }
    }
    // A validation error (caught by the error scopes) is an error too, never numbers.
    g.set_config(GpuConfig {
        fault: Some(Fault::OversizedDispatch),
        ..GpuConfig::default()
    })
    .unwrap();
    match g.evaluate(&p, &its) {
        Err(Error::Gpu(msg)) => eprintln!("OversizedDispatch: {msg}"),
        other => panic!("OversizedDispatch: expected Error::Gpu, got {other:?}"),
    }
    // The evaluator recovers once the fault is gone.
    g.set_config(GpuConfig::default()).unwrap();
    assert_eq!(g.evaluate(&p, &its).unwrap(), good);
}

#[test]
fn roads_are_uploaded_once_per_prepared() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let (p, its) = short_case();
    let first = g.evaluate(&p, &its).unwrap();
    assert_none_failed("first scenario", &first);
    assert!(g.last_run().road_uploaded);
    let again = g.evaluate(&p, &its[..10]).unwrap();
    assert!(!g.last_run().road_uploaded, "same Prepared: no upload");
    assert!(!g.last_run().layout_cached, "other items: planned afresh");
    let roads = p.realisations();
    assert_eq!(again[..], first[..10 * roads]);
    // The same batch again: nothing planned, only the uniforms uploaded.
    assert_eq!(g.evaluate(&p, &its[..10]).unwrap(), again);
    let s = g.last_run();
    assert!(s.layout_cached && s.bytes_uploaded < 1_000, "{s:?}");
    assert_eq!(g.phases().unwrap().plan_s, 0.0);
    // Another scenario: uploaded, different numbers.
    let (q, _) = short_case_on(6);
    let other = g.evaluate(&q, &its).unwrap();
    assert_none_failed("other scenario", &other);
    assert!(g.last_run().road_uploaded);
    assert_ne!(other, first);
    // The first scenario again: its own tables, uploaded again, the same numbers.
    assert_eq!(g.evaluate(&p, &its).unwrap(), first);
    assert!(g.last_run().road_uploaded);
}

#[test]
fn empty_batch_and_bad_items() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let (p, _) = short_case();
    assert!(g.evaluate(&p, &[]).unwrap().is_empty());
    let bad = [Item {
        design: Design::default(),
        speed: 9,
    }];
    assert!(matches!(g.evaluate(&p, &bad), Err(Error::Invalid { .. })));
    assert_eq!(g.backend(), suspgpu::eval::Backend::Gpu);
    assert!(!g.device().is_empty());
}

// ---------------------------------------------------------------------------------------------
// Backend selection and fallback

#[test]
fn backend_resolution() {
    assert_eq!(Backend::resolve_with(None, None).unwrap(), Backend::Auto);
    assert_eq!(
        Backend::resolve_with(None, Some("")).unwrap(),
        Backend::Auto
    );
    assert_eq!(
        Backend::resolve_with(None, Some("GPU")).unwrap(),
        Backend::Gpu
    );
    assert_eq!(
        Backend::resolve_with(Some(Backend::Cpu), Some("gpu")).unwrap(),
        Backend::Cpu
    );
    assert!(matches!(
        Backend::resolve_with(None, Some("tpu")),
        Err(Error::Invalid { .. })
    ));
    assert_eq!(serde_json::to_string(&Backend::Gpu).unwrap(), "\"gpu\"");
    let b: Backend = serde_json::from_str("\"cpu\"").unwrap();
    assert_eq!(b, Backend::Cpu);
    use clap::ValueEnum;
    let names: Vec<String> = Backend::value_variants()
        .iter()
        .map(|v| v.to_possible_value().unwrap().get_name().to_string())
        .collect();
    assert_eq!(names, ["auto", "gpu", "cpu"]);
}

fn forced() -> Options {
    Options {
        force_no_adapter: true,
        ..Options::default()
    }
}

#[test]
fn without_adapters_auto_runs_on_the_cpu_and_gpu_fails() {
    assert!(list_adapters_with(true).is_empty());
    assert!(adapter_table(&[]).contains("no GPU adapter"));
    let (e, line) = open_with(Backend::Auto, None, Precision::F32, &forced()).unwrap();
    eprintln!("{line}");
    assert_eq!(e.backend(), suspgpu::eval::Backend::Cpu);
    assert!(
        line.contains("cpu") && line.contains("no hardware GPU adapter"),
        "{line}"
    );
    match open_with(Backend::Gpu, None, Precision::F32, &forced()) {
        Err(Error::NoAdapter { found, .. }) => {
            assert!(found.contains(select::FORCE_NO_ADAPTER_ENV), "{found}")
        }
        Err(e) => panic!("expected NoAdapter, got {e}"),
        Ok((_, line)) => panic!("expected NoAdapter, got {line}"),
    }
    let (e, _) = open_with(Backend::Cpu, None, Precision::F64, &forced()).unwrap();
    assert_eq!(e.backend(), suspgpu::eval::Backend::Cpu);
}

#[test]
fn f64_precision_is_cpu_only() {
    let (e, line) = open_with(Backend::Auto, None, Precision::F64, &Options::default()).unwrap();
    eprintln!("{line}");
    assert_eq!(e.backend(), suspgpu::eval::Backend::Cpu);
    assert!(line.contains("f32 only"), "{line}");
    assert!(matches!(
        open_with(Backend::Gpu, None, Precision::F64, &Options::default()),
        Err(Error::Invalid { .. })
    ));
}

#[test]
fn an_adapter_filter_that_matches_nothing() {
    let none = Some("no-such-adapter-name-xyz");
    match open_with(Backend::Gpu, none, Precision::F32, &Options::default()) {
        Err(Error::NoAdapter { wanted, .. }) => assert!(wanted.contains("no-such"), "{wanted}"),
        Err(e) => panic!("expected NoAdapter, got {e}"),
        Ok((_, line)) => panic!("expected NoAdapter, got {line}"),
    }
    let (e, line) = open_with(Backend::Auto, none, Precision::F32, &Options::default()).unwrap();
    assert_eq!(e.backend(), suspgpu::eval::Backend::Cpu, "{line}");
}

#[test]
fn auto_takes_a_hardware_gpu_and_a_software_one_only_when_named() {
    if device().is_none() {
        return;
    }
    let adapters = select::list_adapters_with(false);
    assert!(!adapters.is_empty());
    eprint!("{}", adapter_table(&adapters));
    let (e, line) = open_with(Backend::Auto, None, Precision::F32, &Options::default()).unwrap();
    eprintln!("{line}");
    let expected = if adapters[0].hardware {
        suspgpu::eval::Backend::Gpu
    } else {
        suspgpu::eval::Backend::Cpu
    };
    assert_eq!(e.backend(), expected, "{line}");
    if adapters[0].hardware {
        assert!(line.contains(&adapters[0].name), "{line}");
    } else {
        assert!(line.contains("no hardware GPU"), "{line}");
        let (e, line) = open_with(
            Backend::Auto,
            Some(&adapters[0].name),
            Precision::F32,
            &Options::default(),
        )
        .unwrap();
        assert_eq!(e.backend(), suspgpu::eval::Backend::Gpu, "{line}");
    }
    // The filter is a case-insensitive substring.
    let upper = adapters[0].name.to_uppercase();
    let (e, _) = open_with(
        Backend::Gpu,
        Some(&upper[..3]),
        Precision::F32,
        &Options::default(),
    )
    .unwrap();
    assert_eq!(e.backend(), suspgpu::eval::Backend::Gpu);
}

#[test]
fn a_gpu_failure_reruns_the_batch_on_the_cpu() {
    let Some(g) = gpu(GpuConfig {
        steps_per_dispatch: StepsPerDispatch::Fixed(1_000),
        fault: Some(Fault::SkipLastDispatch),
        ..GpuConfig::default()
    }) else {
        return;
    };
    let (p, its) = short_case();
    let Serial { _turn, gpu: g } = g;
    let mut fb = Fallback::new(Box::new(g), CpuEvaluator::new(Precision::F32));
    assert_eq!(fb.backend(), suspgpu::eval::Backend::Gpu);
    let got = fb.evaluate(&p, &its).unwrap();
    let cpu = CpuEvaluator::new(Precision::F32)
        .evaluate(&p, &its)
        .unwrap();
    assert_none_failed("CPU f32", &cpu);
    assert_eq!(got, cpu);
    assert_eq!(fb.backend(), suspgpu::eval::Backend::Cpu);
    assert!(fb.failure().is_some_and(|m| m.contains("expected")));
    // Bad input is not a GPU failure: it passes through.
    let bad = [Item {
        design: Design::default(),
        speed: 9,
    }];
    assert!(matches!(fb.evaluate(&p, &bad), Err(Error::Invalid { .. })));
}

#[test]
fn a_broken_shader_reports_the_wgsl_error() {
    let Some((device, _, _)) = device() else {
        return;
    };
    let broken = "@compute @workgroup_size(1) fn main() { let x: f32 = undefined_name; }";
    match suspgpu::eval::gpu::compile(device, "broken.wgsl", broken) {
        Err(Error::Gpu(msg)) => {
            assert!(
                msg.contains("undefined_name") && msg.contains("broken.wgsl:1"),
                "{msg}"
            )
        }
        Err(e) => panic!("expected Error::Gpu, got {e}"),
        Ok(_) => panic!("a broken shader compiled"),
    }
}
