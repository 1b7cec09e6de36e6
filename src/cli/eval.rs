//! `suspgpu eval`: one design at every speed, or with `--designs` a table of designs as one
//! batch.

use super::args::{load_config, BackendArgs, PhysicsArgs};
use crate::batch::Item;
use crate::config::{describe, describe_vehicle, laws_text, Config, Method};
use crate::designs::{
    frequency_domain_parts, read_designs, DesignEvaluator, Evaluation, Format, RowWriter,
};
use crate::designs::{half_car, single};
use crate::error::{read_bounded, read_limited, Error, Result, MAX_TABLE_INPUT_BYTES};
use crate::eval::select::Backend;
use crate::model::frequency::FreqSum;
use crate::model::space::VehicleDesign;
use crate::model::{Design, HalfCarDesign, Model, Parameter, QuarterCar, VehicleKind};
use crate::output::files::{write_atomic_with, write_error};
use crate::output::progress::CountBar;
use crate::output::table::{eval_table, half_car_eval_table, EvalReport};
use clap::Args;
use std::io::{BufWriter, ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, Clone, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Suspension model.
    #[arg(long, value_enum, default_value = "mr")]
    pub model: Model,
    /// Suspension stiffness k_s, N/m [default: 16000].
    #[arg(long, value_name = "N_PER_M", allow_hyphen_values = true)]
    pub ks: Option<f64>,
    /// Half car: front suspension stiffness k_f, N/m [default: 16000].
    #[arg(long, value_name = "N_PER_M", allow_hyphen_values = true)]
    pub kf: Option<f64>,
    /// Half car: rear suspension stiffness k_r, N/m [default: 16000].
    #[arg(long, value_name = "N_PER_M", allow_hyphen_values = true)]
    pub kr: Option<f64>,
    /// Half car: front linear damping c_f, N s/m [default: --c, 1425].
    #[arg(long, value_name = "NS_PER_M", allow_hyphen_values = true)]
    pub cf: Option<f64>,
    /// Half car: rear linear damping c_r, N s/m [default: --c, 1425].
    #[arg(long, value_name = "NS_PER_M", allow_hyphen_values = true)]
    pub cr: Option<f64>,
    /// Factor on the MR damper's α, c0 and c1 (MR model) [default: 1].
    #[arg(long, allow_hyphen_values = true)]
    pub damper_scale: Option<f64>,
    /// Command voltage v of `--control passive`, V, within [0, v_max] [default: 0].
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    pub voltage: Option<f64>,
    /// Gain G of `--control skyhook-continuous` and `hybrid`, V s/m [default: 50].
    #[arg(long, value_name = "V_S_PER_M", allow_hyphen_values = true)]
    pub control_gain: Option<f64>,
    /// Blend σ of `--control hybrid`, in [0, 1]: 1 is skyhook, 0 groundhook [default: 0.5].
    #[arg(long, allow_hyphen_values = true)]
    pub blend: Option<f64>,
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
    /// CSV of designs (`-`: standard input): a header of genes `ks` (N/m) and optionally `c`
    /// (N s/m, default --c; linear model), `damper_scale` (default 1; MR model) and the law's
    /// `voltage`, `control_gain`, `blend` (defaults as their flags'), one design per row; all of
    /// them run as one batch and print one row per (design, speed). The half car's: `kf`, `kr`
    /// (N/m) and optionally each axle's other genes, `cf`, `cr` (N s/m, default --c),
    /// `damper_scale_front`, `damper_scale_rear` and the law's `<gene>_front`, `<gene>_rear`.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["ks", "kf", "kr", "cf", "cr", "damper_scale", "voltage", "control_gain", "blend", "check_accuracy", "json"])]
    pub designs: Option<PathBuf>,
    /// Output of --designs (default csv).
    #[arg(long, value_enum, requires = "designs")]
    pub format: Option<Format>,
    /// With --designs: one more row per road after each (design, speed).
    #[arg(long, requires = "designs")]
    pub per_road: bool,
    /// With --designs: write to FILE (atomically) instead of stdout.
    #[arg(long, value_name = "FILE", requires = "designs")]
    pub out: Option<PathBuf>,
    /// No progress or backend line on stderr (notes and errors stay).
    #[arg(short, long)]
    pub quiet: bool,
}

/// The method asked for (or the model's default), checked against the model and the flags.
fn method(a: &EvalArgs) -> Result<Method> {
    let method = a.method.unwrap_or(match a.model {
        Model::Linear => Method::Freq,
        Model::Mr => Method::Time,
    });
    if method == Method::Freq {
        if a.model != Model::Linear {
            return Err(Error::invalid(
                "method",
                "freq",
                "the frequency domain is for the linear model only; use --method time",
            ));
        }
        for (flag, given) in [
            ("check-accuracy", a.check_accuracy),
            ("per-road", a.per_road),
        ] {
            if given {
                return Err(Error::invalid(
                    flag,
                    "with --method freq",
                    "needs --method time",
                ));
            }
        }
    }
    Ok(method)
}

/// The design flags given, each one the model and its law run as given; `--control` needs the
/// MR model.
fn design_flags(a: &EvalArgs, cfg: &Config) -> Result<Vec<(Parameter, f64)>> {
    if a.model == Model::Linear && !cfg.control.is_empty() {
        return Err(Error::invalid(
            "control",
            laws_text::names(&cfg.control),
            "a control law commands the MR model's damper, and --model linear has none: use --model mr",
        ));
    }
    refuse_unread_car_damping(a, cfg)?;
    let flags = [
        (Parameter::Damping, a.physics.damping),
        (Parameter::DamperScale, a.damper_scale),
        (Parameter::Voltage, a.voltage),
        (Parameter::ControlGain, a.control_gain),
        (Parameter::Blend, a.blend),
    ];
    let given = flags.into_iter().filter_map(|(p, v)| v.map(|v| (p, v)));
    given
        .map(|(p, v)| cfg.refuse_unrun(a.model, p, v).map(|()| (p, v)))
        .collect()
}

/// A config file's `[vehicle] damping` where the model reads none, refused as `--c` is (the flag,
/// when given, is checked with the other design flags).
fn refuse_unread_car_damping(a: &EvalArgs, cfg: &Config) -> Result<()> {
    let damping = cfg.vehicle.damping;
    if a.physics.damping.is_some() || damping == QuarterCar::default().damping {
        return Ok(());
    }
    match cfg.unrun(a.model, Parameter::Damping, damping)? {
        Some(why) => Err(Error::invalid("[vehicle] damping", damping, &why)),
        None => Ok(()),
    }
}

/// The design table's file, or standard input for `-`.
fn read_input(path: &Path) -> Result<(String, PathBuf)> {
    let stdin = path == Path::new("-");
    let name = if stdin {
        PathBuf::from("<stdin>")
    } else {
        path.to_path_buf()
    };
    if !stdin {
        return Ok((read_bounded(path, MAX_TABLE_INPUT_BYTES)?, name));
    }
    match read_limited(std::io::stdin(), MAX_TABLE_INPUT_BYTES) {
        Ok(Some(text)) => Ok((text, name)),
        Ok(None) => Err(Error::invalid(
            "designs",
            "-",
            &format!("standard input holds more than the limit of {MAX_TABLE_INPUT_BYTES} bytes"),
        )),
        Err(source) => Err(Error::Io { path: name, source }),
    }
}

/// What evaluates a design table: the frequency domain, or an evaluator in the time domain.
enum Batches<'a> {
    Freq(&'a Config, FreqSum),
    Time(Box<DesignEvaluator>),
}

impl Batches<'_> {
    /// `designs` part by part, each told to `each` once it ran.
    fn parts(
        &mut self,
        designs: &[Design],
        each: &mut dyn FnMut(Evaluation) -> Result<()>,
    ) -> Result<()> {
        match self {
            Batches::Freq(cfg, form) => frequency_domain_parts(cfg, designs, *form, each),
            Batches::Time(ev) => ev.evaluate_parts(designs, each),
        }
    }
}

/// `eval --designs`: the table as one batch, its rows written part by part as the parts run,
/// so that what is held does not grow with the table (its designs aside). Nothing is written
/// unless every row is valid; `--out` appears only once every part ran, standard output gets
/// the parts as they come.
fn run_designs(a: &EvalArgs, cfg: &Config, path: &Path) -> Result<()> {
    let method = method(a)?;
    let (text, source) = read_input(path)?;
    let designs = read_designs(&text, &source, cfg, a.model)?;
    drop(text);
    let mut batches = match method {
        Method::Freq => Batches::Freq(cfg, a.freq_sum),
        Method::Time => {
            cfg.check_steps(a.model, &designs, "the design table")?;
            let backend = Backend::resolve(a.backend.backend)?;
            let ev = DesignEvaluator::open(cfg, a.model, backend, a.backend.adapter.as_deref())?;
            super::tell(a.quiet, ev.backend_line());
            Batches::Time(Box::new(ev))
        }
    };
    let genes = cfg.genes_read(a.model)?;
    let mut bar = CountBar::designs(a.quiet);
    bar.tell(0, designs.len());
    write_table(a, |out, name| {
        let mut rows = RowWriter::new(out, a.format.unwrap_or(Format::Csv));
        batches.parts(&designs, &mut |part| {
            (rows.write(&part.rows(&designs, &genes, a.per_road))).map_err(write_error(name))?;
            bar.tell(part.end(), designs.len());
            Ok(())
        })
    })
}

/// `eval --vehicle half-car --designs`: the table (columns kf, kr and each axle's other genes)
/// in the frequency domain or as one batch in the time domain, its rows written part by part as
/// the quarter car's.
fn run_half_car_designs(a: &EvalArgs, cfg: &Config, path: &Path) -> Result<()> {
    let method = method(a)?;
    let (text, source) = read_input(path)?;
    let designs = half_car::read_designs(&text, &source, cfg, a.model)?;
    drop(text);
    let mut evaluator = match method {
        Method::Freq => None,
        Method::Time => {
            cfg.check_half_car_steps(a.model, &designs, "the design table")?;
            let backend = Backend::resolve(a.backend.backend)?;
            let ev = DesignEvaluator::open(cfg, a.model, backend, a.backend.adapter.as_deref())?;
            super::tell(a.quiet, ev.backend_line());
            Some(ev)
        }
    };
    let genes = cfg.genes_read(a.model)?;
    let mut bar = CountBar::designs(a.quiet);
    bar.tell(0, designs.len());
    write_table(a, |out, name| {
        let mut rows = RowWriter::new(out, a.format.unwrap_or(Format::Csv));
        let mut each = |part: crate::designs::HalfCarEvaluation| {
            let part_rows = part.rows(&cfg.half_car, &designs, &genes, a.per_road);
            rows.write(&part_rows).map_err(write_error(name))?;
            bar.tell(part.end(), designs.len());
            Ok(())
        };
        match &mut evaluator {
            None => half_car::frequency_domain_parts(cfg, &designs, a.freq_sum, &mut each),
            Some(ev) => ev.evaluate_parts(&designs, &mut each),
        }
    })
}

/// Writes a design table's results by `write` (into the writer given, named in errors by the
/// path): into `--out`, which appears only once every part ran, or onto standard output as the
/// parts come.
fn write_table(
    a: &EvalArgs,
    mut write: impl FnMut(&mut dyn Write, &Path) -> Result<()>,
) -> Result<()> {
    match &a.out {
        Some(out) => write_atomic_with(out, |file| write(file, out)),
        None => {
            let stdout = Path::new("<stdout>");
            match write(&mut BufWriter::new(std::io::stdout().lock()), stdout) {
                // A closed pipe (`suspgpu eval --designs t.csv | head`) ends the table quietly.
                Err(Error::Write { source, .. }) if source.kind() == ErrorKind::BrokenPipe => {
                    Ok(())
                }
                done => done,
            }
        }
    }
}

pub fn run(a: EvalArgs) -> Result<()> {
    let cfg: Config = load_config(&a.physics)?;
    refuse_other_axles(&a, cfg.vehicle_kind)?;
    if cfg.vehicle_kind == VehicleKind::HalfCar {
        return run_half_car(&a, &cfg);
    }
    let flags = design_flags(&a, &cfg)?;
    if let Some(path) = &a.designs {
        return run_designs(&a, &cfg, path);
    }
    let ks = a.ks.unwrap_or(Design::default().ks);
    let design = (flags.into_iter()).fold(cfg.vehicle.design(ks), |d, (p, v)| d.with(p, v));
    design.validate()?;
    let report = match method(&a)? {
        Method::Freq => {
            let roads = &cfg.road;
            EvalReport {
                vehicle: VehicleKind::QuarterCar,
                model: a.model,
                backend: FREQUENCY_DOMAIN.into(),
                device: band_form(a.freq_sum),
                results: single::frequency_domain(
                    &cfg.vehicle,
                    &design,
                    &roads.spectrum(),
                    &roads.harmonics,
                    &cfg.speeds.values,
                    a.freq_sum,
                    &cfg.weights,
                )?,
                accuracy: None,
                damper_static_preload: None,
            }
        }
        Method::Time => {
            cfg.check_steps(a.model, &[design], "--ks and --damper-scale")?;
            let roads = Arc::new(cfg.road.build()?);
            let scenario = cfg.scenario(a.model, roads)?;
            let prepared = scenario.prepare()?;
            let (mut evaluator, line) = a.backend.open(cfg.integration.precision)?;
            super::tell(a.quiet, &line);
            let results =
                single::time_domain(evaluator.as_mut(), &prepared, &design, &cfg.weights)?;
            for r in &results {
                let what = || format!("{} at {} m/s", describe(a.model, &design), r.speed);
                r.summary.require(what)?;
            }
            let accuracy = if a.check_accuracy {
                let design = VehicleDesign::QuarterCar(design);
                let items: Vec<Item<_>> = (0..prepared.grids.len())
                    .map(|speed| Item { design, speed })
                    .collect();
                Some(crate::study::objective::check_accuracy(
                    evaluator.as_mut(),
                    &prepared.into(),
                    &items,
                    16,
                )?)
            } else {
                None
            };
            EvalReport {
                vehicle: VehicleKind::QuarterCar,
                model: a.model,
                backend: evaluator.backend().name().into(),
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
        super::emit(&json(&report))?;
    } else {
        super::emit(&eval_table(&report))?;
    }
    Ok(())
}

/// What the report names as the backend of a frequency-domain eval.
const FREQUENCY_DOMAIN: &str = "frequency-domain";

/// The frequency-domain form as the report names its device: `continuous band form`.
fn band_form(form: FreqSum) -> String {
    format!("{form:?} band form").to_lowercase()
}

/// The report as `--json` prints it.
fn json<R: serde::Serialize>(report: &EvalReport<R>) -> String {
    serde_json::to_string_pretty(report).expect("report serialises") + "\n"
}

/// Refuses the suspension flags of the other kind's axles: `--ks` sets the quarter car's one
/// axle, `--kf --kr --cf --cr` the half car's two.
fn refuse_other_axles(a: &EvalArgs, kind: VehicleKind) -> Result<()> {
    let (flags, why) = match kind {
        VehicleKind::QuarterCar => (
            vec![("kf", a.kf), ("kr", a.kr), ("cf", a.cf), ("cr", a.cr)],
            "sets an axle of the half car (--vehicle half-car); the quarter car has one: use --ks and --c",
        ),
        VehicleKind::HalfCar => (
            vec![("ks", a.ks)],
            "is the quarter car's stiffness, and the half car has one per axle: use --kf and --kr",
        ),
    };
    match flags.into_iter().find_map(|(f, v)| v.map(|v| (f, v))) {
        Some((flag, value)) => Err(Error::invalid(flag, value, why)),
        None => Ok(()),
    }
}

/// The half car's `design` at every speed in the time domain, on the chosen backend.
fn half_car_time_domain(
    a: &EvalArgs,
    cfg: &Config,
    design: &HalfCarDesign,
) -> Result<EvalReport<single::HalfCarSpeedResult>> {
    cfg.check_half_car_steps(a.model, &[*design], "--kf, --kr and --damper-scale")?;
    let prepared = cfg
        .scenario(a.model, Arc::new(cfg.road.build()?))?
        .prepare()?;
    let (mut evaluator, line) = a.backend.open(cfg.integration.precision)?;
    super::tell(a.quiet, &line);
    let results = single::half_car_time_domain(
        evaluator.as_mut(),
        &prepared,
        &cfg.half_car,
        design,
        &cfg.weights,
    )?;
    let named = describe_vehicle(a.model, &VehicleDesign::HalfCar(*design));
    for r in &results {
        r.summary
            .require(|| format!("{named} at {} m/s", r.speed))?;
    }
    Ok(EvalReport {
        vehicle: VehicleKind::HalfCar,
        model: a.model,
        backend: evaluator.backend().name().into(),
        device: evaluator.device(),
        results,
        accuracy: None,
        damper_static_preload: (a.model == Model::Mr)
            .then(|| cfg.damper().map(|d| d.static_preload()))
            .transpose()?,
    })
}

/// The half car's design from `--kf --kr --cf --cr`: the classic stiffness and the car's damping
/// (`--c`) where an axle's flag is not given.
fn half_car_design(a: &EvalArgs, cfg: &Config) -> Result<HalfCarDesign> {
    let axle = |ks: Option<f64>, c| {
        crate::designs::design(&cfg.vehicle, ks.unwrap_or(Design::default().ks), c, None)
    };
    let design = HalfCarDesign {
        axles: [axle(a.kf, a.cf), axle(a.kr, a.cr)],
    };
    design.validate()?;
    Ok(design)
}

/// `eval --vehicle half-car`: one design per axle at every speed, in the frequency domain
/// (the linear model's default) or the time domain.
fn run_half_car(a: &EvalArgs, cfg: &Config) -> Result<()> {
    // `--c` is each axle's damping where `--cf`/`--cr` are not given (`half_car_design`); the
    // MR damper's scale and a law's genes are set at both axles.
    let flags: Vec<_> = (design_flags(a, cfg)?.into_iter())
        .filter(|&(p, _)| p != Parameter::Damping)
        .collect();
    if let Some(path) = &a.designs {
        return run_half_car_designs(a, cfg, path);
    }
    let mut design = half_car_design(a, cfg)?;
    for axle in &mut design.axles {
        *axle = (flags.iter()).fold(*axle, |d, &(p, v)| d.with(p, v));
    }
    design.validate()?;
    let report = match method(a)? {
        Method::Freq => EvalReport {
            vehicle: VehicleKind::HalfCar,
            model: a.model,
            backend: FREQUENCY_DOMAIN.into(),
            device: band_form(a.freq_sum),
            results: single::half_car_frequency_domain(
                &cfg.half_car,
                &design,
                &cfg.road.spectrum(),
                &cfg.road.harmonics,
                &cfg.speeds.values,
                a.freq_sum,
                &cfg.weights,
            )?,
            accuracy: None,
            damper_static_preload: None,
        },
        Method::Time => half_car_time_domain(a, cfg, &design)?,
    };
    match a.json {
        true => super::emit(&json(&report)),
        false => super::emit(&half_car_eval_table(&report)),
    }
}
