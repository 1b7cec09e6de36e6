//! The shader, written out and compiled once per vehicle and evaluator, its bind group layout,
//! and one pipeline per vehicle, stepper and metric set, built on first use: the stepper, the
//! control law and the metric set are pipeline constants, so nothing branches on them per step.

use super::buffers::{Slot, VehicleBuffers};
use super::device::Scopes;
use crate::batch::MetricSet;
use crate::error::{Error, Result};
use crate::model::{ControlLaw, VehicleKind};
use crate::sim::dispatch::StepperKind;
use std::collections::HashMap;

/// The shader source as written: [`source`] makes it a vehicle's WGSL.
pub const SHADER: &str = include_str!("../../../shaders/vehicle.wgsl");

/// The shader of `vehicle`: [`SHADER`] with its corner count for `#corners`, and each line
/// that starts `#per_corner` written out once per corner with the corner's index for `#c` (the
/// twin of kernel.rs `per_corner!`; the shader's header says why not a loop). A quarter car's
/// source keeps the file's line numbers.
pub fn source(vehicle: VehicleKind) -> String {
    let corners = vehicle.corners();
    let mut out = String::with_capacity(SHADER.len() * corners);
    for line in SHADER.lines() {
        let code = line.trim_start();
        match code.strip_prefix("#per_corner ") {
            Some(each) => {
                let indent = &line[..line.len() - code.len()];
                for c in 0..corners {
                    out.push_str(indent);
                    out.push_str(&each.replace("#c", &c.to_string()));
                    out.push('\n');
                }
            }
            None => {
                out.push_str(&line.replace("#corners", &corners.to_string()));
                out.push('\n');
            }
        }
    }
    out
}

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

/// What a pipeline is built for: the vehicle's shader, and its pipeline constants.
type PipelineKey = (VehicleKind, StepperKind, MetricSet);

/// The compiled shader of each vehicle, their layouts, and the pipelines built so far.
pub(super) struct Pipelines {
    modules: HashMap<VehicleKind, wgpu::ShaderModule>,
    bind_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    built: HashMap<PipelineKey, wgpu::ComputePipeline>,
}

impl Pipelines {
    /// Compiles every vehicle's shader (the real WGSL error text comes back in the error), and
    /// the layouts of its eight bindings (`Shared` per corner, `Control`, trajectories, road,
    /// tracks, corners, body, the bodies' sums).
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        let modules = <VehicleKind as clap::ValueEnum>::value_variants()
            .iter()
            .map(|&v| {
                let name = format!("vehicle.wgsl ({})", v.name());
                Ok((v, compile(device, &name, &source(v))?))
            })
            .collect::<Result<_>>()?;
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
            label: Some("vehicle"),
            entries: &[
                uniform(0),
                uniform(1),
                storage(2, true),
                storage(3, true),
                storage(4, false),
                storage(5, true),
                storage(6, true),
                storage(7, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("vehicle"),
            bind_group_layouts: &[Some(&bind_layout)],
            immediate_size: 0,
        });
        Ok(Pipelines {
            modules,
            bind_layout,
            pipeline_layout,
            built: HashMap::new(),
        })
    }

    /// Drops the pipelines built (they hold the workgroup size).
    pub fn clear(&mut self) {
        self.built.clear();
    }

    /// The pipeline of a vehicle, a stepper and a metric set (the shader's `WK`) for workgroups
    /// of `workgroup`, built on first use.
    pub fn get(
        &mut self,
        device: &wgpu::Device,
        vehicle: VehicleKind,
        kind: StepperKind,
        set: MetricSet,
        workgroup: u32,
    ) -> wgpu::ComputePipeline {
        if let Some(p) = self.built.get(&(vehicle, kind, set)) {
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
            label: Some(vehicle.name()),
            layout: Some(&self.pipeline_layout),
            module: &self.modules[&vehicle],
            entry_point: Some("integrate"),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                zero_initialize_workgroup_memory: false,
            },
            cache: None,
        });
        self.built.insert((vehicle, kind, set), p.clone());
        p
    }

    /// The bind group of one sub-batch: the batch's vehicle (its corners' `shared` uniform and
    /// its `body`), its slot and its road page.
    pub fn bind_group(
        &self,
        device: &wgpu::Device,
        vehicle: &VehicleBuffers,
        slot: &Slot,
        page: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("vehicle"),
            layout: &self.bind_layout,
            entries: &[
                entry(0, &vehicle.shared),
                entry(1, &slot.control),
                entry(2, &slot.trajectories),
                entry(3, page),
                entry(4, &slot.tracks),
                entry(5, &slot.corners),
                entry(6, &vehicle.body),
                entry(7, &slot.motions),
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
