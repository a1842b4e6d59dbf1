//! The sparsity pattern of J Jᵀ: where every product of two cells' volume
//! gradients at a shared vertex lands, rebuilt row by row only where T1s
//! change the rings.

use std::sync::Arc;

use super::matrix::Layout;
use crate::tissue::NONE;

/// Where every product ∇_v V_c · ∇_v V_d lands in J Jᵀ, for one set of cell rings:
/// assembling is then one pass over `pairs`, in the order the rows were built,
/// so values are bit-identical to a row-by-row assembly.
///
/// A pair names its entries by their places in their rings and its slot by its
/// place in its row, so a row whose cell and neighbours keep their rings keeps
/// its pairs when a T1 changes other rings (and shifts every entry after them).
#[derive(Clone, Debug, Default)]
pub(super) struct Pattern {
    /// The rings (`offsets` and `vertices` of the Jacobian) it was built for.
    pub(super) offsets: Vec<usize>,
    pub(super) vertices: Vec<u32>,
    pub(super) start: Vec<usize>,
    pub(super) cols: Vec<u32>,
    /// Index into `cols` of each row's diagonal entry.
    pub(super) diagonal: Vec<usize>,
    /// The first ring entry of the cell in each column (`offsets[cols[i]]`).
    pub(super) col_first: Vec<u32>,
    /// The pairs, row by row.
    pub(super) pairs: Vec<Pair>,
    /// Where each row's pairs start in `pairs` (one more entry than rows).
    pub(super) pair_start: Vec<usize>,
    /// Where J Jᵀ's entries sit in the sliced layout of its product.
    pub(super) layout: Arc<Layout>,
}

/// One product of row c's J Jᵀ: ring place `k` of cell c times ring place `k2`
/// of the cell in column `col` (counted from the row's start).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Pair {
    pub(super) k: u16,
    pub(super) col: u16,
    pub(super) k2: u16,
}

/// A ring place or a row's column count as a [`Pair`] field.
pub(super) fn small(i: usize) -> u16 {
    u16::try_from(i).expect("rings and rows of fewer than 65 536 entries")
}

impl Pattern {
    /// The pattern of the rings `offsets`, `vertices` (of `nv` vertices); the
    /// rows of `old` whose cell and neighbours have the same rings in it are
    /// copied, the others built.
    pub(super) fn build(
        offsets: &[usize],
        vertices: &[u32],
        nv: usize,
        old: Option<&Pattern>,
    ) -> Self {
        let n_cells = offsets.len() - 1;
        // Ring entries of every vertex (CSR by vertex, in entry order), and the
        // cell of each entry.
        let mut inc_start = vec![0u32; nv + 1];
        for &v in vertices {
            inc_start[v as usize + 1] += 1;
        }
        for v in 0..nv {
            inc_start[v + 1] += inc_start[v];
        }
        let mut fill = inc_start.clone();
        let mut inc = vec![0u32; vertices.len()];
        let mut cell_of = vec![0u32; vertices.len()];
        for c in 0..n_cells {
            cell_of[offsets[c]..offsets[c + 1]].fill(c as u32);
        }
        for (k, &v) in vertices.iter().enumerate() {
            let v = v as usize;
            inc[fill[v] as usize] = k as u32;
            fill[v] += 1;
        }
        let incident =
            |v: u32| &inc[inc_start[v as usize] as usize..inc_start[v as usize + 1] as usize];
        let ring = |c: usize| &vertices[offsets[c]..offsets[c + 1]];
        // The rows to build: all, or those of the cells whose ring changed and
        // of their neighbours before and after.
        let old = old.filter(|o| o.offsets.len() == offsets.len());
        let mut rebuild = vec![old.is_none(); n_cells];
        if let Some(o) = old {
            for c in 0..n_cells {
                if o.vertices[o.offsets[c]..o.offsets[c + 1]] == *ring(c) {
                    continue;
                }
                rebuild[c] = true;
                for &d in &o.cols[o.start[c]..o.start[c + 1]] {
                    rebuild[d as usize] = true;
                }
                for &v in ring(c) {
                    for &k2 in incident(v) {
                        rebuild[cell_of[k2 as usize] as usize] = true;
                    }
                }
            }
        }
        let n_pairs: usize = vertices.iter().map(|&v| incident(v).len()).sum();
        let mut p = Pattern {
            offsets: offsets.to_vec(),
            vertices: vertices.to_vec(),
            start: Vec::with_capacity(n_cells + 1),
            cols: Vec::with_capacity(8 * n_cells),
            diagonal: Vec::with_capacity(n_cells),
            col_first: Vec::new(),
            pairs: Vec::with_capacity(n_pairs),
            pair_start: Vec::with_capacity(n_cells + 1),
            layout: Arc::default(),
        };
        p.start.push(0);
        p.pair_start.push(0);
        // Each column's place in the row being built (NONE for the others): the
        // columns in the order the row first meets them.
        let mut slot_of = vec![NONE; n_cells];
        for c in 0..n_cells {
            let row = p.cols.len();
            match old.filter(|_| !rebuild[c]) {
                Some(o) => {
                    p.cols
                        .extend_from_slice(&o.cols[o.start[c]..o.start[c + 1]]);
                    p.pairs
                        .extend_from_slice(&o.pairs[o.pair_start[c]..o.pair_start[c + 1]]);
                    p.diagonal.push(match o.diagonal[c] {
                        usize::MAX => usize::MAX,
                        i => i - o.start[c] + row,
                    });
                }
                None => {
                    for (k, &v) in ring(c).iter().enumerate() {
                        for &k2 in incident(v) {
                            let d = cell_of[k2 as usize] as usize;
                            if slot_of[d] == NONE {
                                slot_of[d] = (p.cols.len() - row) as u32;
                                p.cols.push(d as u32);
                            }
                            p.pairs.push(Pair {
                                k: small(k),
                                col: small(slot_of[d] as usize),
                                k2: small(k2 as usize - offsets[d]),
                            });
                        }
                    }
                    p.diagonal.push(match slot_of[c] {
                        NONE => usize::MAX,
                        i => row + i as usize,
                    });
                    for &d in &p.cols[row..] {
                        slot_of[d as usize] = NONE;
                    }
                }
            }
            p.start.push(p.cols.len());
            p.pair_start.push(p.pairs.len());
        }
        p.col_first = p
            .cols
            .iter()
            .map(|&d| u32::try_from(offsets[d as usize]).expect("fewer than 2³² ring entries"))
            .collect();
        p.layout = Arc::new(Layout::new(&p.start, &p.cols));
        p
    }

    pub(super) fn is_for(&self, offsets: &[usize], vertices: &[u32]) -> bool {
        self.offsets == offsets && self.vertices == vertices
    }
}
