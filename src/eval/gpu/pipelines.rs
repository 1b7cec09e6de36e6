//! The shader, compiled once per evaluator, its bind group layout, and one pipeline per stepper
//! and metric set, built on first use: the stepper, the control law and the metric set are
//! pipeline constants, so nothing branches on them per step.

use super::buffers::Slot;
use super::device::Scopes;
use crate::batch::MetricSet;
use crate::error::{Error, Result};
use crate::model::ControlLaw;
use crate::sim::dispatch::StepperKind;
use std::collections::HashMap;

/// The shader source (WGSL).
pub const SHADER: &str = include_str!("../../../shaders/quarter_car.wgsl");

/// Compiles a WGSL module on `device`; a compile error comes back with the real WGSL error
/// text (from `get_compilation_info`, as the error scope only says that parsing failed).
pub fn compile(device: &wgpu::Device, name: &str, source: &str) -> Result<wgpu::ShaderModule> {
    let scopes = Scopes::push(device);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let info = pollster::block_on(module.get_compilation_info());
    let caught = scopes.pop();
    let errors: Vec<String> = info
        .messages
        .iter()
        .filter(|m| m.message_type == wgpu::CompilationMessageType::Error)
        .map(|m| match &m.location {
            Some(l) => format!(
                "{name}:{}:{}: {}",
                l.line_number, l.line_position, m.message
            ),
            None => format!("{name}: {}", m.message),
        })
        .collect();
    if !errors.is_empty() {
        return Err(Error::Gpu(format!(
            "the shader did not compile: {}",
            errors.join("; ")
        )));
    }
    if let Some(e) = caught {
        return Err(Error::Gpu(format!("compiling {name}: {e}")));
    }
    Ok(module)
}

/// The shader's pipeline constants for a stepper: `STEPPER` (0 = LinearRk4, 1 = MrRk4,
/// 2 = MrExactW), `BACK_TANH`, and `LAW` (0 for the fixed damper, else 1 + the law's place in
/// [`ControlLaw::ALL`]).
fn stepper_constants(kind: StepperKind) -> [(&'static str, f64); 3] {
    let stepper = match kind {
        StepperKind::LinearRk4 => 0,
        StepperKind::MrRk4 { .. } => 1,
        StepperKind::MrExactW { .. } => 2,
    };
    let law = kind.law().map_or(0, |law| {
        1 + ControlLaw::ALL
            .iter()
            .position(|&l| l == law)
            .expect("every law is in ALL")
    });
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    [
        ("STEPPER", f64::from(stepper)),
        ("BACK_TANH", flag(kind.back_tanh())),
        ("LAW", law as f64),
    ]
}

/// The compiled shader, its layouts, and the pipelines built so far.
pub(super) struct Pipelines {
    module: wgpu::ShaderModule,
    bind_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    built: HashMap<(StepperKind, MetricSet), wgpu::ComputePipeline>,
}

impl Pipelines {
    /// The layouts of the shader's five bindings (`Shared`, `Control`, trajectories, road,
    /// tracks) for `module`.
    pub fn new(device: &wgpu::Device, module: wgpu::ShaderModule) -> Self {
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let uniform = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("quarter_car"),
            entries: &[
                uniform(0),
                uniform(1),
                storage(2, true),
                storage(3, true),
                storage(4, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("quarter_car"),
            bind_group_layouts: &[Some(&bind_layout)],
            immediate_size: 0,
        });
        Pipelines {
            module,
            bind_layout,
            pipeline_layout,
            built: HashMap::new(),
        }
    }

    /// Drops the pipelines built (they hold the workgroup size).
    pub fn clear(&mut self) {
        self.built.clear();
    }

    /// The pipeline of a stepper and a metric set (the shader's `WK`) for workgroups of
    /// `workgroup`, built on first use.
    pub fn get(
        &mut self,
        device: &wgpu::Device,
        kind: StepperKind,
        set: MetricSet,
        workgroup: u32,
    ) -> wgpu::ComputePipeline {
        if let Some(p) = self.built.get(&(kind, set)) {
            return p.clone();
        }
        let [stepper, back_tanh, law] = stepper_constants(kind);
        let constants = [
            ("WG", workgroup as f64),
            stepper,
            back_tanh,
            law,
            ("WK", if set.weighs() { 1.0 } else { 0.0 }),
        ];
        let p = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("quarter_car"),
            layout: Some(&self.pipeline_layout),
            module: &self.module,
            entry_point: Some("integrate"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                zero_initialize_workgroup_memory: false,
            },
            cache: None,
        });
        self.built.insert((kind, set), p.clone());
        p
    }

    /// The bind group of one sub-batch: the batch's `shared` uniform, its slot and its road
    /// page.
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        shared: &wgpu::Buffer,
        slot: &Slot,
        page: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("quarter_car"),
            layout: &self.bind_layout,
            entries: &[
                entry(0, shared),
                entry(1, &slot.control),
                entry(2, &slot.trajectories),
                entry(3, page),
                entry(4, &slot.tracks),
            ],
        })
    }
}

fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}
