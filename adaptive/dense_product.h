#pragma once

// The dense plant's one product a sample (adaptive/fused_loop.cc): out = M z
// for a column-major M of a few dozen rows, in an order of operations fixed
// here, so that the result is the same to the bit on every machine and with
// either kernel below.
//
// Each row's sum is taken four columns a pass, (m0 z0 + m1 z1) + (m2 z2 + m3
// z3), the passes added in turn from the first, then the one to three columns
// left: ((m0 z0 + m1 z1) + m2 z2), (m0 z0 + m1 z1) or m0 z0 added last. No
// fused multiply-add (the kernels' files are compiled with -ffp-contract=off).

namespace adaptune::adaptive {

/// Rows of M a dense product stores: `rows` and rows of zeros to a multiple
/// of four (the kernels step four or two rows at a time).
int DenseProductRows(int rows);

/// out = M z, M column-major with `rows` rows (a multiple of four, as
/// DenseProductRows gives) and `cols` columns (at least 4); out has `rows`
/// entries and must not overlap M or z (another shape: std::invalid_argument).
/// On an x86-64 processor with AVX2 the
/// four-double kernel runs, elsewhere the two-double one (SSE2, NEON): the
/// same operations on each row, the same numbers.
void DenseProduct(
    const double* m, int rows, int cols, const double* z, double* out);

namespace detail {
/// The two kernels, for the test that holds them equal.
void DenseProductTwoWide(
    const double* m, int rows, int cols, const double* z, double* out);
/// Runs the AVX2 kernel; false (nothing written) where it is not built or
/// the processor lacks AVX2.
bool DenseProductFourWide(
    const double* m, int rows, int cols, const double* z, double* out);
}  // namespace detail

}  // namespace adaptune::adaptive
