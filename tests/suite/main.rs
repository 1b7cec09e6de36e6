//! Every integration test of suspgpu, in one binary: one link of the library, wgpu, naga and
//! plotters instead of one per file. Each module is one area; `common` holds their helpers.

mod classes;
mod cli;
mod common;
mod constraints;
mod control;
mod designs;
mod dispatch;
mod drive;
mod drive_half_car;
mod figures;
mod finite;
mod folders;
mod gpu;
mod gpu_half_car;
mod half_car;
mod half_car_cli;
mod half_car_time;
mod help;
mod inputs;
mod iso2631;
mod laws;
mod layers;
mod metric_set;
mod optim;
mod pareto;
mod physics;
mod progress;
mod recorded;
mod resume;
mod robustness;
mod shards;
mod signals;
mod study;
mod vector_units;
mod vehicle;
