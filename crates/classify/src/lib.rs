//! epimorph-classify: features of tissue states from which morphologies are labelled.
//!
//! This crate grows into the morphology classifier, state diagram and σ* fit; it
//! starts with the height statistics every label needs.

pub mod features;
pub mod moments;
pub mod spectrum;
