//! The paper's own numbers that epimorph draws or compares with (Rozman,
//! Krajnc & Ziherl, EPJ E 2021), in one place, each with where the paper
//! gives it and whether it is the paper's number or one we derived from it.

/// σ* at α+β = 2, the paper's number: "the threshold is σ = σ* ≈ 0.165" (§2).
pub const SIGMA_STAR_AT_2: f64 = 0.165;

/// The paper's law σ*(α+β) ≈ A (α+β)^b for α+β between 1 and 3 (§2, Eq. 9):
/// its prefactor A …
pub const SIGMA_STAR_PREFACTOR: f64 = 0.123;
/// … and its exponent b.
pub const SIGMA_STAR_EXPONENT: f64 = 0.42;

/// The villi boundary of Fig. 5a in the (σ, β−α) plane, derived by us from
/// §3's text (the paper draws it, but gives no numbers): villi "appear at
/// β−α ≈ 1 just above the solid-fluid transition" (σ* ≈ 0.17), the boundary
/// "shifts rapidly … down to β−α ≈ 0.4", "reaching β−α ≈ 0.2 by σ = 0.3";
/// the σ of the middle points is our reading of "rapidly".
pub const VILLI_BOUNDARY: [(f64, f64); 4] = [(0.17, 1.0), (0.2, 0.4), (0.25, 0.3), (0.3, 0.2)];

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 9 at α+β = 2 gives the §2 value to the paper's precision.
    #[test]
    fn the_law_meets_the_stated_sigma_star() {
        let eq9 = SIGMA_STAR_PREFACTOR * 2f64.powf(SIGMA_STAR_EXPONENT);
        assert!((eq9 - SIGMA_STAR_AT_2).abs() < 0.002);
    }
}
