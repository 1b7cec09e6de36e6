//! The structs `shaders/quarter_car.wgsl` shares with the host: one `#[repr(C)]` bytemuck struct
//! per WGSL struct, same names, same member order. [`table`] lists their sizes and member
//! offsets so a test can compare them with what naga computes for the shader. Keep in sync.

use crate::sim::block::Accumulator as CpuAccumulator;
use crate::sim::kernel;
use bytemuck::{Pod, Zeroable};
use std::mem::{offset_of, size_of};

/// WGSL `Shared` (uniform): [`kernel::Shared<f32>`] plus padding to a multiple of 16 bytes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Shared {
    pub inv_sprung_mass: f32,
    pub inv_unsprung_mass: f32,
    pub sprung_mass: f32,
    pub tyre_stiffness: f32,
    pub lift_load: f32,
    pub k1: f32,
    pub gamma: f32,
    pub beta: f32,
    pub a: f32,
    pub inv_a: f32,
    pub y_alpha: f32,
    pub y_c0: f32,
    pub w_limit: f32,
    pub inv_w_limit: f32,
    pub w_rate: f32,
    pub w_back_limit: f32,
    pub w_back_rate: f32,
    pub _pad0: f32,
    pub _pad1: f32,
    pub _pad2: f32,
}

// Exhaustive destructuring: a field added to the kernel's struct fails to compile here until
// it is mirrored (and then the layout test asks for it in the WGSL).
impl From<&kernel::Shared<f32>> for Shared {
    fn from(s: &kernel::Shared<f32>) -> Self {
        let kernel::Shared {
            inv_sprung_mass,
            inv_unsprung_mass,
            sprung_mass,
            tyre_stiffness,
            lift_load,
            k1,
            gamma,
            beta,
            a,
            inv_a,
            y_alpha,
            y_c0,
            w_limit,
            inv_w_limit,
            w_rate,
            w_back_limit,
            w_back_rate,
        } = *s;
        Shared {
            inv_sprung_mass,
            inv_unsprung_mass,
            sprung_mass,
            tyre_stiffness,
            lift_load,
            k1,
            gamma,
            beta,
            a,
            inv_a,
            y_alpha,
            y_c0,
            w_limit,
            inv_w_limit,
            w_rate,
            w_back_limit,
            w_back_rate,
            _pad0: 0.0,
            _pad1: 0.0,
            _pad2: 0.0,
        }
    }
}

/// WGSL `Control` (uniform): per sub-batch.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Control {
    /// Trajectories in the sub-batch.
    pub count: u32,
    /// Steps per dispatch K.
    pub chunk: u32,
    /// Always 0: XOR-ed into the Kahan sums so the driver cannot fold the compensation away.
    pub guard: u32,
    pub _pad: u32,
}

/// WGSL `Lane`: [`kernel::Lane<f32>`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Lane {
    pub ks: f32,
    pub damping: f32,
    pub y_k0: f32,
}

impl From<&kernel::Lane<f32>> for Lane {
    fn from(l: &kernel::Lane<f32>) -> Self {
        let kernel::Lane { ks, damping, y_k0 } = *l;
        Lane { ks, damping, y_k0 }
    }
}

/// WGSL `Trajectory`: one trajectory's design, grid and road.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Trajectory {
    pub lane: Lane,
    /// Step, s.
    pub h: f32,
    /// Index of z_r(0) in the bound road page.
    pub road: u32,
    /// Warm-up plus measured steps.
    pub total: u32,
    /// Warm-up steps.
    pub warm: u32,
    pub _pad: u32,
}

/// WGSL `State`: [`kernel::State<f32>`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct State {
    pub zs: f32,
    pub vs: f32,
    pub zu: f32,
    pub vu: f32,
    pub y: f32,
    pub w: f32,
}

impl From<State> for kernel::State<f32> {
    fn from(s: State) -> Self {
        kernel::State {
            zs: s.zs,
            vs: s.vs,
            zu: s.zu,
            vu: s.vu,
            y: s.y,
            w: s.w,
        }
    }
}

/// WGSL `Accumulator`: [`crate::sim::block::Accumulator<f32>`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Accumulator {
    pub sprung: [f32; 2],
    pub tyre: [f32; 2],
    pub travel: [f32; 2],
    pub peak: f32,
    pub lift: f32,
}

impl From<Accumulator> for CpuAccumulator<f32> {
    fn from(a: Accumulator) -> Self {
        CpuAccumulator {
            sprung: a.sprung,
            tyre: a.tyre,
            travel: a.travel,
            peak: a.peak,
            lift: a.lift,
        }
    }
}

/// WGSL `Track`: what persists between dispatches.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Track {
    pub state: State,
    pub acc: Accumulator,
    /// Steps done so far (checked against the expected total after the run).
    pub steps: u32,
    pub _pad: u32,
}

/// One host struct's layout: WGSL name, size and `(member, offset, size)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StructLayout {
    pub name: &'static str,
    pub size: usize,
    pub members: Vec<(&'static str, usize, usize)>,
}

/// The layout of a struct whose every field is listed with its type: a field listed with the
/// wrong type does not compile, a field left out makes the member lists differ in the test.
macro_rules! layout {
    ($ty:ident { $($field:ident : $fty:ty),* $(,)? }) => {{
        $(let _: fn(&$ty) -> &$fty = |s| &s.$field;)*
        StructLayout {
            name: stringify!($ty),
            size: size_of::<$ty>(),
            members: vec![$((stringify!($field), offset_of!($ty, $field), size_of::<$fty>())),*],
        }
    }};
}

/// The layouts of every struct shared with the shader.
pub fn table() -> Vec<StructLayout> {
    vec![
        layout!(Shared {
            inv_sprung_mass: f32,
            inv_unsprung_mass: f32,
            sprung_mass: f32,
            tyre_stiffness: f32,
            lift_load: f32,
            k1: f32,
            gamma: f32,
            beta: f32,
            a: f32,
            inv_a: f32,
            y_alpha: f32,
            y_c0: f32,
            w_limit: f32,
            inv_w_limit: f32,
            w_rate: f32,
            w_back_limit: f32,
            w_back_rate: f32,
            _pad0: f32,
            _pad1: f32,
            _pad2: f32,
        }),
        layout!(Control {
            count: u32,
            chunk: u32,
            guard: u32,
            _pad: u32,
        }),
        layout!(Lane {
            ks: f32,
            damping: f32,
            y_k0: f32,
        }),
        layout!(Trajectory {
            lane: Lane,
            h: f32,
            road: u32,
            total: u32,
            warm: u32,
            _pad: u32,
        }),
        layout!(State {
            zs: f32,
            vs: f32,
            zu: f32,
            vu: f32,
            y: f32,
            w: f32,
        }),
        layout!(Accumulator {
            sprung: [f32; 2],
            tyre: [f32; 2],
            travel: [f32; 2],
            peak: f32,
            lift: f32,
        }),
        layout!(Track {
            state: State,
            acc: Accumulator,
            steps: u32,
            _pad: u32,
        }),
    ]
}
