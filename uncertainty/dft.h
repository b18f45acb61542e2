#pragma once
// The discrete Fourier transform of a record, X_k = sum_n x_n exp(-2 pi j k n
// / N), in O(N log N) for any length N: Eigen's FFT module (kissfft) where N
// has only small prime factors, Bluestein's chirp-z transform (three
// power-of-two FFTs) where it has a large one, which kissfft would take in
// O(N p).

#include <complex>
#include <vector>

namespace adaptune::uncertainty {

/// All N bins of the transform of `x`.
std::vector<std::complex<double>> Dft(const std::vector<double>& x);

/// The same by the definition, O(N^2): the reference the tests compare with.
std::vector<std::complex<double>> NaiveDft(const std::vector<double>& x);

}  // namespace adaptune::uncertainty
