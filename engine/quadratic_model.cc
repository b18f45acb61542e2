#include "engine/quadratic_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace adaptune::engine {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// argmin g's + s'Hs/2, |s| <= radius, on H = Q diag(lambda) Q'.
VectorXd SolveTrustRegion(const VectorXd& g, const MatrixXd& h, double radius) {
  const Eigen::Index n = g.size();
  if (n == 0 || radius <= 0.0) return VectorXd::Zero(n);
  const Eigen::SelfAdjointEigenSolver<MatrixXd> eig(h);
  const VectorXd& lambda = eig.eigenvalues();  // ascending
  const MatrixXd& q = eig.eigenvectors();
  const VectorXd gq = q.transpose() * g;
  const double lmin = lambda(0);
  const double scale_l = std::max(1.0, lambda.cwiseAbs().maxCoeff());
  auto step = [&](double mu, bool skip_lowest) {
    VectorXd y(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = lambda(i) + mu;
      const bool lowest = std::abs(lambda(i) - lmin) <= 1e-12 * scale_l;
      y(i) = (skip_lowest && lowest) || d == 0.0 ? 0.0 : -gq(i) / d;
    }
    return y;
  };
  // Interior: H positive definite and its Newton step inside.
  if (lmin > 1e-14 * scale_l) {
    const VectorXd y = step(0.0, false);
    if (y.norm() <= radius) return q * y;
  }
  const double mu0 = std::max(0.0, -lmin);
  // The hard case: g has no part along the lowest eigenvectors, and the step
  // at mu0 without them falls short of the boundary: go along one of them.
  double g_lowest = 0.0;
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::abs(lambda(i) - lmin) <= 1e-12 * scale_l)
      g_lowest = std::max(g_lowest, std::abs(gq(i)));
  if (g_lowest <= 1e-12 * std::max(g.norm(), 1e-300)) {
    VectorXd y = step(mu0, true);
    if (y.norm() <= radius) {
      y(0) += std::sqrt(std::max(0.0, radius * radius - y.squaredNorm()));
      return q * y;
    }
  }
  // The boundary: mu > mu0 with |s(mu)| = radius, by Newton's method on
  // 1/|s(mu)| - 1/radius (nearly linear in mu), kept inside a bracket.
  double a = mu0, b = mu0 + g.norm() / radius + scale_l;
  double mu = b;
  for (int it = 0; it < 200; ++it) {
    const VectorXd y = step(mu, false);
    const double norm = y.norm();
    if (std::abs(norm - radius) <= 1e-12 * radius) break;
    if (norm > radius)
      a = mu;
    else
      b = mu;
    double dnorm = 0.0;  // d|s|/dmu = -sum gq^2 / (lambda + mu)^3 / |s|
    for (Eigen::Index i = 0; i < n; ++i) {
      const double d = lambda(i) + mu;
      if (d != 0.0) dnorm -= gq(i) * gq(i) / (d * d * d);
    }
    dnorm /= std::max(norm, 1e-300);
    // phi = 1/|s| - 1/radius, phi' = -|s|'/|s|^2
    const double phi = 1.0 / norm - 1.0 / radius;
    const double dphi = -dnorm / (norm * norm);
    double next = dphi != 0.0 ? mu - phi / dphi : 0.5 * (a + b);
    if (!(next > a && next < b)) next = 0.5 * (a + b);
    if (b - a <= 1e-15 * std::max(1.0, b)) break;
    mu = next;
  }
  VectorXd y = step(mu, false);
  if (y.norm() > radius) y *= radius / y.norm();
  return q * y;
}

double ModelValue(const VectorXd& g, const MatrixXd& h, const VectorXd& s) {
  return g.dot(s) + 0.5 * s.dot(h * s);
}

// The trust-region step inside the box [lo, hi] (which holds 0): coordinates
// the step would take outside are held on their bound and the rest solved
// again in what is left of the ball.
VectorXd BoxedStep(const VectorXd& g,
                   const MatrixXd& h,
                   const VectorXd& lo,
                   const VectorXd& hi) {
  const Eigen::Index n = g.size();
  std::vector<bool> fixed(static_cast<size_t>(n), false);
  VectorXd s = VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    // On a bound and pushed against it: held there.
    if ((lo(i) >= 0.0 && g(i) > 0.0) || (hi(i) <= 0.0 && g(i) < 0.0))
      fixed[static_cast<size_t>(i)] = true;
  }
  for (Eigen::Index round = 0; round <= n; ++round) {
    std::vector<Eigen::Index> free;
    for (Eigen::Index i = 0; i < n; ++i)
      if (!fixed[static_cast<size_t>(i)]) free.push_back(i);
    if (free.empty()) break;
    double used = 0.0;
    for (Eigen::Index i = 0; i < n; ++i)
      if (fixed[static_cast<size_t>(i)]) used += s(i) * s(i);
    if (used >= 1.0) break;
    const Eigen::Index k = static_cast<Eigen::Index>(free.size());
    VectorXd gf(k);
    MatrixXd hf(k, k);
    for (Eigen::Index a = 0; a < k; ++a) {
      gf(a) = g(free[a]);
      for (Eigen::Index j = 0; j < n; ++j)
        if (fixed[static_cast<size_t>(j)]) gf(a) += h(free[a], j) * s(j);
      for (Eigen::Index b = 0; b < k; ++b) hf(a, b) = h(free[a], free[b]);
    }
    const VectorXd sf = SolveTrustRegion(gf, hf, std::sqrt(1.0 - used));
    bool clipped = false;
    for (Eigen::Index a = 0; a < k; ++a) {
      const Eigen::Index i = free[a];
      s(i) = sf(a);
      if (s(i) < lo(i) || s(i) > hi(i)) {
        s(i) = std::clamp(s(i), lo(i), hi(i));
        fixed[static_cast<size_t>(i)] = true;
        clipped = true;
      }
    }
    if (!clipped) break;
  }
  for (Eigen::Index i = 0; i < n; ++i) s(i) = std::clamp(s(i), lo(i), hi(i));
  return s;
}

// The Cauchy point along the projected steepest descent, a fallback when
// holding coordinates on bounds left the step above the model's value at 0.
VectorXd ProjectedCauchyStep(const VectorXd& g,
                             const MatrixXd& h,
                             const VectorXd& lo,
                             const VectorXd& hi) {
  VectorXd d = -g;
  for (Eigen::Index i = 0; i < d.size(); ++i)
    if ((d(i) < 0.0 && lo(i) >= 0.0) || (d(i) > 0.0 && hi(i) <= 0.0))
      d(i) = 0.0;
  if (d.norm() == 0.0) return VectorXd::Zero(g.size());
  double tmax = 1.0 / d.norm();  // the unit ball
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    if (d(i) > 0.0) tmax = std::min(tmax, hi(i) / d(i));
    if (d(i) < 0.0) tmax = std::min(tmax, lo(i) / d(i));
  }
  const double curvature = d.dot(h * d);
  double t = tmax;
  if (curvature > 0.0) t = std::min(tmax, d.squaredNorm() / curvature);
  return t * d;
}

}  // namespace

std::vector<double> TrustRegionStep(const std::vector<double>& g,
                                    const std::vector<std::vector<double>>& h,
                                    double radius) {
  const auto n = static_cast<Eigen::Index>(g.size());
  if (h.size() != g.size())
    throw std::invalid_argument("TrustRegionStep: H must be n x n");
  VectorXd gv(n);
  MatrixXd hm(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    gv(i) = g[static_cast<size_t>(i)];
    if (h[static_cast<size_t>(i)].size() != g.size())
      throw std::invalid_argument("TrustRegionStep: H must be n x n");
    for (Eigen::Index j = 0; j < n; ++j)
      hm(i, j) = h[static_cast<size_t>(i)][static_cast<size_t>(j)];
  }
  hm = 0.5 * (hm + hm.transpose()).eval();
  const VectorXd s = SolveTrustRegion(gv, hm, radius);
  return std::vector<double>(s.data(), s.data() + n);
}

ModelStep QuadraticModelStep(const std::vector<double>& center,
                             double radius,
                             const std::vector<double>& scale,
                             const std::vector<double>& lower,
                             const std::vector<double>& upper,
                             const std::vector<double>& data) {
  const size_t n = center.size();
  if (n == 0 || scale.size() != n || lower.size() != n || upper.size() != n ||
      data.size() % (n + 1) != 0 || data.empty())
    throw std::invalid_argument(
        "quadratic-model-step: center, scale, lower and upper need one value "
        "per parameter and the data n values and PI per experiment");
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw std::invalid_argument(
        "quadratic-model-step: radius must be positive");
  for (double s : scale)
    if (!(s > 0.0) || !std::isfinite(s))
      throw std::invalid_argument(
          "quadratic-model-step: every scale must be positive");
  const size_t m = data.size() / (n + 1);
  const auto ni = static_cast<Eigen::Index>(n);
  // Every experiment in step units around the center, nearest first.
  MatrixXd z(static_cast<Eigen::Index>(m), ni);
  VectorXd f(static_cast<Eigen::Index>(m));
  std::vector<double> distance(m);
  for (size_t k = 0; k < m; ++k) {
    const double* row = &data[k * (n + 1)];
    for (size_t i = 0; i < n; ++i)
      z(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(i)) =
          (row[i] - center[i]) / (scale[i] * radius);
    f(static_cast<Eigen::Index>(k)) = row[n];
    distance[k] = z.row(static_cast<Eigen::Index>(k)).norm();
  }
  // A full quadratic has (n+1)(n+2)/2 coefficients; the model goes through
  // n/2 more experiments than that once there are enough, by least squares
  // (smoother along curved valleys than interpolation: bench/data_profile).
  const size_t full = (n + 1) * (n + 2) / 2;
  const size_t most = full + n / 2;
  // Nearest first, ties in the experiments' order (a stable sort's order; a
  // NaN distance, which finite data cannot give, counts as infinite so that
  // the order stays strict).
  std::vector<double> key(distance);
  for (double& d : key)
    if (std::isnan(d)) d = std::numeric_limits<double>::infinity();
  const auto nearer = [&key](size_t a, size_t b) {
    return key[a] < key[b] || (key[a] == key[b] && a < b);
  };
  // The model takes the nearest `most`, skipping repeats: the nearest
  // 2 x most are kept in order in one pass over the experiments, the latest
  // first (the nearest to the best point are mostly the latest, so that most
  // older ones take one comparison), and all are put in order only when
  // repeats use those up. (Sorting them all at every fit was a quarter of
  // the fit's work in a long session.)
  const size_t keep = std::min(m, 2 * most);
  std::vector<size_t> order;
  order.reserve(keep + 1);
  for (size_t k = m; k-- > 0;) {
    if (order.size() == keep && !nearer(k, order.back())) continue;
    order.insert(std::upper_bound(order.begin(), order.end(), k, nearer), k);
    if (order.size() > keep) order.pop_back();
  }
  std::vector<size_t> used;
  auto take = [&] {
    used.clear();
    for (size_t k : order) {
      if (used.size() == most) break;
      // A point the model already goes through (a repeated request) adds
      // nothing but a singular system.
      bool repeat = false;
      for (size_t u : used)
        if ((z.row(static_cast<Eigen::Index>(k)) -
             z.row(static_cast<Eigen::Index>(u)))
                .norm() <= 1e-9)
          repeat = true;
      if (!repeat) used.push_back(k);
    }
  };
  take();
  if (used.size() < most && keep < m) {
    order.resize(m);
    std::iota(order.begin(), order.end(), size_t{0});
    std::sort(order.begin(), order.end(), nearer);
    take();
  }
  ModelStep out;
  out.points = static_cast<int>(used.size());
  for (size_t k : used)
    if (distance[k] <= 2.0) ++out.near;
  const double f0 = f(static_cast<Eigen::Index>(used.front()));
  double fscale = 0.0;
  for (size_t k : used)
    fscale = std::max(fscale, std::abs(f(static_cast<Eigen::Index>(k)) - f0));
  if (!(fscale > 0.0) || !std::isfinite(fscale)) fscale = 1.0;

  // Powell's least-Frobenius-norm interpolation: the Hessian's coefficients w
  // (H_ii, and sqrt(2) H_ij for i < j, so |w| = |H|_F) with the least norm
  // such that c + g'z + sum w_j phi_j(z) = f at every point used:
  //   [A A'  L] [lambda]   [f]
  //   [L'    0] [c; g  ] = [0],   w = A' lambda.
  // The fit is made in units of the farthest point used (rho radii), which
  // keeps the system well scaled whatever the radius; then back to radii.
  double rho = 0.0;
  for (size_t k : used) rho = std::max(rho, distance[k]);
  if (!(rho > 0.0)) rho = 1.0;
  const auto k = static_cast<Eigen::Index>(used.size());
  const Eigen::Index nh = ni * (ni + 1) / 2;
  MatrixXd a(k, nh), l(k, ni + 1);
  VectorXd b(k);
  for (Eigen::Index r = 0; r < k; ++r) {
    const VectorXd row =
        z.row(static_cast<Eigen::Index>(used[static_cast<size_t>(r)])) / rho;
    l(r, 0) = 1.0;
    l.block(r, 1, 1, ni) = row.transpose();
    Eigen::Index c = 0;
    for (Eigen::Index i = 0; i < ni; ++i) {
      a(r, c++) = 0.5 * row(i) * row(i);
      for (Eigen::Index j = i + 1; j < ni; ++j)
        a(r, c++) = row(i) * row(j) / std::sqrt(2.0);
    }
    b(r) = (f(static_cast<Eigen::Index>(used[static_cast<size_t>(r)])) - f0) /
           fscale;
  }
  VectorXd w, g;
  if (used.size() > full) {  // least squares over every coefficient
    MatrixXd la(k, ni + 1 + nh);
    la << l, a;
    const VectorXd coef = la.completeOrthogonalDecomposition().solve(b);
    g = coef.segment(1, ni);
    w = coef.tail(nh);
  } else {
    MatrixXd kkt = MatrixXd::Zero(k + ni + 1, k + ni + 1);
    kkt.topLeftCorner(k, k) = a * a.transpose();
    kkt.topRightCorner(k, ni + 1) = l;
    kkt.bottomLeftCorner(ni + 1, k) = l.transpose();
    VectorXd rhs = VectorXd::Zero(k + ni + 1);
    rhs.head(k) = b;
    const VectorXd sol = kkt.completeOrthogonalDecomposition().solve(rhs);
    w = a.transpose() * sol.head(k);
    g = sol.segment(k + 1, ni);
  }
  MatrixXd h(ni, ni);
  Eigen::Index c = 0;
  for (Eigen::Index i = 0; i < ni; ++i) {
    h(i, i) = w(c++);
    for (Eigen::Index j = i + 1; j < ni; ++j)
      h(i, j) = h(j, i) = w(c++) / std::sqrt(2.0);
  }
  g /= rho;
  h /= rho * rho;

  VectorXd lo(ni), hi(ni);
  for (size_t i = 0; i < n; ++i) {
    const double unit = scale[i] * radius;
    lo(static_cast<Eigen::Index>(i)) =
        std::min(0.0, (lower[i] - center[i]) / unit);
    hi(static_cast<Eigen::Index>(i)) =
        std::max(0.0, (upper[i] - center[i]) / unit);
  }
  VectorXd s = VectorXd::Zero(ni);
  if (g.allFinite() && h.allFinite()) {
    s = BoxedStep(g, h, lo, hi);
    const VectorXd cauchy = ProjectedCauchyStep(g, h, lo, hi);
    if (ModelValue(g, h, cauchy) < ModelValue(g, h, s)) s = cauchy;
    if (!(ModelValue(g, h, s) < 0.0)) s.setZero();
  }
  // The experiments near the center, as displacements: how well they span
  // every direction.
  std::vector<Eigen::Index> near_rows;
  for (size_t k = 0; k < m; ++k)
    if (distance[k] > 1e-9 && distance[k] <= 2.0)
      near_rows.push_back(static_cast<Eigen::Index>(k));
  out.thinnest.assign(n, 0.0);
  out.thinnest[0] = 1.0;
  if (!near_rows.empty()) {
    MatrixXd d(static_cast<Eigen::Index>(near_rows.size()), ni);
    for (size_t r = 0; r < near_rows.size(); ++r)
      d.row(static_cast<Eigen::Index>(r)) = z.row(near_rows[r]);
    const Eigen::JacobiSVD<MatrixXd> svd(d, Eigen::ComputeFullV);
    const VectorXd& sv = svd.singularValues();
    out.coverage = sv.size() < ni ? 0.0 : sv(ni - 1);
    VectorXd v = svd.matrixV().col(ni - 1);
    // Components at round-off level are zero: a parameter held on its bound
    // stays exactly there.
    for (Eigen::Index i = 0; i < ni; ++i)
      if (std::abs(v(i)) < 1e-12) v(i) = 0.0;
    v.normalize();
    // A tie (a model symmetric about the center) keeps the SVD's sign, which
    // depends on the points alone, not on the units of PI.
    if (g.allFinite() && h.allFinite()) {
      const double up = ModelValue(g, h, v), down = ModelValue(g, h, -v);
      if (down < up - 1e-9 * (std::abs(up) + std::abs(down))) v = -v;
    }
    for (size_t i = 0; i < n; ++i)
      out.thinnest[i] = v(static_cast<Eigen::Index>(i));
  }
  out.predicted = std::max(0.0, -ModelValue(g, h, s) * fscale);
  out.length = s.norm();
  out.point.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const auto ii = static_cast<Eigen::Index>(i);
    // A step held on a bound lands on it exactly, not a rounding off it.
    out.point[i] = s(ii) == lo(ii) && s(ii) != 0.0 ? lower[i]
                   : s(ii) == hi(ii) && s(ii) != 0.0
                       ? upper[i]
                       : std::clamp(center[i] + s(ii) * scale[i] * radius,
                                    lower[i], upper[i]);
  }
  return out;
}

}  // namespace adaptune::engine
