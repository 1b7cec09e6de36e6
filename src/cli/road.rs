//! `suspgpu road`: exports one road realisation, as the simulator reads it at one speed, as CSV
//! (t_s,x_m,z_m), with a figure of the profile and its PSD beside it.
//!
//! The rows are the nodes of the time grid that `run` and `eval` integrate on at that speed:
//! t = k dt, k = 0..=K, with dt = T / ceil(T / dt_max) (dt_max: `--dt`, default 1e-3 s for the
//! exact-w integrator, 2.5e-5 s for rk4), T = L / v over the road length L (`--length`, default
//! 100 m) plus the warm-up (`--warmup`) before it; x = v t, z = z_r(x). At 10 m/s with the
//! defaults that is 10 001 rows 1 cm apart.

use super::args::{load_config, PhysicsArgs};
use crate::error::{Error, Result};
use crate::model::Model;
use crate::output::figures::{render, road_export_figure};
use crate::output::files::write_atomic;
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Debug, Clone, Args)]
pub struct RoadArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// Which realisation, 0-based (the study's realisation of the same index and seed).
    #[arg(long, default_value_t = 0)]
    pub realisation: usize,
    /// CSV file to write (t_s,x_m,z_m); the figure goes beside it as STEM.svg.
    #[arg(short, long, value_name = "FILE")]
    pub out: PathBuf,
}

pub fn run(a: RoadArgs) -> Result<()> {
    let cfg = load_config(&a.physics)?;
    if a.physics.speeds.is_none() || cfg.speeds.values.len() != 1 {
        return Err(Error::invalid(
            "speeds",
            a.physics.speeds.as_deref().unwrap_or("(none)"),
            "`suspgpu road` exports the road at exactly one speed, e.g. --speeds 10 (m/s)",
        ));
    }
    let speed = cfg.speeds.values[0];
    let roads = Arc::new(cfg.road.build()?);
    let trace = cfg
        .scenario(Model::Linear, roads.clone())?
        .road_trace(speed, a.realisation)?;
    let rows = trace.t.len();
    let mut csv = String::with_capacity(rows * 48);
    csv.push_str("t_s,x_m,z_m\n");
    for ((t, x), z) in trace.t.iter().zip(&trace.x).zip(&trace.z) {
        let _ = writeln!(csv, "{t},{x},{z}");
    }
    if let Some(parent) = a.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|source| Error::Write {
            path: parent.to_path_buf(),
            source,
        })?;
    }
    write_atomic(&a.out, csv.as_bytes())?;
    let mut svg_path = a.out.with_extension("svg");
    if svg_path == a.out {
        svg_path = a.out.with_extension("psd.svg");
    }
    let file = svg_path
        .file_name()
        .map_or("road.svg".into(), |f| f.to_string_lossy().into_owned());
    let length = cfg.road.warmup + cfg.road.length;
    let fig = road_export_figure(&file, &cfg.road, &roads, a.realisation, speed, length);
    write_atomic(&svg_path, render(&fig)?.as_bytes())?;
    println!(
        "wrote {} ({rows} rows, dt = {} s, {} m apart), {}",
        a.out.display(),
        trace.dt,
        speed * trace.dt,
        svg_path.display()
    );
    Ok(())
}
