//! The device: opening one on an adapter, the adapter's facts and limits that size the work,
//! and the device's health. Validation errors, out-of-memory and device loss become
//! [`Error::Gpu`], never numbers.

use super::config::GpuConfig;
use super::layout::Footprint;
use crate::error::{Error, Result};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Requests a device from `adapter` with the adapter's own limits (the default limits cap
/// buffers at 256 MiB) and, where the adapter has it, `TIMESTAMP_QUERY` (the only optional
/// feature used).
pub fn request_device(adapter: &wgpu::Adapter) -> Result<(wgpu::Device, wgpu::Queue)> {
    let desc = wgpu::DeviceDescriptor {
        label: Some("suspgpu"),
        required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
        required_limits: adapter.limits(),
        ..Default::default()
    };
    pollster::block_on(adapter.request_device(&desc)).map_err(|e| {
        Error::Gpu(format!(
            "could not open a device on {}: {e}",
            describe(&adapter.get_info())
        ))
    })
}

/// "name (type, backend)" of an adapter.
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {})", info.name, info.device_type, info.backend)
}

/// The configured workgroup size, or the default for the adapter (see [`GpuConfig`]).
pub(super) fn workgroup_size(config: &GpuConfig, info: &wgpu::AdapterInfo) -> u32 {
    config
        .workgroup_size
        .unwrap_or(if info.device_type == wgpu::DeviceType::Cpu {
            32
        } else {
            64
        })
}

/// Refuses a workgroup size the device cannot run.
pub(super) fn check_workgroup(limits: &wgpu::Limits, wg: u32) -> Result<()> {
    let max = limits
        .max_compute_invocations_per_workgroup
        .min(limits.max_compute_workgroup_size_x);
    if wg > max {
        return Err(Error::invalid(
            "workgroup size",
            wg,
            &format!("this device allows at most {max}"),
        ));
    }
    Ok(())
}

/// What the device callbacks report (they run on wgpu's threads).
#[derive(Default)]
struct Health {
    lost: Mutex<Option<String>>,
    uncaptured: Mutex<Vec<String>>,
}

/// A device, its queue and adapter, and what its callbacks reported.
pub(super) struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    health: Arc<Health>,
}

impl Gpu {
    /// Takes the device and installs its device-loss and uncaptured-error handlers (which
    /// replace any it had).
    pub fn new(device: wgpu::Device, queue: wgpu::Queue, info: wgpu::AdapterInfo) -> Self {
        let health = Arc::new(Health::default());
        let h = health.clone();
        device.set_device_lost_callback(move |reason, message| {
            *h.lost.lock().unwrap() = Some(format!("device lost ({reason:?}): {message}"));
        });
        let h = health.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            h.uncaptured.lock().unwrap().push(one_line(&e.to_string()));
        }));
        Gpu {
            device,
            queue,
            info,
            health,
        }
    }

    /// Whether the adapter is a CPU (lavapipe): small sub-batches and K, workgroups
    /// interleaved by speed, no split for overlap (its threads are the host's).
    pub fn cpu_adapter(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Largest bytes one storage binding may hold, at most `cap`, a multiple of 16.
    pub fn binding_bytes(&self, cap: Option<u64>) -> u64 {
        let l = self.device.limits();
        let mut b = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
        if let Some(cap) = cap {
            b = b.min(cap);
        }
        b / 16 * 16
    }

    /// Most trajectories of `footprint` one sub-batch may hold: one binding of `binding_bytes`
    /// in each buffer (the read-back too), one dispatch of workgroups of `workgroup`.
    pub fn max_sub_batch(&self, footprint: Footprint, binding_bytes: u64, workgroup: u32) -> usize {
        let l = self.device.limits();
        let by_binding = binding_bytes / footprint.largest_per_trajectory();
        let by_dispatch = l.max_compute_workgroups_per_dimension as u64 * workgroup as u64;
        by_binding.min(by_dispatch).max(1) as usize
    }

    /// The device's loss, or the errors no scope caught since the last call.
    pub fn check_health(&self) -> Result<()> {
        if let Some(lost) = self.health.lost.lock().unwrap().clone() {
            return Err(Error::Gpu(lost));
        }
        let mut un = self.health.uncaptured.lock().unwrap();
        if !un.is_empty() {
            let msg = un.join("; ");
            un.clear();
            return Err(Error::Gpu(msg));
        }
        Ok(())
    }

    /// Waits for submission `index`, noticing a lost device.
    pub fn wait(&self, index: &wgpu::SubmissionIndex) -> Result<()> {
        loop {
            let r = self.device.poll(wgpu::PollType::Wait {
                submission_index: Some(index.clone()),
                timeout: Some(Duration::from_millis(500)),
            });
            match r {
                Ok(_) => return Ok(()),
                Err(wgpu::PollError::Timeout) => {
                    if let Some(lost) = self.health.lost.lock().unwrap().clone() {
                        return Err(Error::Gpu(lost));
                    }
                }
                Err(e) => return Err(Error::Gpu(format!("waiting for the GPU: {e}"))),
            }
        }
    }
}

/// Pushes the three error scopes; `pop` gathers what they caught.
pub(super) struct Scopes(Vec<wgpu::ErrorScopeGuard>);

impl Scopes {
    pub fn push(device: &wgpu::Device) -> Self {
        Scopes(vec![
            device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
            device.push_error_scope(wgpu::ErrorFilter::Validation),
            device.push_error_scope(wgpu::ErrorFilter::Internal),
        ])
    }

    pub fn pop(mut self) -> Option<String> {
        let mut errors = Vec::new();
        while let Some(scope) = self.0.pop() {
            if let Some(e) = pollster::block_on(scope.pop()) {
                errors.push(one_line(&e.to_string()));
            }
        }
        (!errors.is_empty()).then(|| errors.join("; "))
    }
}

/// wgpu's multi-line error chains ("Validation Error\n\nCaused by:\n  In ...") on one line.
fn one_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "Caused by:")
        .collect::<Vec<_>>()
        .join(": ")
}
