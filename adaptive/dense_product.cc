#include "adaptive/dense_product.h"

#include <stdexcept>

#include "adaptive/dense_product_kernel.h"

namespace adaptune::adaptive {

int DenseProductRows(int rows) { return (rows + 3) / 4 * 4; }

namespace {

void CheckShape(int rows, int cols) {
  if (rows < 0 || rows % 4 != 0 || cols < 4)
    throw std::invalid_argument(
        "DenseProduct: rows must be a multiple of 4 and cols at least 4");
}

}  // namespace

namespace detail {

void DenseProductTwoWide(
    const double* m, int rows, int cols, const double* z, double* out) {
  CheckShape(rows, cols);
  Product<2>(m, rows, cols, z, out);
}

#ifdef ADAPTUNE_AVX2_KERNEL
void DenseProductAvx2(const double* m,
                      int rows,
                      int cols,
                      const double* z,
                      double* out);  // dense_product_avx2.cc
#endif

bool DenseProductFourWide(
    const double* m, int rows, int cols, const double* z, double* out) {
  CheckShape(rows, cols);
#ifdef ADAPTUNE_AVX2_KERNEL
  static const bool have = __builtin_cpu_supports("avx2");
  if (have) {
    DenseProductAvx2(m, rows, cols, z, out);
    return true;
  }
#else
  (void)m, (void)rows, (void)cols, (void)z, (void)out;
#endif
  return false;
}

}  // namespace detail

void DenseProduct(
    const double* m, int rows, int cols, const double* z, double* out) {
  if (!detail::DenseProductFourWide(m, rows, cols, z, out))
    detail::DenseProductTwoWide(m, rows, cols, z, out);
}

}  // namespace adaptune::adaptive
