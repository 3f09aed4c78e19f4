//! Matrix products of the CPU kernels on host slices, behind strided views whose bounds are
//! checked: natively the `gemm` crate's kernels (the ones burn-flex's matmul uses, AVX-512
//! or AVX2 with FMA), in wasm a simd128 kernel of our own ([`tiles`]) that keeps its
//! tile in registers.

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
    #[cfg(target_arch = "wasm32")]
    tiles::matmul(dst, dst_stride, lhs, rhs, accumulate);
    // SAFETY: the asserts above keep every element the kernel reads or writes inside its
    // slice: lhs (i, p) at i·row_stride + p·col_stride, rhs likewise, dst (i, j) at
    // i·dst_stride + j; `dst` is borrowed mutably, so it aliases neither operand.
    #[cfg(not(target_arch = "wasm32"))]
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

/// The matrix product of the wasm build, in tiles of [`tiles::ROWS`] rows by
/// [`tiles::COLUMNS`] columns held in eight four-lane registers (`gemm`'s simd128 kernel
/// holds a 12 × 4 tile in twelve, which with its operands are all sixteen vector registers
/// that V8 gives wasm on x86-64). On the 100K-triangle grid cube in node the decoder's
/// products took 1.44 s in it against 1.85 s in `gemm` (its kernels and packing). Each
/// element is summed in the definition's order: from zero, one product after another (a
/// product, then a sum: simd128 has no fused multiply-add), then added to `dst` when
/// accumulating.
#[cfg(any(target_arch = "wasm32", test))]
mod tiles {
    use super::View;

    /// Rows of `lhs` per tile.
    pub(super) const ROWS: usize = 4;
    /// Columns of `rhs` per tile: two vectors of four lanes.
    pub(super) const COLUMNS: usize = 8;

    /// Four f32 lanes: simd128's `v128` in wasm, an array in native tests (the same
    /// operations lane by lane).
    #[derive(Clone, Copy)]
    struct Lanes(
        #[cfg(target_arch = "wasm32")] core::arch::wasm32::v128,
        #[cfg(not(target_arch = "wasm32"))] [f32; 4],
    );

    #[cfg(target_arch = "wasm32")]
    impl Lanes {
        #[inline(always)]
        fn zero() -> Lanes {
            Lanes(core::arch::wasm32::f32x4_splat(0.0))
        }
        #[inline(always)]
        fn splat(x: f32) -> Lanes {
            Lanes(core::arch::wasm32::f32x4_splat(x))
        }
        #[inline(always)]
        fn from_array(a: [f32; 4]) -> Lanes {
            Lanes(core::arch::wasm32::f32x4(a[0], a[1], a[2], a[3]))
        }
        #[inline(always)]
        fn to_array(self) -> [f32; 4] {
            use core::arch::wasm32::f32x4_extract_lane as lane;
            [
                lane::<0>(self.0),
                lane::<1>(self.0),
                lane::<2>(self.0),
                lane::<3>(self.0),
            ]
        }
        /// self + a·b, the product rounded before the sum.
        #[inline(always)]
        fn add_product(self, a: Lanes, b: Lanes) -> Lanes {
            use core::arch::wasm32::{f32x4_add, f32x4_mul};
            Lanes(f32x4_add(self.0, f32x4_mul(a.0, b.0)))
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    impl Lanes {
        fn zero() -> Lanes {
            Lanes([0.0; 4])
        }
        fn splat(x: f32) -> Lanes {
            Lanes([x; 4])
        }
        fn from_array(a: [f32; 4]) -> Lanes {
            Lanes(a)
        }
        fn to_array(self) -> [f32; 4] {
            self.0
        }
        fn add_product(self, a: Lanes, b: Lanes) -> Lanes {
            Lanes(std::array::from_fn(|l| self.0[l] + a.0[l] * b.0[l]))
        }
    }

    /// `dst ← lhs · rhs` (or `dst + lhs · rhs`), the shapes and bounds checked by the
    /// caller ([`super::matmul`]). `rhs` is copied into panels of [`COLUMNS`] columns, each
    /// row of a panel two vectors side by side (zeros past the last column), so the inner
    /// loop reads it in order whatever its strides; `lhs` is read in place, one element
    /// broadcast to four lanes per row and step, [`ROWS`] rows at a time and the last
    /// `m % ROWS` one by one.
    pub(super) fn matmul(
        dst: &mut [f32],
        dst_stride: usize,
        lhs: View,
        rhs: View,
        accumulate: bool,
    ) {
        let (m, k, n) = (lhs.rows, lhs.cols, rhs.cols);
        let panels = n.div_ceil(COLUMNS);
        let mut packed = vec![Lanes::zero(); panels * k * 2];
        for (panel, rows) in packed.chunks_exact_mut(k * 2).enumerate() {
            for (p, pair) in rows.chunks_exact_mut(2).enumerate() {
                let element = |c: usize| {
                    let j = panel * COLUMNS + c;
                    if j < n {
                        rhs.data[p * rhs.row_stride + j * rhs.col_stride]
                    } else {
                        0.0
                    }
                };
                pair[0] = Lanes::from_array(std::array::from_fn(element));
                pair[1] = Lanes::from_array(std::array::from_fn(|c| element(c + 4)));
            }
        }
        for (panel, b) in packed.chunks_exact(k * 2).enumerate() {
            let columns = panel * COLUMNS..(panel * COLUMNS + COLUMNS).min(n);
            let whole = m - m % ROWS;
            for i in (0..whole).step_by(ROWS) {
                store(
                    tile::<ROWS>(lhs, i, b),
                    dst,
                    dst_stride,
                    i,
                    &columns,
                    accumulate,
                );
            }
            for i in whole..m {
                store(
                    tile::<1>(lhs, i, b),
                    dst,
                    dst_stride,
                    i,
                    &columns,
                    accumulate,
                );
            }
        }
    }

    /// Rows `first..first + R` of `lhs` times one packed panel `b` (`k` pairs of vectors):
    /// R × 8 sums, each from zero in the order of `p`.
    #[inline(always)]
    fn tile<const R: usize>(lhs: View, first: usize, b: &[Lanes]) -> [[Lanes; 2]; R] {
        let mut sums = [[Lanes::zero(); 2]; R];
        let starts: [usize; R] = std::array::from_fn(|r| (first + r) * lhs.row_stride);
        let a = lhs.data;
        for (p, pair) in b.chunks_exact(2).enumerate() {
            let offset = p * lhs.col_stride;
            for (sum, &start) in sums.iter_mut().zip(&starts) {
                // SAFETY: row first + r < lhs.rows and column p < lhs.cols, and the caller
                // checked that every element of `lhs` lies inside its slice.
                let x = Lanes::splat(unsafe { *a.get_unchecked(start + offset) });
                sum[0] = sum[0].add_product(x, pair[0]);
                sum[1] = sum[1].add_product(x, pair[1]);
            }
        }
        sums
    }

    /// Writes (or adds) a tile's sums into rows `first..` and `columns` of `dst`.
    #[inline(always)]
    fn store<const R: usize>(
        sums: [[Lanes; 2]; R],
        dst: &mut [f32],
        dst_stride: usize,
        first: usize,
        columns: &std::ops::Range<usize>,
        accumulate: bool,
    ) {
        for (r, pair) in sums.iter().enumerate() {
            let [a, b] = [pair[0].to_array(), pair[1].to_array()];
            let row = &mut dst[(first + r) * dst_stride + columns.start..][..columns.len()];
            for (d, &s) in row.iter_mut().zip(a.iter().chain(&b)) {
                *d = if accumulate { *d + s } else { s };
            }
        }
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

    /// The wasm kernel's tiles (here on arrays, lane by lane) give the definition's sums
    /// bit for bit, each from zero in the order of the inner index and then added to the
    /// destination: on whole and partial tiles of rows and columns, a transposed operand
    /// and a band of columns of a wider destination.
    #[test]
    fn tiles_sum_in_the_definitions_order() {
        let mut rng = crate::rng::Rng::new(7);
        for (m, k, n, accumulate) in [(9, 13, 19, true), (4, 128, 8, false), (3, 1, 5, false)] {
            let a: Vec<f32> = (0..m * k).map(|_| rng.next_f32() - 0.5).collect();
            let b: Vec<f32> = (0..n * k).map(|_| rng.next_f32() - 0.5).collect();
            let lhs = View::rows(&a, m, k);
            let rhs = View::rows(&b, n, k).transposed();
            let stride = n + 3;
            let start: Vec<f32> = (0..m * stride).map(|_| rng.next_f32()).collect();
            let mut dst = start.clone();
            tiles::matmul(&mut dst[1..], stride, lhs, rhs, accumulate);
            for i in 0..m {
                for j in 0..stride {
                    let at = i * stride + j;
                    let want = if (1..=n).contains(&j) {
                        let sum = (0..k).fold(0.0f32, |s, p| s + a[i * k + p] * b[(j - 1) * k + p]);
                        if accumulate {
                            start[at] + sum
                        } else {
                            sum
                        }
                    } else {
                        start[at]
                    };
                    assert_eq!(dst[at].to_bits(), want.to_bits(), "{m}x{k}x{n} ({i}, {j})");
                }
            }
        }
    }
}
