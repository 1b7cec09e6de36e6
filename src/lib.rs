pub mod batch;
pub mod bench;
pub mod cli;
pub mod config;
pub mod designs;
pub mod drive;
pub mod error;
pub mod eval;
pub mod model;
pub mod optim;
pub mod output;
pub mod serde_float;
pub mod signal;
pub mod sim;
pub mod stats;
pub mod study;

pub use error::{Error, Result};
