//! A run played back from its saved states: the movie (one PNG frame a state,
//! a looping GIF of the same frames, sized from the run's largest box) and
//! the ParaView series.

use std::path::{Path, PathBuf};

use epimorph_classify::frames::{MovieOptions, write_movie, write_paraview};
use epimorph_classify::plot::frame_width;
use epimorph_classify::vtk::Encoding;
use epimorph_core::state::SimState;
use epimorph_core::{SimParams, Simulation, Strain, honeycomb};

/// A run folder holding a compressed tissue's states at t = 2, 4, 6 (as
/// `morphology_every` saves them) and its final state at t = 8.
fn run_folder(test: &str) -> (PathBuf, Vec<(f64, f64)>) {
    let dir = std::env::temp_dir().join(format!("epimorph-frames-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut params = SimParams::new(2.0, 0.0);
    params.strain = Strain::UniaxialX {
        eps: 0.2,
        duration: 8.0,
    };
    let mut sim = Simulation::new(honeycomb(4, 6, 2.0).unwrap(), params, 3).unwrap();
    let mut boxes = Vec::new();
    for t in [2.0, 4.0, 6.0, 8.0] {
        sim.run_until(t).unwrap();
        let name = if t == 8.0 {
            "final.state.json".to_string()
        } else {
            format!("state-t{t}.state.json")
        };
        SimState::of(&sim).save(&dir.join(name)).unwrap();
        boxes.push((sim.tissue.bbox.lx, sim.tissue.bbox.ly));
    }
    (dir, boxes)
}

/// The logical screen size of a GIF (bytes 6–9, little-endian) and how many
/// image descriptors (frames) follow its header.
fn gif_size_and_frames(path: &Path) -> ((u16, u16), usize) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a", "{}", path.display());
    let size = (
        u16::from_le_bytes([bytes[6], bytes[7]]),
        u16::from_le_bytes([bytes[8], bytes[9]]),
    );
    let frames = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap()
        .into_iter()
        .count();
    (size, frames)
}

#[test]
fn a_movie_has_a_frame_per_saved_state_on_the_largest_box() {
    let (dir, boxes) = run_folder("movie");
    // The box shrinks along x only: the first state's is the largest.
    assert!(
        boxes
            .windows(2)
            .all(|w| w[1].0 < w[0].0 && w[1].1 == w[0].1)
    );
    let opts = MovieOptions {
        height: 200,
        delay_cs: 10,
    };
    let written = write_movie(&dir, &opts).unwrap();
    assert_eq!(written.frames, 4);
    assert_eq!(written.path, dir.join("movie.gif"));
    let width = frame_width(boxes[0], opts.height);
    let ((w, h), frames) = gif_size_and_frames(&written.path);
    assert_eq!((w as u32, h as u32), (width, opts.height));
    assert_eq!(frames, 4);
    for k in 0..4 {
        let png = written.folder.join(format!("frame-{k:03}.png"));
        let img = image::open(&png).unwrap();
        assert_eq!((img.width(), img.height()), (width, opts.height), "{k}");
    }
    // Nothing half-written is left beside them.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .chain(std::fs::read_dir(&written.folder).unwrap())
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_paraview_series_lists_every_saved_state_in_time_order() {
    let (dir, _) = run_folder("paraview");
    let written = write_paraview(&dir, Encoding::Ascii).unwrap();
    assert_eq!(written.frames, 4);
    let pvd = std::fs::read_to_string(&written.path).unwrap();
    let times: Vec<f64> = pvd
        .match_indices("timestep=\"")
        .map(|(i, m)| {
            let rest = &pvd[i + m.len()..];
            rest[..rest.find('"').unwrap()].parse().unwrap()
        })
        .collect();
    assert_eq!(times, [2.0, 4.0, 6.0, 8.0]);
    for t in times {
        assert!(
            written.folder.join(format!("t{t}.vtp")).is_file(),
            "t = {t}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_folder_without_states_has_no_movie() {
    let dir = std::env::temp_dir().join(format!("epimorph-frames-empty-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let err = write_movie(&dir, &MovieOptions::default()).unwrap_err();
    assert!(err.to_string().contains("no saved state"), "{err}");
    assert!(!dir.join("movie.gif").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
