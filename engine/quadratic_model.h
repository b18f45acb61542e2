#pragma once
// The numerical work behind the model strategy's rules (kb/model_search.clp):
// a quadratic model of PI fitted to the session's experiments around the best
// point, and the step that minimises it inside a trust region and the declared
// bounds. The rules decide when to fit, whether to take the step, how the
// radius changes and when to stop; this only computes.
//
// Coordinates are in step units: z = (x - center) / (scale radius), so the
// trust region is the unit ball whatever the parameters' units. The model is
//   q(z) = c + g'z + z'Hz / 2
// through the experiments nearest the center (failed ones left out by the
// rules): with fewer than the (n+1)(n+2)/2 a full quadratic needs, the
// interpolant whose Hessian has the least Frobenius norm (Powell's choice in
// NEWUOA, here from scratch rather than as an update); with more, the least
// squares fit through the nearest (n+1)(n+2)/2 + n/2 of them.

#include <vector>

namespace adaptune::engine {

struct ModelStep {
  std::vector<double> point;  // center + step, inside [lower, upper]
  double predicted = 0.0;     // q(center) - q(point) in PI units, >= 0
  double length = 0.0;        // |step| / radius in step units (<= 1)
  int points = 0;             // experiments the model went through
  int near = 0;               // of them, within two radii of the center
  // How well the experiments within two radii surround the center: the least
  // singular value of their displacements (in radii), 0 with fewer than n.
  double coverage = 0.0;
  // The unit direction (in step units) they cover least, signed so that the
  // model is lower one radius along it than the other way.
  std::vector<double> thinnest;
};

/// `data`: the experiments, each n values then PI, one after another; the
/// center must be one of them (the best). `scale`, `lower`, `upper`: per
/// parameter (infinite bounds allowed). Throws std::invalid_argument on
/// inconsistent sizes or a non-positive radius or scale.
ModelStep QuadraticModelStep(const std::vector<double>& center,
                             double radius,
                             const std::vector<double>& scale,
                             const std::vector<double>& lower,
                             const std::vector<double>& upper,
                             const std::vector<double>& data);

/// The trust-region step: argmin g's + s'Hs/2 over |s| <= radius (Moré and
/// Sorensen's characterisation, solved on H's eigenvectors, the hard case
/// included). Exposed for its tests.
std::vector<double> TrustRegionStep(const std::vector<double>& g,
                                    const std::vector<std::vector<double>>& h,
                                    double radius);

}  // namespace adaptune::engine
