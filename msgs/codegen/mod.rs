//! The `.msg` → Rust code generator used by `build.rs` (and by the parser tests).

pub mod generate;
pub mod parse;
pub mod sha256;
pub mod type_hash;
