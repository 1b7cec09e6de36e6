//! The structs the GPU path shares with `shaders/vehicle.wgsl`, the Rust side of its struct
//! block: [`Control`], [`Trajectory`], [`Corner`] and [`Track`] here, the kernel's own in f32
//! where the CPU reference declares them ([`kernel::Shared`], [`kernel::Lane`],
//! [`kernel::Weighting`], [`kernel::State`], [`kernel::RigidBody`], [`Accumulator`],
//! [`MotionSums`], ...). [`table`] lists the layouts of all of them, in the shader's order, for
//! the test against the WGSL of each vehicle (`host_structs_match_the_shader_layout` in
//! tests/suite/gpu.rs). A change on either side must be made on the other.

use crate::model::VehicleKind;
use crate::sim::block::{Accumulator, Measure, MotionSums, Partial};
use crate::sim::kernel::{self, Alone, RigidBody};
use crate::sim::wgsl::{wgsl_struct, StructLayout, WgslStruct};

wgsl_struct! {
    /// WGSL `Control` (uniform): per sub-batch. Keep in sync with shaders/vehicle.wgsl struct
    /// `Control`.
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
    /// WGSL `Trajectory`: one trajectory's grid, shared by its corners. Keep in sync with
    /// shaders/vehicle.wgsl struct `Trajectory`.
    #[derive(Clone, Copy, Debug)]
    pub struct Trajectory {
        /// The Wk cascade for this trajectory's step.
        pub wk: kernel::Weighting<f32>,
        /// Step, s.
        pub h: f32,
        /// Warm-up plus measured steps.
        pub total: u32,
        /// Warm-up steps.
        pub warm: u32,
        /// Steps per control sample (block.rs `Grid::control_steps`).
        pub control_steps: u32,
    }
}

wgsl_struct! {
    /// WGSL `Corner`: one corner of a trajectory, its design and its road (corner c of
    /// trajectory i at `corners * i + c`). Keep in sync with shaders/vehicle.wgsl struct
    /// `Corner`.
    #[derive(Clone, Copy, Debug)]
    pub struct Corner {
        pub lane: kernel::Lane<f32>,
        /// Index of z_r(0) under this corner in the bound road page.
        pub road: u32,
    }
}

wgsl_struct! {
    /// WGSL `Track`: what persists of one corner between dispatches (corner c of trajectory i
    /// at `corners * i + c`). Keep in sync with shaders/vehicle.wgsl struct `Track`.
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

/// Bytes of one corner's `Shared` (the uniform holds one per corner).
pub(super) const SHARED_BYTES: u64 = std::mem::size_of::<kernel::Shared<f32>>() as u64;
/// Bytes of the `body` binding: the half car's rigid body (the quarter car's shader declares a
/// smaller one, of one corner, and never reads it).
pub(super) const BODY_BYTES: u64 = std::mem::size_of::<RigidBody<f32>>() as u64;
/// Bytes of one sub-batch's `Control` uniform.
pub(super) const CONTROL_BYTES: u64 = std::mem::size_of::<Control>() as u64;
/// Bytes per trajectory in the `Trajectory` buffer.
pub(super) const TRAJECTORY_BYTES: u64 = std::mem::size_of::<Trajectory>() as u64;
/// Bytes per corner in the `Corner` buffer.
pub(super) const CORNER_BYTES: u64 = std::mem::size_of::<Corner>() as u64;
/// Bytes per corner in the `Track` buffer.
pub(super) const TRACK_BYTES: u64 = std::mem::size_of::<Track>() as u64;
/// Bytes per trajectory in the `MotionSums` buffer, where the corners carry a body.
pub(super) const MOTION_BYTES: u64 = std::mem::size_of::<MotionSums<f32>>() as u64;

/// A body as the shader's `body` binding holds it.
pub trait BodyLayout<const N: usize>: Measure<f32, N> {
    /// Its bytes: none for the quarter car's [`Alone`], whose shader never reads the binding.
    fn bytes(&self) -> &[u8];
}

impl BodyLayout<1> for Alone {
    fn bytes(&self) -> &[u8] {
        &[]
    }
}

impl BodyLayout<2> for RigidBody<f32> {
    fn bytes(&self) -> &[u8] {
        bytemuck::bytes_of(self)
    }
}

/// What one trajectory of a vehicle takes in the per-trajectory buffers: its corners' records
/// and, where the corners carry a rigid body (the shader's `RIGID_BODY`), the body's sums.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Footprint {
    pub corners: u64,
    pub bodies: u64,
}

impl Footprint {
    pub fn of(vehicle: VehicleKind) -> Self {
        let corners = vehicle.corners() as u64;
        Footprint {
            corners,
            bodies: u64::from(corners > 1),
        }
    }

    /// The tracks of `trajectories` trajectories, bytes.
    pub fn track_bytes(&self, trajectories: u64) -> u64 {
        trajectories * self.corners * TRACK_BYTES
    }

    /// Their bodies' sums, bytes.
    pub fn motion_bytes(&self, trajectories: u64) -> u64 {
        trajectories * self.bodies * MOTION_BYTES
    }

    /// Their read-back: the tracks, then the bodies' sums.
    pub fn readback_bytes(&self, trajectories: u64) -> u64 {
        self.track_bytes(trajectories) + self.motion_bytes(trajectories)
    }

    /// The most bytes one trajectory takes in any one buffer (a binding, or the read-back).
    pub fn largest_per_trajectory(&self) -> u64 {
        (self.corners * CORNER_BYTES)
            .max(TRAJECTORY_BYTES)
            .max(self.readback_bytes(1))
    }
}

/// The layouts of every struct shared with the shader of `vehicle`, in the order the shader
/// declares them (the body only where the vehicle has one: the quarter car's shader declares a
/// body of one corner that no Rust struct matches, and never reads it).
pub fn table(vehicle: VehicleKind) -> Vec<StructLayout> {
    let mut out = vec![
        kernel::Shared::<f32>::layout(),
        Control::layout(),
        kernel::Lane::<f32>::layout(),
        kernel::WkSection::<f32>::layout(),
        kernel::Weighting::<f32>::layout(),
        kernel::WkState::<f32>::layout(),
        Trajectory::layout(),
        Corner::layout(),
    ];
    if vehicle == VehicleKind::HalfCar {
        out.push(RigidBody::<f32>::layout());
    }
    out.extend([
        kernel::State::<f32>::layout(),
        Accumulator::<f32>::layout(),
        Track::layout(),
        MotionSums::<f32>::layout(),
        Partial::<f32>::layout(),
    ]);
    out
}
