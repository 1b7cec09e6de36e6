pub mod batch;
pub mod error;
pub mod eval;
pub mod model;
pub mod sim;

pub use error::{Error, Result};
