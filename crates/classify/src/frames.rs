//! A run played back from its saved states (its `morphology_every`
//! snapshots, checkpoint and final state): as a ParaView series, one `.vtp`
//! per state and a `.pvd` collection over them, and as a movie, height-map
//! frames with the time and the state's label, and an animated GIF, like
//! the paper's supplementary movies of folds, previlli, villi and
//! labyrinths forming.

use std::fs::File;
use std::path::{Path, PathBuf};

use epimorph_core::state::{SimState, write_atomic};

use crate::features::Surfaces;
use crate::field::Scene;
use crate::labels::label;
use crate::plot::{frame_width, height_frame, height_range};
use crate::report::ReportError;
use crate::store::{RunFolder, StoreError};
use crate::vtk::{Encoding, pvd, vtp};
use epimorph_core::files::FileError;

/// What was written: the collection or the GIF, its frames and where.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    pub path: PathBuf,
    pub frames: usize,
    /// The folder of the per-state files (`.vtp`s or frame PNGs).
    pub folder: PathBuf,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| {
        ReportError::Io(FileError {
            path: path.into(),
            source,
        })
    }
}

/// The run's saved states in time order; an error where it has none.
fn states(run_dir: &Path) -> Result<Vec<(f64, PathBuf)>, ReportError> {
    if !run_dir.is_dir() {
        return Err(ReportError::NoStates(
            run_dir.into(),
            "not a run folder".into(),
        ));
    }
    let states = RunFolder::at(run_dir).saved_states()?;
    if states.is_empty() {
        return Err(ReportError::NoStates(
            run_dir.into(),
            "no saved state (final.state.json, checkpoint.state.json, or state-tT.state.json where the plan sets morphology_every)".into(),
        ));
    }
    Ok(states)
}

/// Writes `RUN_DIR/paraview/tT.vtp` for each saved state and
/// `RUN_DIR/paraview/run.pvd` over them, which ParaView opens as one
/// time-dependent data set.
pub fn write_paraview(run_dir: &Path, encoding: Encoding) -> Result<Written, ReportError> {
    let states = states(run_dir)?;
    let folder = run_dir.join("paraview");
    std::fs::create_dir_all(&folder).map_err(io(&folder))?;
    let mut frames = Vec::new();
    for (t, path) in &states {
        let s = SimState::load(path)?;
        let name = format!("t{t}.vtp");
        let file = folder.join(&name);
        write_atomic(
            &file,
            vtp(&s.tissue, s.params.alpha_plus_beta(), encoding).as_bytes(),
        )
        .map_err(StoreError::Write)?;
        frames.push((*t, name));
    }
    let path = folder.join("run.pvd");
    write_atomic(&path, pvd(&frames).as_bytes()).map_err(StoreError::Write)?;
    Ok(Written {
        path,
        frames: frames.len(),
        folder,
    })
}

/// How a movie is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovieOptions {
    /// Frame height in pixels; the width follows from the box's shape.
    pub height: u32,
    /// Time each frame is shown, in hundredths of a second.
    pub delay_cs: u16,
}

impl Default for MovieOptions {
    fn default() -> Self {
        Self {
            height: 400,
            delay_cs: 25,
        }
    }
}

/// Writes the run's movie: `RUN_DIR/movie/frame-NNN.png`, one per saved
/// state, and `RUN_DIR/movie.gif`, looping. Every frame has the movie's
/// largest box as its axes (the tissue is seen to shrink under
/// compression) and its largest height excursion as its colour scale, and
/// is titled with its time and the label measured on its state.
pub fn write_movie(run_dir: &Path, opts: &MovieOptions) -> Result<Written, ReportError> {
    let states = states(run_dir)?;
    let loaded: Vec<(f64, SimState)> = states
        .iter()
        .map(|(t, p)| Ok((*t, SimState::load(p)?)))
        .collect::<Result<_, ReportError>>()?;
    let extent = loaded.iter().fold((0.0f64, 0.0f64), |(x, y), (_, s)| {
        (x.max(s.tissue.bbox.lx), y.max(s.tissue.bbox.ly))
    });
    let range = loaded
        .iter()
        .map(|(_, s)| height_range(&s.tissue))
        .fold(1e-9, f64::max);
    let folder = run_dir.join("movie");
    std::fs::create_dir_all(&folder).map_err(io(&folder))?;
    let gif_path = run_dir.join("movie.gif");
    let tmp = run_dir.join(format!(".movie.gif.{}.tmp", std::process::id()));
    let file = File::create(&tmp).map_err(io(&tmp))?;
    let (w, h) = (frame_width(extent, opts.height), opts.height);
    let gif_err = |e: gif::EncodingError| {
        ReportError::Io(FileError {
            path: gif_path.clone(),
            source: std::io::Error::other(e),
        })
    };
    let mut encoder = gif::Encoder::new(file, w as u16, h as u16, &[]).map_err(gif_err)?;
    encoder.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
    for (k, (t, s)) in loaded.iter().enumerate() {
        let sim = s
            .clone()
            .into_simulation()
            .map_err(|source| ReportError::Sim {
                path: states[k].1.clone(),
                source,
            })?;
        let l = label(&Surfaces::of(&Scene::of_simulation(&sim)));
        let title = format!(
            "σ {}, β−α {}, t = {t:.0}: {} ({:.2})",
            sim.params.sigma,
            ((sim.params.beta - sim.params.alpha) * 1e9).round() / 1e9,
            l.morphology,
            l.confidence
        );
        let rgb = height_frame(&s.tissue, &title, range, extent, (w, h)).map_err(|message| {
            ReportError::Plot(crate::plot::PlotError {
                path: gif_path.display().to_string(),
                message,
            })
        })?;
        let png = folder.join(format!("frame-{k:03}.png"));
        let png_tmp = folder.join(format!(".frame-{k:03}.{}.tmp.png", std::process::id()));
        image::save_buffer(&png_tmp, &rgb, w, h, image::ColorType::Rgb8).map_err(|e| {
            ReportError::Io(FileError {
                path: png.clone(),
                source: std::io::Error::other(e),
            })
        })?;
        std::fs::rename(&png_tmp, &png).map_err(io(&png))?;
        let mut frame = gif::Frame::from_rgb_speed(w as u16, h as u16, &rgb, 10);
        frame.delay = opts.delay_cs;
        encoder.write_frame(&frame).map_err(gif_err)?;
    }
    let file = encoder.into_inner().map_err(gif_err)?;
    file.sync_all().map_err(io(&tmp))?;
    std::fs::rename(&tmp, &gif_path).map_err(io(&gif_path))?;
    Ok(Written {
        path: gif_path,
        frames: loaded.len(),
        folder,
    })
}
