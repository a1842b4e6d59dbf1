//! The sense check of a loaded state: numbers no run writes, which the mesh's
//! structure does not rule out and from which every reader would compute
//! nonsense quietly (a vertex 10³⁰⁰ outside the box wraps to an arbitrary
//! point, and the cell around it still gets a label).

use super::SimState;
use crate::geometry::{CellPoints, cell_volume, polygon_area};
use crate::{Layer, PeriodicBox, V3};

/// How far a stored position may lie outside the box `[0, L)`, in box lengths,
/// along x and along y (z is free).
///
/// Apical positions are wrapped into `[0, L)` after every step, T1 and box
/// change, so they lie nowhere outside. A basal position is its apical one
/// plus the vertex's lateral edge, never wrapped apart from it, so it lies
/// outside by up to that edge's in-plane part: 0.27 L at most in the
/// quickstart's states, 0.72 L in the needle cells of a strongly active run
/// just before it failed (`results/stability-diagnosis.txt`). Four box
/// lengths leave room for cells leaning further and for states made by other
/// tools, and still refuse numbers that are no position in this box, whose
/// wrapping would lose their digits.
pub const BOX_MARGIN: f64 = 4.0;

/// A number in a state that no run writes.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Implausible {
    #[error("{name} {} × {}: expected finite positive lengths", num(.lx), num(.ly))]
    Box {
        /// `box` (the tissue's) or `box0`.
        name: &'static str,
        lx: f64,
        ly: f64,
    },
    #[error("vertex {vertex} {layer} position {}: expected finite coordinates", point(.position))]
    NotFinite {
        vertex: usize,
        layer: &'static str,
        position: V3,
    },
    #[error(
        "vertex {vertex} {layer} position {} lies {} outside the box [0, {}) along {axis} (at most {BOX_MARGIN} box lengths expected)",
        point(.position), num(.by), num(.length)
    )]
    OutsideBox {
        vertex: usize,
        layer: &'static str,
        position: V3,
        axis: char,
        /// The distance beyond the nearer face of the box.
        by: f64,
        length: f64,
    },
    #[error("cell {cell} {layer} area {}: expected a finite positive area", num(.area))]
    Area {
        cell: usize,
        layer: &'static str,
        area: f64,
    },
    #[error("cell {cell} volume {}: expected a finite positive volume", num(.volume))]
    Volume { cell: usize, volume: f64 },
}

/// A number as a message shows it: shortest form, in exponent form where
/// the plain one would be long (`1e300`, not 301 digits).
fn num(x: &f64) -> String {
    let a = x.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e6).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn point(p: &V3) -> String {
    format!("({}, {}, {})", num(&p.x), num(&p.y), num(&p.z))
}

/// How far `x` lies outside `[0, length)` beyond [`BOX_MARGIN`] box lengths,
/// as the distance from the box; `None` within.
fn beyond_margin(x: f64, length: f64) -> Option<f64> {
    let by = if x < 0.0 { -x } else { x - length };
    (by > BOX_MARGIN * length).then_some(by)
}

fn check_position(b: PeriodicBox, vertex: usize, layer: Layer, p: V3) -> Result<(), Implausible> {
    let layer = layer.name();
    if !p.iter().all(|x| x.is_finite()) {
        return Err(Implausible::NotFinite {
            vertex,
            layer,
            position: p,
        });
    }
    for (axis, x, length) in [('x', p.x, b.lx), ('y', p.y, b.ly)] {
        if let Some(by) = beyond_margin(x, length) {
            return Err(Implausible::OutsideBox {
                vertex,
                layer,
                position: p,
                axis,
                by,
                length,
            });
        }
    }
    Ok(())
}

impl SimState {
    /// Finite positive boxes, and finite positions within [`BOX_MARGIN`] of
    /// the box: what must hold before a position is read (a version 2 state's
    /// are wrapped on loading).
    pub fn check_positions(&self) -> Result<(), Implausible> {
        let t = &self.tissue;
        for (name, b) in [("box", t.bbox), ("box0", self.box0)] {
            if !(b.lx.is_finite() && b.ly.is_finite() && b.lx > 0.0 && b.ly > 0.0) {
                return Err(Implausible::Box {
                    name,
                    lx: b.lx,
                    ly: b.ly,
                });
            }
        }
        for layer in Layer::BOTH {
            for (v, &p) in t.layer(layer).iter().enumerate() {
                check_position(t.bbox, v, layer, p)?;
            }
        }
        Ok(())
    }

    /// Every cell's apical and basal areas and its volume finite and positive
    /// (a run holds volumes at 1). For a state whose mesh
    /// [`SimState::check`] passed: the cells' rings are read.
    pub fn check_cells(&self) -> Result<(), Implausible> {
        let t = &self.tissue;
        let mut pts = CellPoints::new();
        for cell in 0..t.n_cells() {
            pts.load(t, cell);
            for (layer, ring) in [(Layer::Apical, &pts.apical), (Layer::Basal, &pts.basal)] {
                let area = polygon_area(ring);
                if !(area.is_finite() && area > 0.0) {
                    return Err(Implausible::Area {
                        cell,
                        layer: layer.name(),
                        area,
                    });
                }
            }
            let volume = cell_volume(&pts.apical, &pts.basal);
            if !(volume.is_finite() && volume > 0.0) {
                return Err(Implausible::Volume { cell, volume });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::StateError;
    use crate::{SimParams, Simulation, honeycomb};

    /// A flat honeycomb without noise: exact prisms of volume 1.
    fn honeycomb_state() -> SimState {
        let params = SimParams {
            initial_noise: 0.0,
            ..SimParams::new(2.0, 0.0)
        };
        SimState::of(&Simulation::new(honeycomb(4, 4, 2.0).unwrap(), params, 1).unwrap())
    }

    /// Saves `state` and loads it back.
    fn round_trip(state: &SimState, name: &str) -> Result<SimState, StateError> {
        let dir = std::env::temp_dir().join(format!("epimorph-sense-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{name}.state.json"));
        state.save(&path).unwrap();
        let loaded = SimState::load(&path);
        std::fs::remove_file(&path).unwrap();
        loaded
    }

    /// What a load of `state` refuses, with the file named in the message.
    fn refusal(state: &SimState, name: &str) -> (Implausible, String) {
        match round_trip(state, name) {
            Err(e @ StateError::Implausible { .. }) => {
                let said = e.to_string();
                assert!(said.contains(&format!("{name}.state.json")), "{said}");
                let StateError::Implausible { problem, .. } = e else {
                    unreachable!()
                };
                (problem, said)
            }
            other => panic!("{name}: expected a refusal, got {:?}", other.map(|_| ())),
        }
    }

    #[test]
    fn generated_simulated_and_edge_straddling_states_load() {
        let state = honeycomb_state();
        assert_eq!(round_trip(&state, "generated").unwrap(), state);

        // Active junctions make T1s; some are in progress when it is saved.
        let mut params = SimParams::new(2.0, 0.4);
        params.sigma = 0.6;
        let mut sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params, 5).unwrap();
        for _ in 0..600 {
            sim.step().unwrap();
        }
        assert!(sim.dynamics.t1_counts.merged > 0, "no T1 to test");
        let state = SimState::of(&sim);
        assert_eq!(round_trip(&state, "simulated").unwrap(), state);

        // Rings across the box's edges, and a basal layer leaning by 0.6 of
        // the box along x (a shear: volumes unchanged), so that basal
        // positions lie up to 0.6 L outside the box.
        let mut state = honeycomb_state();
        let t = &mut state.tissue;
        let (lx, ly) = (t.bbox.lx, t.bbox.ly);
        t.translate(V3::new(0.37 * lx, 0.41 * ly, 0.0));
        for p in &mut t.basal {
            p.x += 0.6 * lx;
        }
        assert!(t.basal.iter().any(|p| p.x >= 1.5 * lx), "no basal far out");
        // Only a ring that wraps spans half the box in stored coordinates.
        let crossing = t.cells.iter().any(|ring| {
            let xs = ring.iter().map(|&v| t.apical[v as usize].x);
            xs.clone().fold(f64::MIN, f64::max) - xs.fold(f64::MAX, f64::min) > 0.5 * lx
        });
        assert!(crossing, "no ring across the edge");
        let loaded = round_trip(&state, "straddling").unwrap();
        assert_eq!(loaded, state);
        let volumes = crate::geometry::cell_volumes(&loaded.tissue);
        assert!(
            volumes.iter().all(|v| (v - 1.0).abs() < 1e-9),
            "{volumes:?}"
        );
    }

    #[test]
    fn a_position_far_outside_the_box_is_refused_by_name() {
        let mut state = honeycomb_state();
        state.tissue.apical[17].x = 1e300;
        let (problem, said) = refusal(&state, "far");
        assert!(
            matches!(
                problem,
                Implausible::OutsideBox {
                    vertex: 17,
                    layer: "apical",
                    axis: 'x',
                    ..
                }
            ),
            "{problem:?}"
        );
        let lx = num(&state.tissue.bbox.lx);
        assert!(
            said.contains(&format!(
                "vertex 17 apical position (1e300, {}, {}) lies 1e300 outside the box [0, {lx}) along x",
                num(&state.tissue.apical[17].y),
                num(&state.tissue.apical[17].z)
            )),
            "{said}"
        );
    }

    /// A whole vertex (both layers) moved by whole box lengths is the same
    /// point of the torus: loaded within the margin, refused beyond it.
    #[test]
    fn the_margin_is_four_box_lengths_either_side() {
        let base = honeycomb_state();
        let (lx, ly) = (base.tissue.bbox.lx, base.tissue.bbox.ly);
        let v = (0..base.tissue.n_vertices())
            .find(|&v| base.tissue.apical[v].x > 0.0 && base.tissue.apical[v].y > 0.0)
            .unwrap();
        let moved = |d: V3| {
            let mut s = base.clone();
            s.tissue.apical[v] += d;
            s.tissue.basal[v] += d;
            s
        };
        for d in [V3::new(4.0 * lx, 0.0, 0.0), V3::new(0.0, -4.0 * ly, 0.0)] {
            let s = moved(d);
            assert_eq!(round_trip(&s, "within").unwrap(), s, "{d:?}");
        }
        for (d, axis) in [
            (V3::new(5.0 * lx, 0.0, 0.0), 'x'),
            (V3::new(0.0, -5.0 * ly, 0.0), 'y'),
        ] {
            let (problem, said) = refusal(&moved(d), "beyond");
            assert!(
                matches!(problem, Implausible::OutsideBox { vertex, axis: a, by, .. }
                    if vertex == v && a == axis && by > BOX_MARGIN * lx.min(ly)),
                "{problem:?}"
            );
            assert!(said.contains(&format!("along {axis}")), "{said}");
        }
    }

    /// JSON has no NaN (serde writes `null`, which does not parse as a
    /// position); a state built in memory is checked all the same.
    #[test]
    fn a_nan_position_is_refused() {
        let mut state = honeycomb_state();
        state.tissue.basal[2].z = f64::NAN;
        let problem = state.check_positions().unwrap_err();
        assert!(
            matches!(
                problem,
                Implausible::NotFinite {
                    vertex: 2,
                    layer: "basal",
                    ..
                }
            ),
            "{problem:?}"
        );
        assert!(
            problem
                .to_string()
                .ends_with(", NaN): expected finite coordinates"),
            "{problem}"
        );
        assert!(matches!(
            round_trip(&state, "nan"),
            Err(StateError::Parse { .. })
        ));
        state.tissue.basal[2].z = 0.0;
        state.tissue.apical[5].y = f64::INFINITY;
        assert!(matches!(
            state.check_positions(),
            Err(Implausible::NotFinite {
                vertex: 5,
                layer: "apical",
                ..
            })
        ));
    }

    #[test]
    fn zero_and_negative_volumes_are_refused() {
        // Flattened: every apical vertex at its basal one's height.
        let mut state = honeycomb_state();
        for (a, b) in state.tissue.apical.iter_mut().zip(&state.tissue.basal) {
            a.z = b.z;
        }
        let (problem, said) = refusal(&state, "flat");
        assert!(
            matches!(problem, Implausible::Volume { cell: 0, volume } if volume.abs() < 1e-9),
            "{problem:?}"
        );
        assert!(said.contains("expected a finite positive volume"), "{said}");
        // Turned inside out: the layers' heights swapped.
        let mut state = honeycomb_state();
        let t = &mut state.tissue;
        for (a, b) in t.apical.iter_mut().zip(t.basal.iter_mut()) {
            std::mem::swap(&mut a.z, &mut b.z);
        }
        let (problem, said) = refusal(&state, "inside-out");
        let Implausible::Volume { cell: 0, volume } = problem else {
            panic!("{problem:?}")
        };
        assert!((volume + 1.0).abs() < 0.2, "{volume}");
        assert!(
            said.contains(&format!("cell 0 volume {}: expected", num(&volume))),
            "{said}"
        );
    }

    /// A cell's face shrunk to one of its corners on either layer: that face
    /// has no area, the cell still a volume (a pyramid), its neighbours both.
    #[test]
    fn a_face_of_zero_area_is_refused() {
        let params = SimParams {
            initial_noise: 0.0,
            ..SimParams::new(2.0, 0.0)
        };
        let sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params, 1).unwrap();
        let base = SimState::of(&sim);
        let t = &base.tissue;
        // A cell away from the box's edges whose coordinates lie within a
        // factor 2 of each other: its ring's differences are then exact, and
        // so is the face's collapse.
        let near = |xs: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = xs.fold((f64::MAX, f64::MIN), |(l, h), x| (l.min(x), h.max(x)));
            lo > 0.0 && hi <= 2.0 * lo
        };
        let cell = (0..t.n_cells())
            .find(|&c| {
                let ring = || t.cells[c].iter().map(|&v| t.apical[v as usize]);
                near(&mut ring().map(|p| p.x)) && near(&mut ring().map(|p| p.y))
            })
            .expect("an inner cell");
        for layer in Layer::BOTH {
            let mut state = base.clone();
            let t = &mut state.tissue;
            let ring = t.cells[cell].clone();
            let o = ring[0] as usize;
            let corner = t.layer(layer)[o];
            for &v in &ring {
                match layer {
                    Layer::Apical => t.apical[v as usize] = corner,
                    Layer::Basal => t.basal[v as usize] = corner,
                }
            }
            let (problem, said) = refusal(&state, layer.name());
            assert_eq!(
                problem,
                Implausible::Area {
                    cell,
                    layer: layer.name(),
                    area: 0.0
                }
            );
            assert!(
                said.contains(&format!(
                    "cell {cell} {} area 0: expected a finite positive area",
                    layer.name()
                )),
                "{said}"
            );
        }
    }

    #[test]
    fn a_box_of_no_size_is_refused() {
        for (name, lx, ly) in [
            ("box", 0.0, 1.0),
            ("box", -2.0, 1.0),
            ("box0", 1.0, f64::INFINITY),
        ] {
            let mut state = honeycomb_state();
            let b = match name {
                "box" => &mut state.tissue.bbox,
                _ => &mut state.box0,
            };
            b.lx *= lx;
            b.ly *= ly;
            let (lx, ly) = (b.lx, b.ly);
            assert_eq!(
                state.check_positions(),
                Err(Implausible::Box { name, lx, ly })
            );
        }
        let mut state = honeycomb_state();
        state.tissue.bbox.lx = 0.0;
        let (_, said) = refusal(&state, "no-box");
        assert!(
            said.contains("box 0 × ") && said.contains("expected finite positive lengths"),
            "{said}"
        );
    }
}
