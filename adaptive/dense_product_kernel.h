#pragma once

// The kernel of adaptive/dense_product.h, for the two files that instantiate
// it: dense_product.cc with two doubles a register, dense_product_avx2.cc
// (compiled for AVX2) with four. Internal to those two; everything here has
// internal linkage, so the two instantiations cannot be mixed at link time.

#include <cstddef>
#include <cstring>

namespace adaptune::adaptive {
namespace {

// Two or four doubles as one value (GCC's and Clang's vector extension: an
// SSE2 or NEON register for two, an AVX one for four); elementwise + and *
// round as the scalar operations do.
typedef double Pack2 __attribute__((vector_size(2 * sizeof(double))));
typedef double Pack4 __attribute__((vector_size(4 * sizeof(double))));
template <int W>
struct PackOf;
template <>
struct PackOf<2> {
  using type = Pack2;
};
template <>
struct PackOf<4> {
  using type = Pack4;
};
template <int W>
using Pack = typename PackOf<W>::type;

template <int W>
Pack<W> Load(const double* p) {
  Pack<W> v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <int W>
Pack<W> Splat(double a) {
  Pack<W> v;
  for (int i = 0; i < W; ++i) v[i] = a;
  return v;
}

template <int W>
void Store(double* p, const Pack<W>& v) {
  std::memcpy(p, &v, sizeof v);
}

// W P rows of out = M z, M column-major with `stride` rows: the rows' sums
// held in registers over every column, in the order dense_product.h gives.
template <int W, int P>
void ProductRows(const double* __restrict m,
                 size_t stride,
                 int cols,
                 const double* __restrict z,
                 double* __restrict out) {
  Pack<W> sum[P];
  auto pass = [&](int j, auto&& add) {
    const double* c0 = m + static_cast<size_t>(j) * stride;
    const double *c1 = c0 + stride, *c2 = c1 + stride, *c3 = c2 + stride;
    const Pack<W> z0 = Splat<W>(z[j]), z1 = Splat<W>(z[j + 1]),
                  z2 = Splat<W>(z[j + 2]), z3 = Splat<W>(z[j + 3]);
    for (int b = 0; b < P; ++b) {
      add(sum[b], (Load<W>(c0 + W * b) * z0 + Load<W>(c1 + W * b) * z1) +
                      (Load<W>(c2 + W * b) * z2 + Load<W>(c3 + W * b) * z3));
    }
  };
  pass(0, [](Pack<W>& s, Pack<W> p) { s = p; });
  int j = 4;
  for (; j + 4 <= cols; j += 4) pass(j, [](Pack<W>& s, Pack<W> p) { s += p; });
  const double* c0 = m + static_cast<size_t>(j) * stride;
  const double *c1 = c0 + stride, *c2 = c1 + stride;
  for (int b = 0; b < P; ++b) {
    switch (cols - j) {
      case 1:
        sum[b] += Load<W>(c0 + W * b) * Splat<W>(z[j]);
        break;
      case 2:
        sum[b] += Load<W>(c0 + W * b) * Splat<W>(z[j]) +
                  Load<W>(c1 + W * b) * Splat<W>(z[j + 1]);
        break;
      case 3:
        sum[b] += (Load<W>(c0 + W * b) * Splat<W>(z[j]) +
                   Load<W>(c1 + W * b) * Splat<W>(z[j + 1])) +
                  Load<W>(c2 + W * b) * Splat<W>(z[j + 2]);
        break;
      default:
        break;
    }
    Store<W>(out + W * b, sum[b]);
  }
}

// out = M z: 4 W rows at a time (four registers of sums), then the one to
// three registers' worth left. rows is a multiple of W.
template <int W>
void Product(const double* __restrict m,
             int rows,
             int cols,
             const double* __restrict z,
             double* __restrict out) {
  const auto stride = static_cast<size_t>(rows);
  int r = 0;
  for (; r + 4 * W <= rows; r += 4 * W)
    ProductRows<W, 4>(m + r, stride, cols, z, out + r);
  switch ((rows - r) / W) {
    case 1:
      ProductRows<W, 1>(m + r, stride, cols, z, out + r);
      break;
    case 2:
      ProductRows<W, 2>(m + r, stride, cols, z, out + r);
      break;
    case 3:
      ProductRows<W, 3>(m + r, stride, cols, z, out + r);
      break;
    default:
      break;
  }
}

}  // namespace
}  // namespace adaptune::adaptive
