//! What the tool writes: tables on stdout, and (for studies) files.

pub mod table;
