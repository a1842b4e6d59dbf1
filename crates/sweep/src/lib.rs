//! epimorph-sweep: runs scenes of the vertex model and writes their outputs.
//!
//! The `sweep` binary is a thin layer over this library.

pub mod inspect;
pub mod scene;
