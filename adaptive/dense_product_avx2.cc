// The four-double kernel of adaptive/dense_product.h, compiled with -mavx2
// (adaptive/CMakeLists.txt, x86-64 only) and called only where the processor
// has AVX2 (dense_product.cc checks). Nothing else is in this file: code
// compiled for AVX2 must not be shared with the rest of the program (inline
// functions of other headers would be).

#include "adaptive/dense_product_kernel.h"

namespace adaptune::adaptive::detail {

void DenseProductAvx2(
    const double* m, int rows, int cols, const double* z, double* out) {
  Product<4>(m, rows, cols, z, out);
}

}  // namespace adaptune::adaptive::detail
