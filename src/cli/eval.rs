//! `suspgpu eval`: one design at every speed.

use super::args::{load_config, BackendArgs, PhysicsArgs};
use crate::batch::Item;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::model::frequency::FreqSum;
use crate::model::{Design, Model};
use crate::output::table::{eval_table, EvalReport};
use crate::study::single;
use clap::{Args, ValueEnum};
use std::sync::Arc;

/// How the linear model is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Integrate trajectories over the road realisations.
    Time,
    /// From the road PSD (linear model only).
    Freq,
}

#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Suspension model.
    #[arg(long, value_enum, default_value = "mr")]
    pub model: Model,
    /// Suspension stiffness k_s, N/m.
    #[arg(
        long,
        default_value_t = 16_000.0,
        value_name = "N_PER_M",
        allow_hyphen_values = true
    )]
    pub ks: f64,
    /// Factor on the MR damper's α, c0 and c1 (MR model).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub damper_scale: f64,
    /// Time or frequency domain (frequency: linear model only; default for it).
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Frequency-domain form: the band integral or the sum over the harmonics.
    #[arg(long, value_enum, default_value = "continuous")]
    pub freq_sum: FreqSum,
    /// Re-run a sample of trajectories at half the step and report the estimated error.
    #[arg(long)]
    pub check_accuracy: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EvalArgs) -> Result<()> {
    let cfg: Config = load_config(&a.physics)?;
    let design = Design {
        damper_scale: a.damper_scale,
        ..cfg.vehicle.design(a.ks)
    };
    design.validate()?;
    let method = a.method.unwrap_or(match a.model {
        Model::Linear => Method::Freq,
        Model::Mr => Method::Time,
    });
    let report = match method {
        Method::Freq => {
            if a.model != Model::Linear {
                return Err(Error::invalid(
                    "method",
                    "freq",
                    "the frequency domain is for the linear model only; use --method time",
                ));
            }
            if a.check_accuracy {
                return Err(Error::invalid(
                    "check-accuracy",
                    "with --method freq",
                    "needs --method time",
                ));
            }
            let roads = &cfg.road;
            EvalReport {
                model: a.model,
                backend: "frequency-domain".into(),
                device: format!("{:?} band form", a.freq_sum).to_lowercase(),
                results: single::frequency_domain(
                    &cfg.vehicle,
                    &design,
                    &roads.spectrum(),
                    &roads.harmonics,
                    &cfg.speeds.values,
                    a.freq_sum,
                    &cfg.weights,
                ),
                accuracy: None,
                damper_static_preload: None,
            }
        }
        Method::Time => {
            let roads = Arc::new(cfg.road.build()?);
            let scenario = cfg.scenario(a.model, roads)?;
            let prepared = scenario.prepare()?;
            let (mut evaluator, line) = a.backend.open(cfg.integration.precision)?;
            eprintln!("{line}");
            let results =
                single::time_domain(evaluator.as_mut(), &prepared, &design, &cfg.weights)?;
            let accuracy = if a.check_accuracy {
                let items: Vec<Item> = (0..prepared.grids.len())
                    .map(|speed| Item { design, speed })
                    .collect();
                Some(single::check_accuracy(
                    evaluator.as_mut(),
                    &prepared,
                    &items,
                    16,
                )?)
            } else {
                None
            };
            EvalReport {
                model: a.model,
                backend: evaluator.backend().into(),
                device: evaluator.device(),
                results,
                accuracy,
                damper_static_preload: (a.model == Model::Mr)
                    .then(|| cfg.damper().map(|d| d.static_preload()))
                    .transpose()?,
            }
        }
    };
    if a.json {
        super::emit(
            &(serde_json::to_string_pretty(&report).expect("report serialises")
                + "
"),
        )?;
    } else {
        super::emit(&eval_table(&report))?;
    }
    Ok(())
}
