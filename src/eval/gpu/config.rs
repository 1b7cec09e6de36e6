//! How the GPU path runs: [`GpuConfig`] and the bounds of its knobs.

use crate::error::{Error, Result};
use std::time::Duration;

/// Most steps one dispatch may do: below llvmpipe's cut of every shader loop at 65 535
/// iterations (llvmpipe ends a longer loop early without an error; the host's step counters
/// catch it, see the shader's header).
pub const MAX_STEPS_PER_DISPATCH: u32 = 65_000;

/// Most steps per dispatch on a CPU adapter, fewer where a dispatch would outlast
/// [`DISPATCH_BUDGET`]: on lavapipe every K from 1 000 to 65 000 is within noise (W1 needs 10
/// dispatches at 10 000).
pub const CPU_ADAPTER_STEPS: u32 = 10_000;

/// Most trajectories per sub-batch on a CPU adapter, so that a dispatch of [`DISPATCH_BUDGET`]
/// is mostly integration: a lavapipe dispatch costs some 0.7 µs a trajectory whatever its K
/// (448 000 trajectories at K = 2: 0.3 s), 1.4 ms for 2 048, while 2 048 trajectories × 1 000
/// steps take some 70 ms on lavapipe (2 cores, 2.9e7 trajectory-steps/s).
pub const CPU_ADAPTER_SUB_BATCH: usize = 2048;

/// Time one dispatch should take on a hardware adapter: drivers reset a device whose dispatch
/// runs for 1-2 s (Windows TDR: 2 s), and a tenth of that leaves room for a tenfold misestimate
/// while the ~10 µs a dispatch costs stays 1e-4 of it.
pub const DISPATCH_BUDGET: Duration = Duration::from_millis(100);

/// How many steps K one dispatch advances every trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepsPerDispatch {
    /// K such that one dispatch takes about [`DISPATCH_BUDGET`], at most [`CPU_ADAPTER_STEPS`]
    /// on a CPU adapter.
    Auto,
    /// A fixed K, 1..=[`MAX_STEPS_PER_DISPATCH`].
    Fixed(u32),
    /// K such that one dispatch takes about this long, from the measured time of the previous
    /// dispatches (a short probe dispatch first), at most [`MAX_STEPS_PER_DISPATCH`].
    Budget(Duration),
}

/// How the GPU path runs; every field is also a test knob. Results do not depend on any of
/// them (tested bit for bit).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GpuConfig {
    /// Invocations per workgroup (the shader's `override WG`). None: 64 on a GPU (two NVIDIA
    /// warps, one AMD wave), 32 on a CPU adapter: lavapipe gives each thread one contiguous
    /// range of a dispatch's workgroups, and smaller groups split the work more evenly (W1,
    /// `examples/gpu_w1.rs`: 32 about 5 % ahead of 64, 128 20 % behind).
    pub workgroup_size: Option<u32>,
    /// K per dispatch (default: the adapter's, see [`StepsPerDispatch::Auto`]).
    pub steps_per_dispatch: StepsPerDispatch,
    /// Most trajectories per sub-batch (None: what one binding and one dispatch allow).
    pub max_sub_batch: Option<usize>,
    /// Most bytes per storage binding (None: the device's limit); small values force road
    /// pages and sub-batches in tests.
    pub max_binding_bytes: Option<u64>,
    /// Test only: a fault to inject, to prove the host notices it.
    #[doc(hidden)]
    pub fault: Option<Fault>,
}

impl Default for GpuConfig {
    fn default() -> Self {
        GpuConfig {
            workgroup_size: None,
            steps_per_dispatch: StepsPerDispatch::Auto,
            max_sub_batch: None,
            max_binding_bytes: None,
            fault: None,
        }
    }
}

impl GpuConfig {
    pub fn validate(&self) -> Result<()> {
        if self.workgroup_size == Some(0) {
            return Err(Error::invalid("workgroup size", 0, "must be at least 1"));
        }
        match self.steps_per_dispatch {
            StepsPerDispatch::Fixed(k) if !(1..=MAX_STEPS_PER_DISPATCH).contains(&k) => {
                return Err(Error::invalid(
                    "steps per dispatch",
                    k,
                    &format!("must be 1..={MAX_STEPS_PER_DISPATCH} (llvmpipe stops every shader loop after 65 535 iterations)"),
                ));
            }
            StepsPerDispatch::Budget(b) if b.is_zero() => {
                return Err(Error::invalid("dispatch budget", "0 s", "must be positive"));
            }
            _ => {}
        }
        if self.max_sub_batch == Some(0) {
            return Err(Error::invalid("max sub-batch", 0, "must be at least 1"));
        }
        Ok(())
    }
}

/// Faults a test can inject (never set outside tests).
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The host dispatches one chunk fewer than the run needs.
    SkipLastDispatch,
    /// The host expects one step more than the grid has.
    ExpectExtraStep,
    /// The host dispatches one workgroup more than the device allows (a validation error).
    OversizedDispatch,
}
