//! Export of a 3D tissue for ParaView: a VTK XML PolyData file (`.vtp`).
//!
//! Every cell is written as its own closed polyhedron — apical face, basal face
//! and one lateral quad per side — with its own copies of its vertices,
//! unwrapped about the cell and placed at its image inside the box, so faces
//! never stretch across the periodic boundary. Cell data on every face: the
//! cell index, the face kind (0 apical, 1 basal, 2 lateral), the cell's number
//! of neighbours, its apical height (mean removed) and its thickness
//! modulation ρ = (h − h0)/h0 — what the paper's Fig. 1 views are coloured by.

use std::fmt::Write as _;

use epimorph_core::geometry::{CellPoints, cell_geometry};
use epimorph_core::{Tissue, V3};

use crate::field::Scene;

/// The `.vtp` document of a tissue at tissue tension α+β.
pub fn vtp(t: &Tissue, alpha_plus_beta: f64) -> String {
    let geometry = cell_geometry(t);
    // Heights about their mean and ρ, as the classifier sees them.
    let cells = Scene::of(t, alpha_plus_beta).cells;
    let mut points: Vec<V3> = Vec::new();
    let mut polys: Vec<Vec<usize>> = Vec::new();
    let mut face_cell = Vec::new();
    let mut face_kind = Vec::new();
    let mut pts = CellPoints::new();
    for (c, g) in geometry.iter().enumerate() {
        pts.load(t, c);
        let n = pts.apical.len();
        // Shift the unwrapped cell so its apical centroid is the wrapped one.
        let centre = pts.apical.iter().sum::<V3>() / n as f64;
        let shift = g.apical_centroid - centre;
        let base = points.len();
        points.extend(pts.apical.iter().map(|p| p + shift));
        points.extend(pts.basal.iter().map(|p| p + shift));
        let a = |k: usize| base + k % n;
        let b = |k: usize| base + n + k % n;
        polys.push((0..n).map(a).collect());
        // Basal ring reversed: faces point out of the cell.
        polys.push((0..n).rev().map(b).collect());
        face_kind.extend([0u8, 1]);
        for k in 0..n {
            polys.push(vec![a(k + 1), a(k), b(k), b(k + 1)]);
            face_kind.push(2);
        }
        face_cell.extend(std::iter::repeat_n(c, n + 2));
    }
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n<PolyData>\n");
    writeln!(
        out,
        "<Piece NumberOfPoints=\"{}\" NumberOfPolys=\"{}\">",
        points.len(),
        polys.len()
    )
    .unwrap();
    out.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for p in &points {
        writeln!(out, "{} {} {}", p.x, p.y, p.z).unwrap();
    }
    out.push_str("</DataArray>\n</Points>\n<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for poly in &polys {
        let line: Vec<String> = poly.iter().map(usize::to_string).collect();
        writeln!(out, "{}", line.join(" ")).unwrap();
    }
    out.push_str("</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    let mut offset = 0;
    for poly in &polys {
        offset += poly.len();
        writeln!(out, "{offset}").unwrap();
    }
    out.push_str("</DataArray>\n</Polys>\n<CellData Scalars=\"neighbours\">\n");
    let mut array = |name: &str, ty: &str, values: Vec<String>| {
        writeln!(
            out,
            "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
        )
        .unwrap();
        out.push_str(&values.join("\n"));
        out.push_str("\n</DataArray>\n");
    };
    array(
        "cell",
        "Int64",
        face_cell.iter().map(|c| c.to_string()).collect(),
    );
    array(
        "face_kind",
        "UInt8",
        face_kind.iter().map(|k| k.to_string()).collect(),
    );
    array(
        "neighbours",
        "Int32",
        face_cell
            .iter()
            .map(|&c| cells[c].neighbours.to_string())
            .collect(),
    );
    array(
        "height",
        "Float64",
        face_cell.iter().map(|&c| cells[c].z.to_string()).collect(),
    );
    array(
        "thickness_modulation",
        "Float64",
        face_cell
            .iter()
            .map(|&c| cells[c].rho.to_string())
            .collect(),
    );
    out.push_str("</CellData>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use epimorph_core::{flat_height, honeycomb};

    #[test]
    fn a_honeycomb_exports_closed_prisms_with_cell_data() {
        let t = honeycomb(4, 4, 2.0).unwrap();
        let doc = vtp(&t, 2.0);
        // 16 hexagonal prisms: 12 points and 8 faces each.
        assert!(
            doc.contains("<Piece NumberOfPoints=\"192\" NumberOfPolys=\"128\">"),
            "{}",
            &doc[..300]
        );
        let section = |name: &str| {
            let start = doc.find(&format!("Name=\"{name}\"")).unwrap();
            let body = &doc[doc[start..].find('>').unwrap() + start + 1..];
            body[..body.find("</DataArray>").unwrap()]
                .split_whitespace()
                .map(String::from)
                .collect::<Vec<_>>()
        };
        let offsets = section("offsets");
        assert_eq!(offsets.len(), 128);
        assert_eq!(offsets.last().unwrap(), &(16 * (6 + 6 + 6 * 4)).to_string());
        assert!(section("neighbours").iter().all(|n| n == "6"));
        // A flat honeycomb has ρ = 0 and no height variation.
        assert!(
            section("thickness_modulation")
                .iter()
                .all(|r| r.parse::<f64>().unwrap().abs() < 1e-9)
        );
        assert!(
            section("height")
                .iter()
                .all(|z| z.parse::<f64>().unwrap().abs() < 1e-9)
        );
        assert_eq!(section("connectivity").len(), 16 * (6 + 6 + 6 * 4));
        // The two layers are h0 apart.
        let start = doc
            .find("NumberOfComponents=\"3\" format=\"ascii\">")
            .unwrap();
        let body = &doc[start..];
        let body = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
        let z: Vec<f64> = body
            .lines()
            .filter(|l| !l.is_empty())
            .map(|l| l.split(' ').nth(2).unwrap().parse().unwrap())
            .collect();
        let (lo, hi) = z
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!((hi - lo - flat_height(2.0)).abs() < 1e-9);
        assert!(
            z.iter()
                .all(|&v| (v - lo).abs() < 1e-9 || (v - hi).abs() < 1e-9)
        );
    }
}
