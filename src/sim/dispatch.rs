//! The one map from what a batch integrates (model, damper, control law, integrator) to the
//! kernel's stepper. The CPU evaluator, the trace and the drive run code generic over the
//! stepper through [`StepperKind::with`]; the GPU builds its pipeline from the same kind.
//!
//! Each stepper type is compiled once per pack type and metric set it runs on, so this is what
//! sets the size of the build. The fixed and the controlled damper are types (the fixed one
//! skips the coil and the command at compile time), and so is whether β > γ (a run-time flag
//! cost W1 exact-w 10 % on AVX2); the control law is a value, read only where the controller
//! samples, so the five laws share one compiled stepper (README, "Build cost").

use super::kernel::{FixedDamper, LinearRk4, MrExactW, MrRk4, SpencerDamper, Stepper};
use super::Integrator;
use crate::model::{BoucWen, ControlLaw, Model};

/// Which stepper a batch runs: resolved once from its model, damper and integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StepperKind {
    /// Classic RK4 of the linear model.
    LinearRk4,
    /// Classic RK4 of the MR model; `law` None for the paper's fixed damper, else Spencer's
    /// damper under that law.
    MrRk4 { law: Option<ControlLaw> },
    /// RK4 with w exact; `back_tanh` = β > γ.
    MrExactW {
        law: Option<ControlLaw>,
        back_tanh: bool,
    },
}

/// Code generic over the stepper, run by [`StepperKind::with`] with the kind's stepper.
pub trait WithStepper {
    type Output;
    fn run<S: Stepper>(self, stepper: S) -> Self::Output;
}

impl StepperKind {
    /// The stepper of `model` with `damper` (its `semiactive` field chooses the controlled
    /// damper and its law) under `integrator`.
    pub fn of(model: Model, damper: &BoucWen, integrator: Integrator) -> Self {
        let law = damper.semiactive.map(|f| f.law);
        match (model, integrator) {
            (Model::Linear, _) => StepperKind::LinearRk4,
            (Model::Mr, Integrator::Rk4) => StepperKind::MrRk4 { law },
            (Model::Mr, Integrator::ExactW) => StepperKind::MrExactW {
                law,
                back_tanh: damper.beta > damper.gamma,
            },
        }
    }

    /// Every kind there is.
    pub fn all() -> Vec<Self> {
        let laws = std::iter::once(None).chain(ControlLaw::ALL.into_iter().map(Some));
        laws.flat_map(|law| {
            [false, true]
                .into_iter()
                .map(move |back_tanh| StepperKind::MrExactW { law, back_tanh })
                .chain([StepperKind::MrRk4 { law }])
        })
        .chain([StepperKind::LinearRk4])
        .collect()
    }

    /// The control law of Spencer's damper; None for the fixed damper and the linear model.
    pub fn law(self) -> Option<ControlLaw> {
        match self {
            StepperKind::LinearRk4 => None,
            StepperKind::MrRk4 { law } | StepperKind::MrExactW { law, .. } => law,
        }
    }

    /// Whether the exact w flow's back branch is a tanh (β > γ).
    pub fn back_tanh(self) -> bool {
        matches!(
            self,
            StepperKind::MrExactW {
                back_tanh: true,
                ..
            }
        )
    }

    /// Runs `code` with this kind's stepper.
    pub fn with<C: WithStepper>(self, code: C) -> C::Output {
        match self {
            StepperKind::LinearRk4 => code.run(LinearRk4),
            StepperKind::MrRk4 { law: None } => code.run(MrRk4 {
                damper: FixedDamper,
            }),
            StepperKind::MrRk4 { law: Some(law) } => code.run(MrRk4 {
                damper: SpencerDamper { law },
            }),
            StepperKind::MrExactW { law, back_tanh } => match (law, back_tanh) {
                (None, false) => code.run(MrExactW::<false, _> {
                    damper: FixedDamper,
                }),
                (None, true) => code.run(MrExactW::<true, _> {
                    damper: FixedDamper,
                }),
                (Some(law), false) => code.run(MrExactW::<false, _> {
                    damper: SpencerDamper { law },
                }),
                (Some(law), true) => code.run(MrExactW::<true, _> {
                    damper: SpencerDamper { law },
                }),
            },
        }
    }
}
