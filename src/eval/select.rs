//! Backend choice: `--backend auto|gpu|cpu` (or `SUSPGPU_BACKEND`), `--adapter SUBSTRING`, the
//! `suspgpu adapters` listing, and [`open`], which returns the evaluator with one line saying
//! which backend and adapter runs and why.
//!
//! `auto` takes a hardware adapter (discrete, integrated or virtual GPU), else the CPU path: a
//! software adapter (device type Cpu: lavapipe) runs on the same cores as the CPU path and 3-5×
//! slower, so `auto` takes one only when `--adapter` names it (`gpu` takes one always); with f64
//! precision it takes the CPU, since the GPU path is f32 only. On the GPU, `auto` wraps the evaluator in [`Fallback`], which
//! reruns a batch on the CPU if the GPU fails mid-run. `gpu` never falls back: no matching
//! adapter is [`Error::NoAdapter`], listing what was found.

use super::cpu::CpuEvaluator;
use super::gpu::{describe, GpuConfig, GpuEvaluator};
use super::Evaluator;
use crate::batch::{Item, MetricSet, Prepared};
use crate::error::{Error, Result};
use crate::model::{HalfCarDesign, HalfCarMetrics, Metrics};
use crate::sim::Precision;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Environment variable read when no `--backend` flag is given.
pub const BACKEND_ENV: &str = "SUSPGPU_BACKEND";
/// Environment variable that, set to 1, makes adapter enumeration find nothing (fallback
/// tests).
pub const FORCE_NO_ADAPTER_ENV: &str = "SUSPGPU_FORCE_NO_ADAPTER";

/// Which evaluator runs the batches.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
#[value(rename_all = "lowercase")]
pub enum Backend {
    /// A hardware GPU, else a software adapter, else the CPU.
    #[default]
    Auto,
    /// A GPU adapter (hardware or software); an error if none matches.
    Gpu,
    /// The CPU reference.
    Cpu,
}

impl Backend {
    pub fn name(self) -> &'static str {
        match self {
            Backend::Auto => "auto",
            Backend::Gpu => "gpu",
            Backend::Cpu => "cpu",
        }
    }

    pub fn parse(text: &str) -> Result<Self> {
        use clap::ValueEnum;
        Backend::from_str(text.trim(), true)
            .map_err(|_| Error::invalid("backend", text, "one of auto, gpu, cpu"))
    }

    /// The flag if given, else `SUSPGPU_BACKEND`, else `auto`.
    pub fn resolve(flag: Option<Backend>) -> Result<Self> {
        Self::resolve_with(flag, std::env::var(BACKEND_ENV).ok().as_deref())
    }

    /// [`Backend::resolve`] with the environment value passed in (an empty value counts as
    /// unset).
    pub fn resolve_with(flag: Option<Backend>, env: Option<&str>) -> Result<Self> {
        match (flag, env) {
            (Some(b), _) => Ok(b),
            (None, Some(v)) if !v.trim().is_empty() => Self::parse(v)
                .map_err(|_| Error::invalid(BACKEND_ENV, v, "one of auto, gpu, cpu (or unset)")),
            _ => Ok(Backend::Auto),
        }
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// What `suspgpu adapters` shows of one adapter.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    /// Graphics API (vulkan, gl, ...).
    pub backend: String,
    /// DiscreteGpu, IntegratedGpu, VirtualGpu, Cpu (software) or Other.
    pub device_type: String,
    pub driver: String,
    /// Whether the adapter is a hardware GPU (anything but device type Cpu).
    pub hardware: bool,
    pub max_storage_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_workgroups_per_dimension: u32,
    pub max_invocations_per_workgroup: u32,
    pub shader_f64: bool,
}

impl AdapterSummary {
    fn of(adapter: &wgpu::Adapter) -> Self {
        let info = adapter.get_info();
        let l = adapter.limits();
        let driver = [info.driver.as_str(), info.driver_info.as_str()]
            .iter()
            .filter(|s| !s.is_empty())
            .cloned()
            .collect::<Vec<_>>()
            .join(" ");
        AdapterSummary {
            name: info.name.clone(),
            backend: info.backend.to_str().to_string(),
            device_type: format!("{:?}", info.device_type),
            driver,
            hardware: info.device_type != wgpu::DeviceType::Cpu,
            max_storage_binding_size: l.max_storage_buffer_binding_size,
            max_buffer_size: l.max_buffer_size,
            max_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
            max_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
            shader_f64: adapter.features().contains(wgpu::Features::SHADER_F64),
        }
    }

    /// "name (type, backend)".
    pub fn short(&self) -> String {
        format!("{} ({}, {})", self.name, self.device_type, self.backend)
    }
}

fn mib(bytes: u64) -> String {
    format!("{} MiB", bytes / (1 << 20))
}

impl fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: max storage binding {}, max buffer {}, {} workgroups/dim, {} invocations/workgroup, f64 {}",
            self.short(),
            mib(self.max_storage_binding_size),
            mib(self.max_buffer_size),
            self.max_workgroups_per_dimension,
            self.max_invocations_per_workgroup,
            if self.shader_f64 { "yes" } else { "no" }
        )
    }
}

/// The adapters as an aligned text table (one header line, one line per adapter).
pub fn adapter_table(adapters: &[AdapterSummary]) -> String {
    let header = [
        "#",
        "name",
        "type",
        "backend",
        "max binding",
        "max buffer",
        "wg/dim",
        "inv/wg",
        "f64",
    ];
    let rows: Vec<[String; 9]> = adapters
        .iter()
        .enumerate()
        .map(|(i, a)| {
            [
                i.to_string(),
                a.name.clone(),
                a.device_type.clone(),
                a.backend.clone(),
                mib(a.max_storage_binding_size),
                mib(a.max_buffer_size),
                a.max_workgroups_per_dimension.to_string(),
                a.max_invocations_per_workgroup.to_string(),
                (if a.shader_f64 { "yes" } else { "no" }).to_string(),
            ]
        })
        .collect();
    let mut width: Vec<usize> = header.iter().map(|h| h.len()).collect();
    for r in &rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |cells: Vec<&str>| {
        let mut s = String::new();
        for (i, (c, w)) in cells.iter().zip(&width).enumerate() {
            if i > 0 {
                s.push_str("  ");
            }
            s.push_str(&format!("{c:<w$}"));
        }
        s.trim_end().to_string() + "\n"
    };
    let mut out = line(header.to_vec());
    for r in &rows {
        out.push_str(&line(r.iter().map(|c| c.as_str()).collect()));
    }
    if adapters.is_empty() {
        out.push_str("(no GPU adapter found)\n");
    }
    out
}

/// Whether `SUSPGPU_FORCE_NO_ADAPTER` asks for an empty adapter list.
pub fn force_no_adapter_from_env() -> bool {
    std::env::var(FORCE_NO_ADAPTER_ENV)
        .map(|v| matches!(v.trim(), "1" | "true" | "yes"))
        .unwrap_or(false)
}

/// Every adapter wgpu finds (the instance honours `WGPU_BACKEND` and friends), best first:
/// discrete, integrated, virtual, other, software. Nothing if `force_no_adapter`.
fn enumerate(force_no_adapter: bool) -> Vec<(wgpu::Adapter, AdapterSummary)> {
    if force_no_adapter {
        return Vec::new();
    }
    let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    let backends = desc.backends;
    let instance = wgpu::Instance::new(desc);
    let mut found: Vec<(wgpu::Adapter, AdapterSummary)> =
        pollster::block_on(instance.enumerate_adapters(backends))
            .into_iter()
            .map(|a| {
                let s = AdapterSummary::of(&a);
                (a, s)
            })
            .collect();
    found.sort_by_key(|(a, _)| rank(a.get_info().device_type));
    found
}

fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// The adapters found, best first (honours `SUSPGPU_FORCE_NO_ADAPTER`).
pub fn list_adapters() -> Vec<AdapterSummary> {
    list_adapters_with(force_no_adapter_from_env())
}

/// [`list_adapters`] with the forcing passed in.
pub fn list_adapters_with(force_no_adapter: bool) -> Vec<AdapterSummary> {
    enumerate(force_no_adapter)
        .into_iter()
        .map(|(_, s)| s)
        .collect()
}

/// What [`open_with`] needs besides the backend.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// Pretend no adapter exists (`SUSPGPU_FORCE_NO_ADAPTER=1`).
    pub force_no_adapter: bool,
    /// How the GPU evaluator runs.
    pub gpu: GpuConfig,
}

impl Options {
    /// The defaults, with `force_no_adapter` from the environment.
    pub fn from_env() -> Self {
        Options {
            force_no_adapter: force_no_adapter_from_env(),
            gpu: GpuConfig::default(),
        }
    }
}

/// The adapters that pass the filter (case-insensitive substring of the name), best first.
fn matching(
    found: Vec<(wgpu::Adapter, AdapterSummary)>,
    filter: Option<&str>,
) -> Vec<(wgpu::Adapter, AdapterSummary)> {
    let want = filter.map(|f| f.trim().to_lowercase());
    found
        .into_iter()
        .filter(|(_, s)| {
            want.as_deref()
                .is_none_or(|w| s.name.to_lowercase().contains(w))
        })
        .collect()
}

fn wanted(filter: Option<&str>) -> String {
    match filter {
        Some(f) => format!("matching {f:?}"),
        None => "of any kind".to_string(),
    }
}

fn found_list(all: &[AdapterSummary], force_no_adapter: bool) -> String {
    if all.is_empty() {
        if force_no_adapter {
            format!("none ({FORCE_NO_ADAPTER_ENV}=1)")
        } else {
            "none".to_string()
        }
    } else {
        all.iter().map(|s| s.short()).collect::<Vec<_>>().join(", ")
    }
}

/// The best adapter passing `filter` (case-insensitive substring of its name): hardware
/// before software. None is [`Error::NoAdapter`], listing every adapter found.
pub fn find_adapter(
    filter: Option<&str>,
    force_no_adapter: bool,
) -> Result<(wgpu::Adapter, AdapterSummary)> {
    let found = enumerate(force_no_adapter);
    let all: Vec<AdapterSummary> = found.iter().map(|(_, s)| s.clone()).collect();
    matching(found, filter)
        .into_iter()
        .next()
        .ok_or_else(|| Error::NoAdapter {
            wanted: wanted(filter),
            found: found_list(&all, force_no_adapter),
        })
}

/// Opens a GPU evaluator on [`find_adapter`]'s choice (no fallback): the evaluator and the
/// adapter's description.
pub fn open_gpu(filter: Option<&str>, opts: &Options) -> Result<(GpuEvaluator, String)> {
    let (adapter, summary) = find_adapter(filter, opts.force_no_adapter)?;
    let gpu = GpuEvaluator::from_adapter(&adapter, opts.gpu.clone())?;
    Ok((gpu, summary.short()))
}

/// [`open_with`] with the options from the environment.
pub fn open(
    backend: Backend,
    adapter_filter: Option<&str>,
    precision: Precision,
) -> Result<(Box<dyn Evaluator>, String)> {
    open_with(backend, adapter_filter, precision, &Options::from_env())
}

fn precision_name(p: Precision) -> &'static str {
    match p {
        Precision::F32 => "f32",
        Precision::F64 => "f64",
    }
}

/// The evaluator for `backend`, and one line saying which backend and adapter runs and why.
pub fn open_with(
    backend: Backend,
    adapter_filter: Option<&str>,
    precision: Precision,
    opts: &Options,
) -> Result<(Box<dyn Evaluator>, String)> {
    let p = precision_name(precision);
    let cpu = |why: String| -> Result<(Box<dyn Evaluator>, String)> {
        let e = CpuEvaluator::new(precision);
        let line = format!("backend cpu ({p}, {}): {why}", e.device());
        Ok((Box::new(e), line))
    };
    match backend {
        Backend::Cpu => cpu("requested".to_string()),
        Backend::Gpu => {
            if precision == Precision::F64 {
                return Err(Error::invalid(
                    "precision",
                    "f64",
                    "the GPU backend runs f32 only: use --precision f32, or --backend cpu (or auto) for f64",
                ));
            }
            let (gpu, name) = open_gpu(adapter_filter, opts)?;
            Ok((
                Box::new(gpu),
                format!("backend gpu (f32): {name}, requested"),
            ))
        }
        Backend::Auto => {
            if precision == Precision::F64 {
                return cpu("auto chose the CPU because the GPU path runs f32 only".to_string());
            }
            let found = enumerate(opts.force_no_adapter);
            let all: Vec<AdapterSummary> = found.iter().map(|(_, s)| s.clone()).collect();
            // A software adapter only when named: the CPU path beats it on the same cores.
            let candidates = matching(found, adapter_filter)
                .into_iter()
                .filter(|(_, s)| s.hardware || adapter_filter.is_some());
            let Some((adapter, summary)) = candidates.into_iter().next() else {
                return cpu(format!(
                    "auto found no hardware GPU adapter {} (found: {}); a software adapter runs slower than the CPU path on the same cores, --backend gpu takes one",
                    wanted(adapter_filter),
                    found_list(&all, opts.force_no_adapter)
                ));
            };
            match GpuEvaluator::from_adapter(&adapter, opts.gpu.clone()) {
                Ok(gpu) => {
                    let why = if summary.hardware {
                        "auto chose a hardware adapter".to_string()
                    } else {
                        "auto took the software adapter named by --adapter".to_string()
                    };
                    let line = format!(
                        "backend gpu (f32): {}, {why}; a GPU failure reruns the batch on the CPU",
                        describe(gpu.adapter_info())
                    );
                    let fb = Fallback::new(Box::new(gpu), CpuEvaluator::new(precision));
                    Ok((Box::new(fb), line))
                }
                Err(e) => cpu(format!("auto could not open {}: {e}", summary.short())),
            }
        }
    }
}

/// Runs batches on the GPU and, after the first [`Error::Gpu`], on the CPU: the failing batch
/// is rerun there (one line on stderr says so), and so is every later batch. Other errors
/// (bad input) pass through.
pub struct Fallback {
    gpu: Option<Box<dyn Evaluator>>,
    cpu: CpuEvaluator,
    failure: Option<String>,
}

impl Fallback {
    pub fn new(gpu: Box<dyn Evaluator>, cpu: CpuEvaluator) -> Self {
        Fallback {
            gpu: Some(gpu),
            cpu,
            failure: None,
        }
    }

    /// The GPU error that moved the run to the CPU, if one did.
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// `batch` on the GPU until it fails, then (that batch too) on the CPU.
    fn run<M>(&mut self, batch: impl Fn(&mut dyn Evaluator) -> Result<Vec<M>>) -> Result<Vec<M>> {
        if let Some(gpu) = &mut self.gpu {
            match batch(gpu.as_mut()) {
                Err(Error::Gpu(msg)) => {
                    eprintln!(
                        "suspgpu: the GPU failed ({msg}); rerunning this batch, and the rest of the run, on the CPU"
                    );
                    self.gpu = None;
                    self.failure = Some(msg);
                }
                other => return other,
            }
        }
        batch(&mut self.cpu)
    }
}

impl Evaluator for Fallback {
    fn backend(&self) -> Backend {
        match &self.gpu {
            Some(g) => g.backend(),
            None => self.cpu.backend(),
        }
    }

    fn device(&self) -> String {
        match &self.gpu {
            Some(g) => g.device(),
            None => self.cpu.device(),
        }
    }

    fn phases(&self) -> Option<super::Phases> {
        self.gpu.as_ref().and_then(|g| g.phases())
    }

    fn evaluate_set(
        &mut self,
        prepared: &Prepared,
        items: &[Item],
        set: MetricSet,
    ) -> Result<Vec<Metrics>> {
        self.run(|e| e.evaluate_set(prepared, items, set))
    }

    fn evaluate_half_car(
        &mut self,
        prepared: &Prepared,
        items: &[Item<HalfCarDesign>],
        set: MetricSet,
    ) -> Result<Vec<HalfCarMetrics>> {
        self.run(|e| e.evaluate_half_car(prepared, items, set))
    }
}
