//! The periodic simulation box and the strain protocols that shrink it.

use serde::{Deserialize, Serialize};

use crate::V3;

/// A periodic box `lx × ly` in the plane; z is free.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeriodicBox {
    pub lx: f64,
    pub ly: f64,
}

impl PeriodicBox {
    pub fn new(lx: f64, ly: f64) -> Self {
        Self { lx, ly }
    }

    /// The shortest periodic image of a separation vector (x and y only).
    ///
    /// Stored positions lie in the box, so separations lie within one box length;
    /// a compare-and-shift is exact there and avoids a call to `round` (this sits in
    /// the innermost loop of every geometric quantity).
    #[inline(always)]
    pub fn min_image(&self, d: V3) -> V3 {
        V3::new(image1(d.x, self.lx), image1(d.y, self.ly), d.z)
    }

    /// The image of a point inside `[0, lx) × [0, ly)`.
    #[inline(always)]
    pub fn wrap(&self, p: V3) -> V3 {
        V3::new(wrap1(p.x, self.lx), wrap1(p.y, self.ly), p.z)
    }

    pub fn area(&self) -> f64 {
        self.lx * self.ly
    }
}

#[inline(always)]
fn image1(d: f64, l: f64) -> f64 {
    let h = 0.5 * l;
    if d > h {
        if d - l > h {
            d - l * (d / l).round()
        } else {
            d - l
        }
    } else if d < -h {
        if d + l < -h {
            d - l * (d / l).round()
        } else {
            d + l
        }
    } else {
        d
    }
}

#[inline(always)]
fn wrap1(x: f64, l: f64) -> f64 {
    // Positions move by far less than a box length per step: one shift is the
    // common case, and avoids `fmod`.
    let w = if x < 0.0 {
        x + l
    } else if x >= l {
        x - l
    } else {
        return x;
    };
    if (0.0..l).contains(&w) {
        w
    } else {
        let w = x.rem_euclid(l);
        // rem_euclid can return l itself for tiny negative x.
        if w >= l { 0.0 } else { w }
    }
}

/// One stage of compression: over `duration`, the box lengths fall linearly by
/// `eps_x · L_x⁰` and `eps_y · L_y⁰` (strains are relative to the initial box).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrainStage {
    pub eps_x: f64,
    pub eps_y: f64,
    pub duration: f64,
}

/// The strain protocol: `L_μ(t) = L_μ⁰ (1 − ε_μ t / T)` per stage, then held.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Strain {
    None,
    UniaxialX { eps: f64, duration: f64 },
    UniaxialY { eps: f64, duration: f64 },
    Isotropic { eps: f64, duration: f64 },
    Sequential { stages: Vec<StrainStage> },
}

impl Strain {
    /// The paper's uniaxial compression: ε_x = 27.75 % over T = 1000.
    pub const PAPER_UNIAXIAL: Strain = Strain::UniaxialX {
        eps: 0.2775,
        duration: 1000.0,
    };

    /// The mode's name, as plans write it.
    pub fn mode_name(&self) -> &'static str {
        match self {
            Strain::None => "none",
            Strain::UniaxialX { .. } => "uniaxial-x",
            Strain::UniaxialY { .. } => "uniaxial-y",
            Strain::Isotropic { .. } => "isotropic",
            Strain::Sequential { .. } => "sequential",
        }
    }

    /// The protocol as a list of stages, run one after the other from t = 0.
    pub fn stages(&self) -> Vec<StrainStage> {
        match *self {
            Strain::None => Vec::new(),
            Strain::UniaxialX { eps, duration } => vec![StrainStage {
                eps_x: eps,
                eps_y: 0.0,
                duration,
            }],
            Strain::UniaxialY { eps, duration } => vec![StrainStage {
                eps_x: 0.0,
                eps_y: eps,
                duration,
            }],
            Strain::Isotropic { eps, duration } => vec![StrainStage {
                eps_x: eps,
                eps_y: eps,
                duration,
            }],
            Strain::Sequential { ref stages } => stages.clone(),
        }
    }

    /// Total strain reached along x and y at time `t` (t ≤ 0: none).
    pub fn strain_at(&self, t: f64) -> (f64, f64) {
        let mut start = 0.0;
        let (mut ex, mut ey) = (0.0, 0.0);
        for s in self.stages() {
            let f = if s.duration > 0.0 {
                ((t - start) / s.duration).clamp(0.0, 1.0)
            } else if t >= start {
                1.0
            } else {
                0.0
            };
            ex += s.eps_x * f;
            ey += s.eps_y * f;
            start += s.duration;
        }
        (ex, ey)
    }

    /// Rate of change of the total strain (dε_x/dt, dε_y/dt) at time `t`; at a
    /// stage boundary, the rate of the stage that starts there.
    pub fn rate_at(&self, t: f64) -> (f64, f64) {
        let mut start = 0.0;
        for s in self.stages() {
            if s.duration > 0.0 && t >= start && t < start + s.duration {
                return (s.eps_x / s.duration, s.eps_y / s.duration);
            }
            start += s.duration;
        }
        (0.0, 0.0)
    }

    /// The box's logarithmic rate of change (L̇_x/L_x, L̇_y/L_y) at time `t`: the
    /// affine velocity field (a_x x, a_y y) that carries the tissue with the box.
    pub fn affine_rate_at(&self, t: f64) -> (f64, f64) {
        let (ex, ey) = self.strain_at(t);
        let (rx, ry) = self.rate_at(t);
        (-rx / (1.0 - ex), -ry / (1.0 - ey))
    }

    /// The box at time `t` for an initial box `box0`.
    pub fn box_at(&self, box0: PeriodicBox, t: f64) -> PeriodicBox {
        let (ex, ey) = self.strain_at(t);
        PeriodicBox::new(box0.lx * (1.0 - ex), box0.ly * (1.0 - ey))
    }

    /// Whether the box may change at all: no strain means no box update.
    pub fn is_static(&self) -> bool {
        self.stages()
            .iter()
            .all(|s| s.eps_x == 0.0 && s.eps_y == 0.0)
    }

    /// Time at which the last stage ends (0 for no strain).
    pub fn end_time(&self) -> f64 {
        self.stages().iter().map(|s| s.duration).sum()
    }

    /// Checks that strains are in [0, 1) in total and durations positive.
    pub fn validate(&self) -> Result<(), String> {
        let stages = self.stages();
        for (i, s) in stages.iter().enumerate() {
            if !(s.duration > 0.0 && s.duration.is_finite()) {
                return Err(format!(
                    "stage {i}: duration must be positive, got {}",
                    s.duration
                ));
            }
            if !(s.eps_x.is_finite() && s.eps_y.is_finite()) {
                return Err(format!("stage {i}: strain must be finite"));
            }
        }
        let (ex, ey) = self.strain_at(f64::INFINITY);
        if !(ex < 1.0 && ey < 1.0) {
            return Err(format!(
                "total strain must stay below 100 %, got eps_x = {ex}, eps_y = {ey}"
            ));
        }
        if ex <= -1.0 || ey <= -1.0 {
            return Err("total strain must be above −100 %".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_image_and_wrap() {
        let b = PeriodicBox::new(2.0, 3.0);
        let d = b.min_image(V3::new(1.9, -2.9, 5.0));
        assert!((d - V3::new(-0.1, 0.1, 5.0)).norm() < 1e-12);
        // Far-away separations still map to the nearest image.
        let far = b.min_image(V3::new(7.9, -10.4, 0.0));
        assert!((far - V3::new(-0.1, -1.4, 0.0)).norm() < 1e-12);
        assert_eq!(
            b.min_image(V3::new(0.3, -1.2, 0.0)),
            V3::new(0.3, -1.2, 0.0)
        );
        let p = b.wrap(V3::new(-0.5, 7.0, 1.0));
        assert!((p - V3::new(1.5, 1.0, 1.0)).norm() < 1e-12);
        assert_eq!(b.wrap(V3::new(-1e-18, 0.0, 0.0)).x, 0.0);
    }

    #[test]
    fn herringbone_protocol_box() {
        let s = Strain::Sequential {
            stages: vec![
                StrainStage {
                    eps_x: 0.2775,
                    eps_y: 0.0,
                    duration: 1000.0,
                },
                StrainStage {
                    eps_x: 0.0,
                    eps_y: 0.22,
                    duration: 2200.0,
                },
            ],
        };
        let b0 = PeriodicBox::new(10.0, 8.0);
        assert_eq!(s.box_at(b0, 0.0), b0);
        let mid = s.box_at(b0, 500.0);
        assert!((mid.lx - 10.0 * (1.0 - 0.13875)).abs() < 1e-12 && mid.ly == 8.0);
        let b1 = s.box_at(b0, 1000.0 + 1100.0);
        assert!((b1.lx - 7.225).abs() < 1e-12);
        assert!((b1.ly - 8.0 * (1.0 - 0.11)).abs() < 1e-12);
        let end = s.box_at(b0, 1e9);
        assert!((end.ly - 8.0 * 0.78).abs() < 1e-12);
        assert!(s.validate().is_ok());
        assert!(!s.is_static());
        assert!(Strain::None.is_static());
    }

    #[test]
    fn uniaxial_and_isotropic_follow_the_paper() {
        let b0 = PeriodicBox::new(4.0, 2.0);
        let u = Strain::UniaxialX {
            eps: 0.2775,
            duration: 1000.0,
        };
        let i = Strain::Isotropic {
            eps: 0.15,
            duration: 1000.0,
        };
        let bu = u.box_at(b0, 1000.0);
        let bi = i.box_at(b0, 1000.0);
        // The paper picks the two strains so the projected areas agree.
        assert!((bu.area() / bi.area() - 1.0).abs() < 1e-3);
        assert!((u.box_at(b0, 250.0).lx - 4.0 * (1.0 - 0.2775 / 4.0)).abs() < 1e-12);
    }

    #[test]
    fn impossible_strains_are_refused() {
        assert!(
            Strain::UniaxialX {
                eps: 1.0,
                duration: 10.0
            }
            .validate()
            .is_err()
        );
        assert!(
            Strain::Isotropic {
                eps: 0.1,
                duration: 0.0
            }
            .validate()
            .is_err()
        );
        let seq = Strain::Sequential {
            stages: vec![
                StrainStage {
                    eps_x: 0.6,
                    eps_y: 0.0,
                    duration: 1.0,
                },
                StrainStage {
                    eps_x: 0.5,
                    eps_y: 0.0,
                    duration: 1.0,
                },
            ],
        };
        assert!(seq.validate().is_err());
    }
}
