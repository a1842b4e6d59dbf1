//! epimorph-classify: morphology features and labels of tissue states, the
//! state diagram over a sweep, and the σ*(α+β) fit.
//!
//! The library has no heavy dependencies, so the sweep labels every run as it
//! finishes; the `classify` binary aggregates finished sweeps.

pub mod accuracy;
pub mod bands;
pub mod boundary;
pub mod cli;
pub mod diagram;
pub mod excursion;
pub mod exit;
pub mod features;
pub mod field;
pub mod figures;
pub mod frames;
pub mod labels;
pub mod moments;
pub mod orientation;
pub mod paper;
pub mod phase;
pub mod plot;
pub mod relabel;
pub mod report;
pub mod sigma_star;
pub mod spectrum;
pub mod stats;
pub mod store;
pub mod vtk;

/// An error and its causes on one line, each said once: a cause whose text
/// the message before it already holds (a `thiserror` message that prints
/// its source) is not repeated.
pub fn error_text(e: &(dyn std::error::Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let said = c.to_string();
        if !text.contains(&said) {
            text.push_str(": ");
            text.push_str(&said);
        }
        cause = c.source();
    }
    text
}
