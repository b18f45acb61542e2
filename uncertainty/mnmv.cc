#include "uncertainty/mnmv.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "uncertainty/nlopt_library.h"

namespace adaptune::uncertainty {
namespace {

std::string At(double omega) {
  std::ostringstream out;
  out << "omega = " << omega << " rad/s: ";
  return out.str();
}

// `what` makes the message only when it is needed: a bound costs a few
// microseconds, and building every check's text would be much of it.
template <class Message>
void Require(bool ok, double omega, Message&& what) {
  if (!ok) throw std::invalid_argument(At(omega) + std::string(what()));
}

std::string Shape(const Matrix& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

// What the closed form needs at one frequency, computed once.
struct Problem {
  double omega = 0.0;
  const std::vector<BlockSize>* blocks = nullptr;  // the caller's
  const Matrix* P21 = nullptr;                     // the caller's
  LemmaOne R;
  Matrix N;  // orthonormal basis of the null space of P21
  Vector M12, rhs, w;
  double scale = 1.0;  // |rhs|, for relative residuals
  MnmvOptions options;
};

// delta and the per-block bounds for y = w + phi; Delta when asked.
// Returns +inf when a block has x_j = 0 but y_j != 0 (assumption 5).
double Evaluate(const Problem& p, const Vector& phi, Bound* out) {
  const Vector y = p.w + phi;
  const Vector x = p.M12 + p.R.R11 * y;
  const double tiny = 1e-14 * (x.norm() + y.norm() + 1e-300);
  double delta = 0.0;
  int at_eta = 0, at_xi = 0;
  if (out) {
    out->blocks.clear();
    out->Delta = Matrix::Zero(y.size(), x.size());
  }
  for (const auto& b : *p.blocks) {
    const auto xj = x.segment(at_eta, b.n);
    const auto yj = y.segment(at_xi, b.m);
    const double x_norm = xj.norm(), y_norm = yj.norm();
    double bound = 0.0;
    if (x_norm <= tiny) {
      if (y_norm > tiny) return std::numeric_limits<double>::infinity();
    } else {
      bound = y_norm / x_norm;
      if (out) {
        out->Delta.block(at_xi, at_eta, b.m, b.n) =
            yj * xj.adjoint() / xj.squaredNorm();
      }
    }
    if (out) out->blocks.push_back(bound);
    delta = std::max(delta, bound);
    at_eta += b.n;
    at_xi += b.m;
  }
  return delta;
}

Bound Construct(const Problem& p, const Vector& phi) {
  Bound b;
  b.phi = phi;
  b.delta = Evaluate(p, phi, &b);
  if (!std::isfinite(b.delta)) {
    throw AssumptionError(
        5, At(p.omega) +
               "assumption 5 fails: a block's input x_j is zero while its "
               "output y_j is not (no finite Delta reproduces the data)");
  }
  const auto n_eta = b.Delta.cols();
  const Matrix loop = Matrix::Identity(n_eta, n_eta) - p.R.R11 * b.Delta;
  const Matrix inverse = Inverse(loop);
  // Assumption 4 asks sigma_min > tol sigma_max of the loop. Since
  // kappa_2 <= n kappa_1, a 1-norm condition number (from the inverse the
  // construction needs anyway) below 1 / (2 n tol) settles it without an SVD;
  // only a loop near the limit pays for its singular values.
  // (|re| + |im| >= |z| bounds the 1-norm from above without a hypot.)
  const auto one_norm = [](const Matrix& m) {
    return (m.real().cwiseAbs() + m.imag().cwiseAbs())
        .colwise()
        .sum()
        .maxCoeff();
  };
  const double tol = p.options.singular_tolerance;
  const bool clearly_regular =
      n_eta == 0 || (std::isfinite(one_norm(inverse)) &&
                     2.0 * static_cast<double>(n_eta) * one_norm(loop) *
                             one_norm(inverse) * tol <
                         1.0);
  if (!clearly_regular) {
    Eigen::JacobiSVD<Matrix> svd(loop);
    const auto& s = svd.singularValues();
    if (!(s(s.size() - 1) > tol * s(0))) {
      throw AssumptionError(
          4, At(p.omega) +
                 "assumption 4 fails: I - R11 Delta is singular (the loop of "
                 "R11 and the constructed Delta is not well posed)");
    }
  }
  const Vector xi = b.Delta * inverse * p.M12;
  b.residual = (*p.P21 * xi - p.rhs).norm() / p.scale;
  return b;
}

}  // namespace

double SigmaMax(const Matrix& A) {
  if (A.size() == 0) return 0.0;
  Eigen::JacobiSVD<Matrix> svd(A);
  return svd.singularValues()(0);
}

namespace {

// `null_space`: also N, the basis of P21's null space (the full V of its SVD),
// which only a search over phi needs.
Problem Prepare(const FrequencyPoint& point,
                const std::vector<BlockSize>& blocks,
                const MnmvOptions& options,
                bool null_space) {
  const double omega = point.omega;
  const AugmentedPlant& P = point.P;
  const int n_eta = P.n_eta(), n_xi = P.n_xi(), n_y = P.n_y(), n_u = P.n_u();
  int sum_m = 0, sum_n = 0;
  for (const auto& b : blocks) {
    Require(b.m >= 1 && b.n >= 1, omega,
            [&] { return "block sizes must be 1 or more"; });
    sum_m += b.m;
    sum_n += b.n;
  }
  Require(!blocks.empty(), omega, [&] { return "no uncertainty blocks"; });
  Require(sum_n == n_eta, omega, [&] {
    return "the blocks take " + std::to_string(sum_n) +
           " inputs eta, P11 has " + std::to_string(n_eta) + " rows";
  });
  Require(sum_m == n_xi, omega, [&] {
    return "the blocks give " + std::to_string(sum_m) +
           " outputs xi, P11 has " + std::to_string(n_xi) + " columns";
  });
  Require(P.P12.rows() == n_eta, omega, [&] {
    return "P12 is " + Shape(P.P12) + ", needs " + std::to_string(n_eta) +
           " rows";
  });
  Require(P.P21.cols() == n_xi, omega, [&] {
    return "P21 is " + Shape(P.P21) + ", needs " + std::to_string(n_xi) +
           " columns";
  });
  Require(P.P22.rows() == n_y && P.P22.cols() == n_u, omega, [&] {
    return "P22 is " + Shape(P.P22) + ", needs " + std::to_string(n_y) + " x " +
           std::to_string(n_u);
  });
  const Matrix zero = point.K ? Matrix() : Matrix::Zero(n_u, n_y);
  const Matrix& K = point.K ? *point.K : zero;
  Require(K.rows() == n_u && K.cols() == n_y, omega, [&] {
    return "K is " + Shape(K) + ", needs " + std::to_string(n_u) + " x " +
           std::to_string(n_y);
  });
  Require(point.r.size() == n_u, omega, [&] {
    return "r has " + std::to_string(point.r.size()) +
           " entries, needs n_u = " + std::to_string(n_u);
  });
  Require(point.y.size() == n_y, omega, [&] {
    return "y has " + std::to_string(point.y.size()) +
           " entries, needs n_y = " + std::to_string(n_y);
  });
  const Vector n = point.n.size() == 0 ? Vector::Zero(n_y) : point.n;
  Require(n.size() == n_y, omega, [&] { return "n needs n_y entries"; });
  Vector u = point.u;
  if (u.size() == 0) {
    Require(!point.K, omega, [&] { return "u is needed in closed loop"; });
    u = point.r;
  }
  Require(u.size() == n_u, omega, [&] { return "u needs n_u entries"; });

  if (n_xi < n_y) {
    throw AssumptionError(
        1, At(omega) + "assumption 1 fails: n_xi = " + std::to_string(n_xi) +
               " < n_y = " + std::to_string(n_y) +
               " (fewer uncertainty outputs than measured outputs)");
  }
  Eigen::JacobiSVD<Matrix> svd(
      P.P21, null_space ? (Eigen::ComputeFullU | Eigen::ComputeFullV)
                        : (Eigen::ComputeThinU | Eigen::ComputeThinV));
  const auto& s = svd.singularValues();
  int rank = 0;
  for (int i = 0; i < s.size(); ++i)
    rank += s(i) > options.rank_tolerance * std::max(s(0), 1e-300) ? 1 : 0;
  if (rank < n_y) {
    throw AssumptionError(2, At(omega) + "assumption 2 fails: P21 has rank " +
                                 std::to_string(rank) +
                                 " < n_y = " + std::to_string(n_y));
  }

  Problem p;
  p.omega = omega;
  p.blocks = &blocks;
  p.options = options;
  p.R = ClosedLoopR(P, K);
  p.P21 = &P.P21;
  Vector rn(n_u + n_y), yu(n_y + n_u);
  rn << point.r, n;
  yu << point.y, u;
  const Vector e_o = yu - p.R.R22 * rn;                              // eq. 19
  p.M12 = p.R.R12 * rn;                                              // eq. 20
  p.rhs = (Matrix::Identity(n_y, n_y) - P.P22 * K) * e_o.head(n_y);  // eq. 31
  p.scale = std::max(p.rhs.norm(), 1e-300);
  // w = V S^+ U^* rhs (eqs. 34-35)
  const Matrix& U = svd.matrixU();
  const Matrix& V = svd.matrixV();
  Vector coeff = U.adjoint() * p.rhs;
  for (int i = 0; i < n_y; ++i) coeff(i) /= s(i);
  p.w = V.leftCols(n_y) * coeff;
  if (null_space) p.N = V.rightCols(n_xi - n_y);

  return p;
}

Vector PhiOf(const Problem& p, const double* c) {
  const auto k = p.N.cols();
  Vector coefficients(k);
  for (Eigen::Index i = 0; i < k; ++i)
    coefficients(i) = Complex(c[2 * i], c[2 * i + 1]);
  return p.N * coefficients;
}

}  // namespace

Bound BoundAtNullCoefficients(const FrequencyPoint& point,
                              const std::vector<BlockSize>& blocks,
                              const std::vector<double>& c,
                              const MnmvOptions& options) {
  const Problem p = Prepare(point, blocks, options, true);
  if (c.size() != static_cast<size_t>(2 * p.N.cols()))
    throw std::invalid_argument(
        "BoundAtNullCoefficients: needs 2 (n_xi - n_y) numbers");
  return Construct(p, PhiOf(p, c.data()));
}

MnmvResult SolveMnmv(const FrequencyPoint& point,
                     const std::vector<BlockSize>& blocks,
                     const MnmvOptions& options) {
  const int n_xi = point.P.n_xi(), n_y = point.P.n_y();
  const Problem p =
      Prepare(point, blocks, options, options.optimise_phi && n_xi > n_y);
  const double omega = point.omega;
  MnmvResult result;
  result.omega = omega;
  result.at_zero = Construct(p, Vector::Zero(n_xi));
  if (options.optimise_phi && n_xi > n_y && result.at_zero.delta > 0.0) {
    // phi = N c, c complex: 2 (n_xi - n_y) real unknowns. delta(phi) is a max
    // of ratios (not smooth): a derivative-free simplex search, started at 0
    // with steps on the scale of |w|.
    const int k = n_xi - n_y;
    NloptOptimizer opt(NLOPT_LN_SBPLX, static_cast<unsigned>(2 * k));
    opt.SetMinObjective(
        [](unsigned, const double* c, double*, void* d) -> double {
          try {
            const auto* problem = static_cast<const Problem*>(d);
            const double v = Evaluate(*problem, PhiOf(*problem, c), nullptr);
            return std::isfinite(v) ? v : 1e300;
          } catch (...) {
            return 1e300;  // NLopt is C: nothing may unwind through it
          }
        },
        const_cast<Problem*>(&p));
    opt.SetInitialStep(std::max(p.w.norm(), 1e-12));
    opt.SetMaxEvaluations(options.max_evaluations);
    opt.SetRelativeXTolerance(1e-10);
    std::vector<double> c(2 * k, 0.0);
    double value = result.at_zero.delta;
    // A stop on round-off keeps the best point NLopt reached.
    opt.Optimize(c, value);
    Bound b = Construct(p, PhiOf(p, c.data()));
    if (b.delta <= result.at_zero.delta)
      result.optimised = std::move(b);
    else
      result.optimised = result.at_zero;
  } else if (options.optimise_phi) {
    result.optimised = result.at_zero;  // no freedom: the same bound
  }
  return result;
}

}  // namespace adaptune::uncertainty
