#include "uncertainty/dft.h"

#include <cmath>
#include <numbers>
#include <unsupported/Eigen/FFT>

namespace adaptune::uncertainty {
namespace {

using Complex = std::complex<double>;

// The largest prime factor of n.
long long LargestPrimeFactor(long long n) {
  long long largest = 1;
  for (long long p = 2; p * p <= n; ++p) {
    while (n % p == 0) {
      largest = p;
      n /= p;
    }
  }
  return n > 1 ? n : largest;
}

// Bluestein: k n = (k^2 + n^2 - (k - n)^2) / 2 turns the transform into a
// convolution with the chirp exp(j pi m^2 / N), done by FFTs of a power of
// two M >= 2N - 1.
std::vector<Complex> Bluestein(const std::vector<double>& x) {
  const long long N = static_cast<long long>(x.size());
  long long M = 1;
  while (M < 2 * N - 1) M <<= 1;
  // exp(-j pi m^2 / N), with m^2 taken modulo 2N so the angle stays exact.
  std::vector<Complex> w(static_cast<size_t>(N));
  for (long long m = 0; m < N; ++m) {
    const long long q = (m * m) % (2 * N);
    w[static_cast<size_t>(m)] =
        std::polar(1.0, -std::numbers::pi * static_cast<double>(q) /
                            static_cast<double>(N));
  }
  std::vector<Complex> a(static_cast<size_t>(M)), b(static_cast<size_t>(M));
  for (long long n = 0; n < N; ++n)
    a[static_cast<size_t>(n)] =
        x[static_cast<size_t>(n)] * w[static_cast<size_t>(n)];
  b[0] = std::conj(w[0]);
  for (long long m = 1; m < N; ++m) {
    b[static_cast<size_t>(m)] = std::conj(w[static_cast<size_t>(m)]);
    b[static_cast<size_t>(M - m)] = std::conj(w[static_cast<size_t>(m)]);
  }
  Eigen::FFT<double> fft;
  std::vector<Complex> A, B, c;
  fft.fwd(A, a);
  fft.fwd(B, b);
  for (size_t i = 0; i < A.size(); ++i) A[i] *= B[i];
  fft.inv(c, A);
  std::vector<Complex> X(static_cast<size_t>(N));
  for (long long k = 0; k < N; ++k)
    X[static_cast<size_t>(k)] =
        w[static_cast<size_t>(k)] * c[static_cast<size_t>(k)];
  return X;
}

}  // namespace

std::vector<Complex> Dft(const std::vector<double>& x) {
  if (x.empty()) return {};
  if (x.size() == 1) return {Complex(x[0], 0.0)};  // kissfft loops on N = 1
  if (LargestPrimeFactor(static_cast<long long>(x.size())) <= 64) {
    Eigen::FFT<double> fft;
    std::vector<Complex> X;
    fft.fwd(X, x);
    return X;
  }
  return Bluestein(x);
}

std::vector<Complex> NaiveDft(const std::vector<double>& x) {
  const size_t N = x.size();
  std::vector<Complex> X(N);
  for (size_t k = 0; k < N; ++k) {
    for (size_t n = 0; n < N; ++n) {
      const double angle = -2.0 * std::numbers::pi *
                           static_cast<double>((k * n) % N) /
                           static_cast<double>(N);
      X[k] += x[n] * std::polar(1.0, angle);
    }
  }
  return X;
}

}  // namespace adaptune::uncertainty
