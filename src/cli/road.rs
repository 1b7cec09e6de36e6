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
use crate::output::files::{to_csv, write_atomic};
use clap::Args;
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

/// One row of the exported road: time s, position m, height m.
#[derive(serde::Serialize)]
struct RoadRow {
    t_s: f64,
    x_m: f64,
    z_m: f64,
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
    let rows: Vec<RoadRow> = (trace.t.iter().zip(&trace.x).zip(&trace.z))
        .map(|((&t_s, &x_m), &z_m)| RoadRow { t_s, x_m, z_m })
        .collect();
    let csv = to_csv(&rows);
    let rows = rows.len();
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
