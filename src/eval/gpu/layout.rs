//! The structs the GPU path shares with `shaders/quarter_car.wgsl`, the Rust side of its struct
//! block: [`Control`], [`Trajectory`] and [`Track`] here, the kernel's own in f32 where the CPU
//! reference declares them ([`kernel::Shared`], [`kernel::Lane`], [`kernel::Weighting`],
//! [`kernel::State`], [`Accumulator`], ...). [`table`] lists the layouts of all of them, in the
//! shader's order, for the test against the WGSL (`host_structs_match_the_shader_layout` in
//! tests/suite/gpu.rs). A change on either side must be made on the other.

use crate::sim::block::{Accumulator, Partial};
use crate::sim::kernel;
use crate::sim::wgsl::{wgsl_struct, StructLayout, WgslStruct};

wgsl_struct! {
    /// WGSL `Control` (uniform): per sub-batch. Keep in sync with shaders/quarter_car.wgsl
    /// struct `Control`.
    #[derive(Clone, Copy, Debug)]
    pub struct Control {
        /// Trajectories in the sub-batch.
        pub count: u32,
        /// Steps per dispatch K.
        pub chunk: u32,
        /// Always 0: XOR-ed into the Kahan sums so the driver cannot fold the compensation away.
        pub guard: u32,
        pub _pad: u32,
    }
}

wgsl_struct! {
    /// WGSL `Trajectory`: one trajectory's design, grid and road. Keep in sync with
    /// shaders/quarter_car.wgsl struct `Trajectory`.
    #[derive(Clone, Copy, Debug)]
    pub struct Trajectory {
        pub lane: kernel::Lane<f32>,
        /// The Wk cascade for this trajectory's step.
        pub wk: kernel::Weighting<f32>,
        /// Step, s.
        pub h: f32,
        /// Index of z_r(0) in the bound road page.
        pub road: u32,
        /// Warm-up plus measured steps.
        pub total: u32,
        /// Warm-up steps.
        pub warm: u32,
        /// Steps per control sample (block.rs `Grid::control_steps`).
        pub control_steps: u32,
    }
}

wgsl_struct! {
    /// WGSL `Track`: what persists between dispatches. Keep in sync with
    /// shaders/quarter_car.wgsl struct `Track`.
    #[derive(Clone, Copy, Debug)]
    pub struct Track {
        pub state: kernel::State<f32>,
        pub acc: Accumulator<f32>,
        /// The sums of the nodes since the last fold.
        pub part: Partial<f32>,
        /// The Wk cascade's state.
        pub wk_state: kernel::WkState<f32>,
        /// Steps done so far (checked against the expected total after the run).
        pub steps: u32,
        pub _pad: u32,
    }
}

/// Bytes of the `Shared` uniform.
pub(super) const SHARED_BYTES: u64 = std::mem::size_of::<kernel::Shared<f32>>() as u64;
/// Bytes of one sub-batch's `Control` uniform.
pub(super) const CONTROL_BYTES: u64 = std::mem::size_of::<Control>() as u64;
/// Bytes per trajectory in the `Trajectory` buffer.
pub(super) const TRAJECTORY_BYTES: u64 = std::mem::size_of::<Trajectory>() as u64;
/// Bytes per trajectory in the `Track` buffer.
pub(super) const TRACK_BYTES: u64 = std::mem::size_of::<Track>() as u64;

/// The layouts of every struct shared with the shader, in the order the shader declares them.
pub fn table() -> Vec<StructLayout> {
    vec![
        kernel::Shared::<f32>::layout(),
        Control::layout(),
        kernel::Lane::<f32>::layout(),
        kernel::WkSection::<f32>::layout(),
        kernel::Weighting::<f32>::layout(),
        kernel::WkState::<f32>::layout(),
        Trajectory::layout(),
        kernel::State::<f32>::layout(),
        Accumulator::<f32>::layout(),
        Track::layout(),
        Partial::<f32>::layout(),
    ]
}
