//! J Jᵀ as a sparse cell-by-cell matrix in sliced-ELL layout, and its product.

/// Rows per slice of [`CellMatrix`]'s layout: a divisor of [`crate::par::BLOCK`],
/// so that the blocks of a parallel product start at slices.
pub(super) const SLICE: usize = 8;
const _: () = assert!(crate::par::BLOCK.is_multiple_of(SLICE));

/// A sparse cell-by-cell matrix, stored in slices of [`SLICE`] rows
/// ("sliced ELL"): slice s holds its rows' entries column by column, entry j
/// of its row r at `offset[s] + j · SLICE + r`, rows shorter than the slice's
/// longest padded with zeros. A product then runs the slice's rows side by
/// side, with no branch at a row's end; each row is still summed in its own
/// order, and the padding adds zeros, so the sums are those of compressed rows.
#[derive(Clone, Debug, Default)]
pub(super) struct CellMatrix {
    pub(super) offset: Vec<usize>,
    /// Every column below the number of rows (checked in
    /// [`CellMatrix::from_rows`], and private, since the product reads x
    /// at them unchecked).
    cols: Vec<u32>,
    pub(super) vals: Vec<f64>,
    pub(super) diagonal: Vec<f64>,
}

impl CellMatrix {
    /// The matrix whose row c has the entries `vals[start[c]..start[c + 1]]` in
    /// the columns `cols[…]`.
    pub(super) fn from_rows(
        start: &[usize],
        cols: &[u32],
        vals: &[f64],
        diagonal: Vec<f64>,
    ) -> Self {
        let n = start.len() - 1;
        assert!(
            diagonal.len() == n && cols.iter().all(|&c| (c as usize) < n),
            "a square matrix of {n} rows, its columns below {n}"
        );
        let slices = n.div_ceil(SLICE);
        let rows = |s: usize| s * SLICE..((s + 1) * SLICE).min(n);
        let mut offset = Vec::with_capacity(slices + 1);
        offset.push(0);
        for s in 0..slices {
            let width = rows(s).map(|r| start[r + 1] - start[r]).max().unwrap_or(0);
            offset.push(offset[s] + width * SLICE);
        }
        let mut m = CellMatrix {
            cols: vec![0; offset[slices]],
            vals: vec![0.0; offset[slices]],
            offset,
            diagonal,
        };
        for s in 0..slices {
            for r in rows(s) {
                for (j, slot) in (start[r]..start[r + 1]).enumerate() {
                    let at = m.offset[s] + j * SLICE + (r - s * SLICE);
                    m.cols[at] = cols[slot];
                    m.vals[at] = vals[slot];
                }
            }
        }
        m
    }

    /// The column of every stored entry, in the sliced layout.
    #[cfg(test)]
    pub(super) fn cols(&self) -> &[u32] {
        &self.cols
    }

    /// out = A x.
    pub(super) fn apply(&self, x: &[f64], out: &mut [f64]) {
        let n = self.diagonal.len();
        assert!(x.len() == n, "x of {} entries for {n} rows", x.len());
        crate::par::for_each_block(out, |first, out| {
            for (i, rows) in out.chunks_mut(SLICE).enumerate() {
                let s = first / SLICE + i;
                let range = self.offset[s]..self.offset[s + 1];
                // −0.0, the start of a sum of floats: the bits of `Iterator::sum`.
                let mut sum = [-0.0f64; SLICE];
                for (cols, vals) in self.cols[range.clone()]
                    .chunks_exact(SLICE)
                    .zip(self.vals[range].chunks_exact(SLICE))
                {
                    for r in 0..SLICE {
                        // SAFETY: every column is below n = x.len() (see
                        // `cols`). Unchecked, the product takes a third
                        // fewer instructions.
                        sum[r] += vals[r] * unsafe { x.get_unchecked(cols[r] as usize) };
                    }
                }
                // Element by element: a copy of a length unknown to the compiler
                // would call `memmove` for every slice.
                for (out, sum) in rows.iter_mut().zip(sum) {
                    *out = sum;
                }
            }
        });
    }
}
