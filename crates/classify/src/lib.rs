//! epimorph-classify: morphology features and labels of tissue states, the
//! state diagram over a sweep, and the σ*(α+β) fit.
//!
//! The library has no heavy dependencies, so the sweep labels every run as it
//! finishes; the `classify` binary aggregates finished sweeps.

pub mod accuracy;
pub mod diagram;
pub mod excursion;
pub mod features;
pub mod field;
pub mod figures;
pub mod labels;
pub mod moments;
pub mod orientation;
pub mod phase;
pub mod plot;
pub mod relabel;
pub mod report;
pub mod sigma_star;
pub mod spectrum;
pub mod store;
pub mod vtk;
