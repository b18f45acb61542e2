#pragma once
// An overbound of per-frequency uncertainty bounds by the magnitude of a
// stable, minimum-phase, low-order transfer function (Lim, end of section 3.3:
// a bound of this kind is what robust control design takes as an uncertainty
// weight):
//   W(s) = gain * prod_i (s + z_i) / prod_i (s + p_i),  z_i, p_i > 0,
// with |W(j omega_k)| >= delta_k at every frequency given. The paper points to
// a linear-programming fit; adaptune fits log |W| to log delta from above by a
// constrained derivative-free search (NLopt's COBYLA, one constraint per
// frequency), then raises the gain by the largest remaining shortfall, so the
// result bounds every given point whatever the optimiser did.

#include <string>
#include <vector>

namespace adaptune::uncertainty {

struct Overbound {
  int order = 0;
  double gain = 0.0;
  std::vector<double> zeros, poles;  // s = -z_i, s = -p_i (rad/s)
  double mean_excess_db = 0.0;  // mean of 20 log10(|W| / delta) over the data
  double Magnitude(double omega) const;
  std::string Text() const;  // "0.3 (s + 1.2) / (s + 4.5)"
};

/// Points with delta = 0 constrain nothing. Throws std::invalid_argument for
/// mismatched sizes, an order outside 0..4 or no positive bound.
Overbound FitOverbound(const std::vector<double>& omega,
                       const std::vector<double>& delta,
                       int order);

}  // namespace adaptune::uncertainty
