//! Matrix products of the CPU kernels on host slices: the `gemm` crate's kernels (the ones
//! burn-flex's matmul uses) behind strided views whose bounds are checked, so the kernels'
//! raw pointers stay in one place.

/// A read-only `rows × cols` matrix in a slice: element (i, j) is
/// `data[i * row_stride + j * col_stride]` (a row-major matrix, its transpose, or a band of
/// its columns).
#[derive(Clone, Copy)]
pub(super) struct View<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> View<'a> {
    /// The row-major `rows × cols` matrix at the start of `data`.
    pub(super) fn rows(data: &'a [f32], rows: usize, cols: usize) -> View<'a> {
        View {
            data,
            rows,
            cols,
            row_stride: cols,
            col_stride: 1,
        }
    }

    /// Columns `start..start + count` of this matrix.
    pub(super) fn columns(self, start: usize, count: usize) -> View<'a> {
        View {
            data: &self.data[(start * self.col_stride).min(self.data.len())..],
            cols: count,
            ..self
        }
    }

    /// The transposed matrix (no copy).
    pub(super) fn transposed(self) -> View<'a> {
        View {
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
            ..self
        }
    }

    /// Whether every element lies inside `data`.
    fn fits(&self) -> bool {
        self.rows == 0
            || self.cols == 0
            || (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride
                < self.data.len()
    }
}

/// `dst ← lhs · rhs`, or `dst ← dst + lhs · rhs` when `accumulate`; `dst` is row-major with
/// `dst_stride` floats between rows and `rhs.cols` columns. Panics when the shapes disagree
/// or a matrix does not fit its slice (a bug in the caller, never an input error).
pub(super) fn matmul(dst: &mut [f32], dst_stride: usize, lhs: View, rhs: View, accumulate: bool) {
    let (m, k, n) = (lhs.rows, lhs.cols, rhs.cols);
    assert_eq!(rhs.rows, k, "matmul: inner dimensions differ");
    assert!(lhs.fits() && rhs.fits(), "matmul: operand out of its slice");
    assert!(
        m == 0 || n == 0 || (m - 1) * dst_stride + n <= dst.len(),
        "matmul: destination too small"
    );
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: the asserts above keep every element the kernel reads or writes inside its
    // slice: lhs (i, p) at i·row_stride + p·col_stride, rhs likewise, dst (i, j) at
    // i·dst_stride + j; `dst` is borrowed mutably, so it aliases neither operand.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            dst_stride as isize,
            accumulate,
            lhs.data.as_ptr(),
            lhs.col_stride as isize,
            lhs.row_stride as isize,
            rhs.data.as_ptr(),
            rhs.col_stride as isize,
            rhs.row_stride as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plain triple loop against the kernel, with a transposed operand, a band of
    /// columns written into a wider destination, and accumulation.
    #[test]
    fn matches_the_definition() {
        let a: Vec<f32> = (0..12).map(|i| i as f32 * 0.5 - 2.0).collect(); // 3 × 4
        let b: Vec<f32> = (0..10).map(|i| (i as f32).sin()).collect(); // 5 × 2 (bᵀ is 2 × 5)
        let lhs = View::rows(&a, 3, 4).columns(1, 2); // 3 × 2
        let rhs = View::rows(&b, 5, 2).transposed(); // 2 × 5
        let mut dst = [1.0f32; 3 * 7];
        matmul(&mut dst[2..], 7, lhs, rhs, true);
        for i in 0..3 {
            for j in 0..7 {
                let want = if (2..7).contains(&j) {
                    1.0 + (0..2)
                        .map(|p| a[i * 4 + 1 + p] * b[(j - 2) * 2 + p])
                        .sum::<f32>()
                } else {
                    1.0
                };
                assert!((dst[i * 7 + j] - want).abs() < 1e-5, "({i}, {j})");
            }
        }
    }
}
