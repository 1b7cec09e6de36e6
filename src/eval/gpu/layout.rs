//! The structs only the GPU path shares with `shaders/quarter_car.wgsl` (the kernel's own are
//! [`kernel::Shared`], [`kernel::Lane`], [`kernel::State`] and [`Accumulator`], in f32), and
//! [`table`], the layouts of all of them for the test against the WGSL.

use crate::sim::block::{Accumulator, Partial};
use crate::sim::kernel;
use crate::sim::wgsl::{wgsl_struct, StructLayout, WgslStruct};

wgsl_struct! {
    /// WGSL `Control` (uniform): per sub-batch.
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
    /// WGSL `Trajectory`: one trajectory's design, grid and road.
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
    /// WGSL `Track`: what persists between dispatches.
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

/// The layouts of every struct shared with the shader.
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
        Partial::<f32>::layout(),
        Track::layout(),
    ]
}
