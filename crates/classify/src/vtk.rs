//! Export of a 3D tissue for ParaView: VTK XML PolyData (`.vtp`), and a
//! `.pvd` collection over a run's saved states so that ParaView plays it.
//!
//! Every cell is written as its own closed polyhedron, with its own copies
//! of its vertices, unwrapped about the cell and placed at its image inside
//! the box, so faces never stretch across the periodic boundary. Each face —
//! apical, basal and one lateral quad per side, planar or not — is written
//! as the triangles the model computes it from: about its vertex centroid,
//! which is written as one more point (`epimorph_core::geometry`). The
//! volumes and areas a ParaView filter reports are then the model's, not
//! those of ParaView's own triangulation of a non-planar polygon.
//!
//! Cell data on every triangle, units in the names (lengths in units of the
//! cell volume's cube root, `l`): the cell index, the face kind (0 apical,
//! 1 basal, 2 lateral), the face within its cell (0 apical, 1 basal, 2 + k
//! the lateral side k), the cell's number of neighbours, its apical height
//! (mean removed), its thickness modulation ρ = (h − h0)/h0 (what the
//! paper's Fig. 1 views are coloured by), its volume and the face's area.
//!
//! Data are binary by default: appended, zlib-compressed and base64-encoded
//! (VTK's own default); ASCII on request, for reading by eye.

use std::fmt::Write as _;
use std::io::Write as _;

use epimorph_core::geometry::{CellPoints, cell_geometry, cell_volumes, centroid, polygon_area};
use epimorph_core::{Tissue, V3};

use crate::field::Scene;

/// How the data arrays are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Encoding {
    /// Appended, zlib-compressed, base64: small, and what VTK writes.
    #[default]
    Binary,
    /// Inline decimal text.
    Ascii,
}

/// Names of the cell data arrays, in the order they are written.
pub const CELL_ARRAYS: [&str; 8] = [
    "cell",
    "face_kind",
    "face",
    "neighbours",
    "height [l]",
    "thickness_modulation [1]",
    "volume [l^3]",
    "face_area [l^2]",
];

/// One data array's values.
enum Values {
    F64(Vec<f64>),
    I64(Vec<i64>),
    I32(Vec<i32>),
    U8(Vec<u8>),
}

impl Values {
    fn type_name(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::I32(_) => "Int32",
            Values::U8(_) => "UInt8",
        }
    }

    fn bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.clone(),
        }
    }

    fn text(&self, per_line: usize) -> String {
        let cells: Vec<String> = match self {
            Values::F64(v) => v.iter().map(f64::to_string).collect(),
            Values::I64(v) => v.iter().map(i64::to_string).collect(),
            Values::I32(v) => v.iter().map(i32::to_string).collect(),
            Values::U8(v) => v.iter().map(u8::to_string).collect(),
        };
        cells
            .chunks(per_line.max(1))
            .map(|c| c.join(" "))
            .collect::<Vec<_>>()
            .join("\n")
    }
}

/// The uncompressed size of a zlib block, as VTK writes them.
const BLOCK: usize = 1 << 15;

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// An array's appended block: VTK's compression header (block count, block
/// size, last block's size, each block's compressed size; UInt64) and the
/// zlib blocks, each part base64-encoded on its own, as VTK reads them.
fn appended_block(bytes: &[u8]) -> String {
    let blocks: Vec<Vec<u8>> = bytes
        .chunks(BLOCK)
        .map(|chunk| {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            z.write_all(chunk).expect("writing to memory");
            z.finish().expect("writing to memory")
        })
        .collect();
    let last = bytes.len() % BLOCK;
    let mut header: Vec<u64> = vec![blocks.len() as u64, BLOCK as u64, last as u64];
    header.extend(blocks.iter().map(|b| b.len() as u64));
    let header: Vec<u8> = header.iter().flat_map(|x| x.to_le_bytes()).collect();
    base64(&header) + &base64(&blocks.concat())
}

/// A `.vtp` document under construction: arrays inline (ASCII) or as
/// references into the appended section (binary).
struct Document {
    encoding: Encoding,
    body: String,
    appended: String,
}

impl Document {
    fn array(&mut self, name: &str, components: usize, values: &Values, per_line: usize) {
        let comps = if components > 1 {
            format!(" NumberOfComponents=\"{components}\"")
        } else {
            String::new()
        };
        let ty = values.type_name();
        match self.encoding {
            Encoding::Ascii => {
                writeln!(
                    self.body,
                    "<DataArray type=\"{ty}\" Name=\"{name}\"{comps} format=\"ascii\">\n{}\n</DataArray>",
                    values.text(per_line)
                )
                .unwrap();
            }
            Encoding::Binary => {
                writeln!(
                    self.body,
                    "<DataArray type=\"{ty}\" Name=\"{name}\"{comps} format=\"appended\" offset=\"{}\"/>",
                    self.appended.len()
                )
                .unwrap();
                self.appended.push_str(&appended_block(&values.bytes()));
            }
        }
    }
}

/// The triangles of one tissue, as the model computes its faces.
struct Mesh {
    points: Vec<V3>,
    triangles: Vec<[usize; 3]>,
    /// Per triangle: its cell, face kind, face within the cell, face area.
    cell: Vec<usize>,
    kind: Vec<u8>,
    face: Vec<i32>,
    area: Vec<f64>,
}

impl Mesh {
    /// Adds the face of `ring` (indices into `points`, ordered with the
    /// outward normal) as triangles about its centroid.
    fn face(&mut self, ring: &[usize], cell: usize, kind: u8, face: i32) {
        let p: Vec<V3> = ring.iter().map(|&k| self.points[k]).collect();
        let c = self.points.len();
        self.points.push(centroid(&p));
        let area = polygon_area(&p);
        for k in 0..ring.len() {
            self.triangles
                .push([c, ring[k], ring[(k + 1) % ring.len()]]);
            self.cell.push(cell);
            self.kind.push(kind);
            self.face.push(face);
            self.area.push(area);
        }
    }

    fn of(t: &Tissue) -> Self {
        let geometry = cell_geometry(t);
        let mut m = Mesh {
            points: Vec::new(),
            triangles: Vec::new(),
            cell: Vec::new(),
            kind: Vec::new(),
            face: Vec::new(),
            area: Vec::new(),
        };
        let mut pts = CellPoints::new();
        for (c, g) in geometry.iter().enumerate() {
            pts.load(t, c);
            let n = pts.apical.len();
            // Shift the unwrapped cell so its apical centroid is the wrapped one.
            let shift = g.apical_centroid - centroid(&pts.apical);
            let base = m.points.len();
            m.points.extend(pts.apical.iter().map(|p| p + shift));
            m.points.extend(pts.basal.iter().map(|p| p + shift));
            let a = |k: usize| base + k % n;
            let b = |k: usize| base + n + k % n;
            m.face(&(0..n).map(a).collect::<Vec<_>>(), c, 0, 0);
            // Basal ring reversed: faces point out of the cell.
            m.face(&(0..n).rev().map(b).collect::<Vec<_>>(), c, 1, 1);
            for k in 0..n {
                // The quad as the model's volume takes it: a_k, b_k, b_k+1, a_k+1.
                m.face(&[a(k), b(k), b(k + 1), a(k + 1)], c, 2, 2 + k as i32);
            }
        }
        m
    }
}

/// The `.vtp` document of a tissue at tissue tension α+β.
pub fn vtp(t: &Tissue, alpha_plus_beta: f64, encoding: Encoding) -> String {
    let mesh = Mesh::of(t);
    let cells = Scene::of(t, alpha_plus_beta).cells;
    let volumes = cell_volumes(t);
    let mut d = Document {
        encoding,
        body: String::new(),
        appended: String::new(),
    };
    let points = Values::F64(mesh.points.iter().flat_map(|p| [p.x, p.y, p.z]).collect());
    let connectivity = Values::I64(mesh.triangles.iter().flatten().map(|&k| k as i64).collect());
    let offsets = Values::I64((1..=mesh.triangles.len()).map(|k| 3 * k as i64).collect());
    d.body.push_str("<Points>\n");
    d.array("points", 3, &points, 3);
    d.body.push_str("</Points>\n<Polys>\n");
    d.array("connectivity", 1, &connectivity, 3);
    d.array("offsets", 1, &offsets, 1);
    d.body
        .push_str("</Polys>\n<CellData Scalars=\"neighbours\">\n");
    let per_cell =
        |f: &dyn Fn(usize) -> f64| Values::F64(mesh.cell.iter().map(|&c| f(c)).collect());
    let arrays = [
        Values::I64(mesh.cell.iter().map(|&c| c as i64).collect()),
        Values::U8(mesh.kind.clone()),
        Values::I32(mesh.face.clone()),
        Values::I32(
            mesh.cell
                .iter()
                .map(|&c| cells[c].neighbours as i32)
                .collect(),
        ),
        per_cell(&|c| cells[c].z),
        per_cell(&|c| cells[c].rho),
        per_cell(&|c| volumes[c]),
        Values::F64(mesh.area.clone()),
    ];
    for (name, values) in CELL_ARRAYS.iter().zip(&arrays) {
        d.array(name, 1, values, 1);
    }
    d.body.push_str("</CellData>\n");
    let mut out = String::from("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<!-- epimorph tissue: lengths in units of the cell volume's cube root (l); faces triangulated about their vertex centroids, as the model computes them -->\n",
    );
    let compressor = match encoding {
        Encoding::Binary => " header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\"",
        Encoding::Ascii => "",
    };
    writeln!(
        out,
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\"{compressor}>\n<PolyData>\n<Piece NumberOfPoints=\"{}\" NumberOfPolys=\"{}\">",
        mesh.points.len(),
        mesh.triangles.len()
    )
    .unwrap();
    out.push_str(&d.body);
    out.push_str("</Piece>\n</PolyData>\n");
    if encoding == Encoding::Binary {
        out.push_str("<AppendedData encoding=\"base64\">\n_");
        out.push_str(&d.appended);
        out.push_str("\n</AppendedData>\n");
    }
    out.push_str("</VTKFile>\n");
    out
}

/// A `.pvd` collection of `(time, file)` pairs, files relative to the
/// collection's folder.
pub fn pvd(frames: &[(f64, String)]) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n<Collection>\n",
    );
    for (t, file) in frames {
        writeln!(
            out,
            "<DataSet timestep=\"{t}\" part=\"0\" file=\"{}\"/>",
            xml_escape(file)
        )
        .unwrap();
    }
    out.push_str("</Collection>\n</VTKFile>\n");
    out
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use epimorph_core::{flat_height, honeycomb};
    use std::io::Read as _;

    /// The text of array `name` (ASCII documents).
    fn section(doc: &str, name: &str) -> Vec<String> {
        let start = doc.find(&format!("Name=\"{name}\"")).unwrap();
        let body = &doc[doc[start..].find('>').unwrap() + start + 1..];
        body[..body.find("</DataArray>").unwrap()]
            .split_whitespace()
            .map(String::from)
            .collect()
    }

    fn decode64(s: &str) -> Vec<u8> {
        let value = |c: u8| match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            _ => 63,
        };
        let mut out = Vec::new();
        for chunk in s.as_bytes().chunks(4) {
            let pad = chunk.iter().filter(|&&c| c == b'=').count();
            let n = chunk
                .iter()
                .map(|&c| if c == b'=' { 0 } else { u32::from(value(c)) })
                .fold(0u32, |n, v| (n << 6) | v);
            out.extend(&n.to_be_bytes()[1..4 - pad]);
        }
        out
    }

    /// The bytes of array `name` of a binary document, read back as a VTK
    /// reader does: header, then the zlib blocks.
    fn binary(doc: &str, name: &str) -> Vec<u8> {
        let tag = &doc[doc.find(&format!("Name=\"{name}\"")).unwrap()..];
        let offset: usize = tag[tag.find("offset=\"").unwrap() + 8..]
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let marker = "<AppendedData encoding=\"base64\">\n_";
        let data = &doc[doc.find(marker).unwrap() + marker.len()..];
        let data = &data[offset..];
        let words = |b: &[u8]| -> Vec<u64> {
            b.chunks(8)
                .map(|w| u64::from_le_bytes(w.try_into().unwrap()))
                .collect()
        };
        let first = words(&decode64(&data[..32]))[0] as usize;
        let header_len = (8 * (3 + first)).div_ceil(3) * 4;
        let header = words(&decode64(&data[..header_len]));
        let compressed: u64 = header[3..].iter().sum();
        let body_len = (compressed as usize).div_ceil(3) * 4;
        let blocks = decode64(&data[header_len..header_len + body_len]);
        let mut out = Vec::new();
        let mut at = 0;
        for &size in &header[3..] {
            let mut z = flate2::read::ZlibDecoder::new(&blocks[at..at + size as usize]);
            z.read_to_end(&mut out).unwrap();
            at += size as usize;
        }
        out
    }

    #[test]
    fn base64_is_the_standard_one() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        let bytes: Vec<u8> = (0..=255).collect();
        assert_eq!(decode64(&base64(&bytes)), bytes);
    }

    #[test]
    fn a_honeycomb_exports_closed_triangulated_prisms_with_cell_data() {
        let t = honeycomb(4, 4, 2.0).unwrap();
        let doc = vtp(&t, 2.0, Encoding::Ascii);
        // 16 hexagonal prisms: 12 ring points and 8 face centroids, 36
        // triangles each.
        assert!(
            doc.contains("<Piece NumberOfPoints=\"320\" NumberOfPolys=\"576\">"),
            "{}",
            &doc[..400]
        );
        let offsets = section(&doc, "offsets");
        assert_eq!(offsets.len(), 576);
        assert_eq!(offsets.last().unwrap(), "1728");
        assert!(section(&doc, "neighbours").iter().all(|n| n == "6"));
        let numbers = |name: &str| -> Vec<f64> {
            section(&doc, name)
                .iter()
                .map(|v| v.parse().unwrap())
                .collect()
        };
        // A flat honeycomb has ρ = 0, no height variation, and volume 1.
        assert!(
            numbers("thickness_modulation [1]")
                .iter()
                .all(|r| r.abs() < 1e-9)
        );
        assert!(numbers("height [l]").iter().all(|z| z.abs() < 1e-9));
        assert!(
            numbers("volume [l^3]")
                .iter()
                .all(|v| (v - 1.0).abs() < 1e-9)
        );
        // The two layers are h0 apart.
        let z: Vec<f64> = numbers("points").chunks(3).map(|p| p[2]).collect();
        let (lo, hi) = z
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!((hi - lo - flat_height(2.0)).abs() < 1e-9);
    }

    /// Each cell's volume from the triangles as written (divergence theorem).
    fn volumes_of(points: &[f64], connectivity: &[i64], cell: &[i64], cells: usize) -> Vec<f64> {
        let p = |k: i64| {
            V3::new(
                points[3 * k as usize],
                points[3 * k as usize + 1],
                points[3 * k as usize + 2],
            )
        };
        let mut v = vec![0.0; cells];
        for (tri, &c) in connectivity.chunks(3).zip(cell) {
            v[c as usize] += p(tri[0]).dot(&p(tri[1]).cross(&p(tri[2]))) / 6.0;
        }
        v
    }

    #[test]
    fn the_binary_file_reads_back_to_the_model_volumes_of_a_buckled_tissue() {
        // A crumpled tissue: every face non-planar.
        let mut t = honeycomb(6, 6, 2.0).unwrap();
        for (k, p) in t.apical.iter_mut().enumerate() {
            p.z += 0.3 * (k as f64 * 0.7).sin();
        }
        for (k, p) in t.basal.iter_mut().enumerate() {
            p.z += 0.2 * (k as f64 * 1.3).cos();
            p.x += 0.05 * (k as f64 * 0.4).sin();
        }
        let doc = vtp(&t, 2.0, Encoding::Binary);
        assert!(!doc.contains("format=\"ascii\""));
        let f64s = |name: &str| -> Vec<f64> {
            binary(&doc, name)
                .chunks(8)
                .map(|w| f64::from_le_bytes(w.try_into().unwrap()))
                .collect()
        };
        let i64s = |name: &str| -> Vec<i64> {
            binary(&doc, name)
                .chunks(8)
                .map(|w| i64::from_le_bytes(w.try_into().unwrap()))
                .collect()
        };
        let model = cell_volumes(&t);
        let read = volumes_of(
            &f64s("points"),
            &i64s("connectivity"),
            &i64s("cell"),
            model.len(),
        );
        let mut worst = 0.0f64;
        for (a, b) in read.iter().zip(&model) {
            worst = worst.max((a - b).abs());
        }
        assert!(worst < 1e-12, "worst volume difference {worst}");
        assert!(
            model.iter().any(|v| (v - 1.0).abs() > 1e-3),
            "the tissue is deformed"
        );
        assert_eq!(f64s("volume [l^3]").len(), i64s("cell").len());
        // The ASCII document has the same numbers.
        let ascii = vtp(&t, 2.0, Encoding::Ascii);
        let text: Vec<f64> = section(&ascii, "points")
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(text, f64s("points"));
        // Every array of the binary file decodes to its count of values.
        let polys = i64s("offsets").len();
        assert_eq!(binary(&doc, "face_kind").len(), polys);
        assert_eq!(binary(&doc, "face").len(), 4 * polys);
    }

    #[test]
    fn a_collection_lists_its_frames_in_order() {
        let doc = pvd(&[(0.0, "t0.vtp".into()), (12.5, "a&b.vtp".into())]);
        assert!(doc.contains("<DataSet timestep=\"12.5\" part=\"0\" file=\"a&amp;b.vtp\"/>"));
        assert!(doc.find("t0.vtp").unwrap() < doc.find("a&amp;b").unwrap());
    }
}
