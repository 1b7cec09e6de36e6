//! What the commands compute: one design evaluated per speed (`eval`), and the optimisation
//! study (`run`).

pub mod single;
