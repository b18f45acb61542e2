#include "ilc/ilc.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "ilc/step_window.h"
#include "plants/diagram.h"
#include "plants/mechanical.h"
#include "plants/primitives.h"
#include "plants/simulator.h"

namespace adaptune::ilc {

bool IlcOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (method != "secant" && method != "p-type" && method != "inverse" &&
      method != "direct-search" && method != "bfgs-fd" && method != "powell" &&
      method != "rosenbrock" && method != "era")
    return fail(
        "method must be secant, p-type, inverse, direct-search, bfgs-fd, "
        "powell, rosenbrock or era, got " +
        method);
  if (!(probe > 0.0)) return fail("the probe must be > 0");
  if (max_repetitions < 1) return fail("the repetition limit must be >= 1");
  if (!(tolerance >= 0.0)) return fail("tol must be >= 0");
  if (!(rho >= 0.0 && rho < 1.0)) return fail("rho must be in [0, 1)");
  if (!(small_step > 0.0)) return fail("the small step must be > 0");
  if (!(condition_limit >= 0.0))
    return fail("the condition limit must be >= 0 (0: no test)");
  if (!std::isfinite(gain)) return fail("the gain must be finite");
  if (update != "rank-one" && update != "direct")
    return fail("update must be rank-one or direct, got " + update);
  return true;
}

Eigen::MatrixXd IdentifyToeplitz(const Eigen::VectorXd& v,
                                 const Eigen::VectorXd& de,
                                 int outputs) {
  const auto p = v.size();
  const int q = outputs;
  if (q < 1 || de.size() != q * p)
    throw std::invalid_argument("ilc: the step and the change differ in steps");
  if (!(std::abs(v(0)) > 1e-8 * v.norm()))
    throw std::invalid_argument(
        "ilc: the first step does not move the first input, so it cannot "
        "identify P^0");
  Eigen::MatrixXd H(q, p);  // Markov parameters, one column per lag
  for (Eigen::Index t = 0; t < p; ++t) {
    Eigen::VectorXd acc = de.segment(t * q, q);
    for (Eigen::Index i = 0; i < t; ++i) acc -= H.col(i) * v(t - i);
    H.col(t) = acc / v(0);
  }
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(q * p, p);
  for (Eigen::Index t = 0; t < p; ++t)
    for (Eigen::Index j = 0; j <= t; ++j)
      P.block(t * q, j, q, 1) = H.col(t - j);
  return P;
}

SelfTuningStart SelfTuningRepetition(const Repetition& repeat,
                                     const Eigen::MatrixXd& y_desired,
                                     double b1_guess,
                                     double covariance) {
  const auto p = y_desired.rows();
  if (y_desired.cols() != 1)
    throw std::invalid_argument(
        "ilc: the self-tuning start is for one output (and one input)");
  if (!(b1_guess != 0.0) || !std::isfinite(b1_guess) || !(covariance > 0.0))
    throw std::invalid_argument(
        "ilc: the self-tuning start needs a nonzero b1 guess and a positive "
        "covariance");
  Eigen::Vector4d theta(0.0, 0.0, b1_guess, 0.0);
  Eigen::Matrix4d cov = covariance * Eigen::Matrix4d::Identity();
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(p, 1);
  // y(t) for t = 0 .. p (y(0) = 0: the task starts at rest).
  Eigen::VectorXd y = Eigen::VectorXd::Zero(p + 1);
  auto regressor = [&](Eigen::Index t) {  // for y(t + 1)
    return Eigen::Vector4d(y(t), t > 0 ? y(t - 1) : 0.0, u(t, 0),
                           t > 0 ? u(t - 1, 0) : 0.0);
  };
  // u(t): the input that makes the estimated model's y(t + 1) the desired
  // one (u(t) is still 0 in its regressor).
  auto choose = [&](Eigen::Index t) {
    if (!(std::abs(theta(2)) > 1e-12))
      throw std::runtime_error(
          "ilc: the self-tuning regulator's estimate of b1 vanished at step " +
          std::to_string(t));
    u(t, 0) = (y_desired(t, 0) - regressor(t).dot(theta)) / theta(2);
    if (!std::isfinite(u(t, 0)))
      throw std::runtime_error(
          "ilc: the self-tuning regulator's input is not finite at step " +
          std::to_string(t));
  };
  choose(0);
  for (Eigen::Index t = 1; t <= p; ++t) {
    // The plant's output at t h, from the inputs chosen so far (causal: the
    // later rows, still zero, do not reach it).
    y(t) = repeat(u)(t - 1, 0);
    const Eigen::Vector4d phi = regressor(t - 1);
    const Eigen::Vector4d k = cov * phi / (1.0 + phi.dot(cov * phi));
    theta += k * (y(t) - phi.dot(theta));
    cov -= k * phi.transpose() * cov;
    if (t < p) choose(t);
  }
  // Markov parameters of (b1 q^-1 + b2 q^-2) / (1 - a1 q^-1 - a2 q^-2).
  Eigen::VectorXd markov(p);
  for (Eigen::Index i = 0; i < p; ++i) {
    double m = i == 0 ? theta(2) : (i == 1 ? theta(3) : 0.0);
    if (i >= 1) m += theta(0) * markov(i - 1);
    if (i >= 2) m += theta(1) * markov(i - 2);
    markov(i) = m;
  }
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(p, p);
  for (Eigen::Index i = 0; i < p; ++i)
    for (Eigen::Index j = 0; j <= i; ++j) P(i, j) = markov(i - j);
  return {u, P, theta};
}

Eigen::VectorXd Lift(const Eigen::MatrixXd& history) {
  Eigen::VectorXd v(history.size());
  for (Eigen::Index t = 0; t < history.rows(); ++t)
    v.segment(t * history.cols(), history.cols()) = history.row(t).transpose();
  return v;
}

Eigen::MatrixXd Unlift(const Eigen::VectorXd& lifted, int columns) {
  const auto rows = lifted.size() / columns;
  Eigen::MatrixXd m(rows, columns);
  for (Eigen::Index t = 0; t < rows; ++t)
    m.row(t) = lifted.segment(t * columns, columns).transpose();
  return m;
}

std::string ToString(StepKind kind) {
  switch (kind) {
    case StepKind::kInitial:
      return "initial";
    case StepKind::kLearned:
      return "learned";
    case StepKind::kBarnes:
      return "barnes";
    case StepKind::kConditioning:
      return "conditioning";
    case StepKind::kNoUpdate:
      return "no-update";
  }
  return "learned";
}

bool Replaced(StepKind kind) {
  return kind == StepKind::kBarnes || kind == StepKind::kConditioning;
}

namespace {

void Record(IlcResult* r, double sse, StepKind kind) {
  r->sse.push_back(sse);
  r->steps.push_back(kind);
}

Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& P) {
  return P.completeOrthogonalDecomposition().pseudoInverse();
}

}  // namespace

namespace {

// The rivals that minimise the SSE directly, one repetition per evaluation of
// f(u) = |e(u)|^2 (Beigi et al. section 3). Every evaluation is a repetition
// and is counted; the search stops at the tolerance or the limit.
class Counted {
 public:
  Counted(const Repetition& repeat,
          const Eigen::VectorXd& yd,
          int m,
          const IlcOptions& o,
          IlcResult* r)
      : repeat_(repeat), yd_(yd), m_(m), o_(o), r_(r) {}
  // f at the lifted input v; false when the run must stop (limit, converged,
  // or the repetition failed).
  bool Eval(const Eigen::VectorXd& v, double* f) {
    if (Done()) return false;
    Eigen::VectorXd e;
    try {
      e = Lift(repeat_(Unlift(v, m_))) - yd_;
    } catch (const std::runtime_error& failure) {
      r_->message = "repetition " + std::to_string(r_->sse.size()) +
                    " failed: " + failure.what();
      r_->failed = true;
      return false;
    }
    *f = e.squaredNorm();
    Record(r_, *f, r_->sse.empty() ? StepKind::kInitial : StepKind::kLearned);
    if (*f < best_) {
      best_ = *f;
      r_->u = Unlift(v, m_);
    }
    if (r_->converged_at < 0 && *f <= o_.tolerance * r_->sse[0])
      r_->converged_at = static_cast<int>(r_->sse.size()) - 1;
    return true;
  }
  bool Done() const {
    return r_->failed || r_->converged_at >= 0 ||
           static_cast<int>(r_->sse.size()) > o_.max_repetitions;
  }

 private:
  const Repetition& repeat_;
  const Eigen::VectorXd& yd_;
  int m_;
  const IlcOptions& o_;
  IlcResult* r_;
  double best_ = std::numeric_limits<double>::infinity();
};

// Along direction d from x (f(x) = fx), the line search of section 3.2: a
// step of s; if f fell, a second step of s further on, otherwise one of s the
// other way; then the vertex of the parabola through the three points (exact
// for the quadratic SSE of a linear plant). The best point is kept. Three
// evaluations at most.
bool ParabolicLine(Counted* c,
                   Eigen::VectorXd* x,
                   double* fx,
                   const Eigen::VectorXd& d,
                   double s) {
  const Eigen::VectorXd x0 = *x;
  const double f0 = *fx;
  double t_best = 0.0, f_best = f0;
  auto keep = [&](bool more) {
    *x = x0 + t_best * d;
    *fx = f_best;
    return more;
  };
  double f1 = 0.0, f2 = 0.0, fv = 0.0;
  if (!c->Eval(x0 + s * d, &f1)) return keep(false);
  if (f1 < f_best) t_best = s, f_best = f1;
  const double t2 = f1 < f0 ? 2.0 * s : -s;
  if (!c->Eval(x0 + t2 * d, &f2)) return keep(false);
  if (f2 < f_best) t_best = t2, f_best = f2;
  // The parabola through (0, f0), (s, f1), (t2, f2) in Newton's form, f(t) =
  // f0 + d01 t + second t (t - s); its vertex is a minimum if second > 0.
  const double d01 = (f1 - f0) / s, d12 = (f2 - f1) / (t2 - s);
  const double second = (d12 - d01) / t2;
  if (second > 0.0) {
    const double t = 0.5 * s - 0.5 * d01 / second;
    if (!c->Eval(x0 + t * d, &fv)) return keep(false);
    if (fv < f_best) t_best = t, f_best = fv;
  }
  return keep(true);
}

void RunSearch(const Repetition& repeat,
               const Eigen::VectorXd& yd,
               int m,
               const IlcOptions& o,
               IlcResult* r) {
  Counted c(repeat, yd, m, o, r);
  Eigen::VectorXd x = Lift(r->u);
  double fx = 0.0;
  if (!c.Eval(x, &fx)) return;
  const auto n = x.size();
  double step = 0.1;  // the first probe: 0.1 in the input's units
  if (o.method == "direct-search") {
    // Cyclic coordinate search with the parabolic line search (section 3.2).
    while (!c.Done()) {
      const double before = fx;
      for (Eigen::Index i = 0; i < n && !c.Done(); ++i)
        ParabolicLine(&c, &x, &fx, Eigen::VectorXd::Unit(n, i), step);
      if (fx >= before) step *= 0.1;
    }
    return;
  }
  if (o.method == "powell") {
    // Powell's direction set: line searches along n directions, then along
    // the net move of the cycle, which replaces the direction that gave the
    // largest decrease (Powell's safeguard against a dependent set).
    std::vector<Eigen::VectorXd> dirs;
    for (Eigen::Index i = 0; i < n; ++i)
      dirs.push_back(Eigen::VectorXd::Unit(n, i));
    while (!c.Done()) {
      const Eigen::VectorXd start = x;
      const double f_start = fx;
      double largest = 0.0;
      size_t largest_at = 0;
      for (size_t i = 0; i < dirs.size() && !c.Done(); ++i) {
        const double before = fx;
        ParabolicLine(&c, &x, &fx, dirs[i], step);
        if (before - fx > largest) largest = before - fx, largest_at = i;
      }
      const Eigen::VectorXd move = x - start;
      if (!(move.norm() > 0.0)) {
        step *= 0.1;
        continue;
      }
      dirs.erase(dirs.begin() + static_cast<long>(largest_at));
      dirs.push_back(move / move.norm());
      ParabolicLine(&c, &x, &fx, dirs.back(), std::max(move.norm(), 1e-12));
      if (!(fx < f_start)) step *= 0.1;
    }
    return;
  }
  if (o.method == "rosenbrock") {
    // Rosenbrock's rotating coordinates (section 3.3): line searches along n
    // orthonormal directions; after a cycle that moved x by lambda_i along
    // d_i, Gram-Schmidt (twice) on A_i = sum_(j >= i) lambda_j d_j gives the
    // next set, its first along the cycle's net move. The directions that did
    // not move come last and keep A_i = d_i (Palmer's ordering), so the set
    // stays a basis.
    std::vector<Eigen::VectorXd> dirs;
    for (Eigen::Index i = 0; i < n; ++i)
      dirs.push_back(Eigen::VectorXd::Unit(n, i));
    while (!c.Done()) {
      const double f_start = fx;
      std::vector<double> lambda(static_cast<size_t>(n), 0.0);
      for (size_t i = 0; i < dirs.size() && !c.Done(); ++i) {
        const Eigen::VectorXd before = x;
        ParabolicLine(&c, &x, &fx, dirs[i], step);
        lambda[i] = (x - before).dot(dirs[i]);
      }
      if (!(fx < f_start)) {
        step *= 0.1;
        continue;
      }
      std::vector<size_t> order;
      for (size_t i = 0; i < dirs.size(); ++i)
        if (lambda[i] != 0.0) order.push_back(i);
      for (size_t i = 0; i < dirs.size(); ++i)
        if (lambda[i] == 0.0) order.push_back(i);
      std::vector<Eigen::VectorXd> A(dirs.size());
      Eigen::VectorXd tail = Eigen::VectorXd::Zero(n);
      for (size_t i = order.size(); i-- > 0;) {
        const size_t j = order[i];
        tail += lambda[j] * dirs[j];
        A[i] = lambda[j] != 0.0 ? tail : dirs[j];
      }
      std::vector<Eigen::VectorXd> turned;
      for (size_t i = 0; i < A.size(); ++i) {
        Eigen::VectorXd q = A[i];
        for (int pass = 0; pass < 2; ++pass)
          for (const auto& b : turned) q -= b.dot(q) * b;
        if (!(q.norm() > 1e-12 * A[i].norm())) {  // round-off: keep d_i
          q = dirs[order[i]];
          for (int pass = 0; pass < 2; ++pass)
            for (const auto& b : turned) q -= b.dot(q) * b;
        }
        turned.push_back(q / q.norm());
      }
      dirs = std::move(turned);
    }
    return;
  }
  // BFGS with a forward-difference gradient (n repetitions per gradient).
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(n, n);
  auto gradient = [&](const Eigen::VectorXd& at, double f_at,
                      Eigen::VectorXd* g) {
    g->resize(n);
    const double h = 1e-6 * (1.0 + at.norm());
    for (Eigen::Index i = 0; i < n; ++i) {
      double fi = 0.0;
      if (!c.Eval(at + h * Eigen::VectorXd::Unit(n, i), &fi)) return false;
      (*g)(i) = (fi - f_at) / h;
    }
    return true;
  };
  Eigen::VectorXd g;
  if (!gradient(x, fx, &g)) return;
  while (!c.Done()) {
    Eigen::VectorXd d = -H * g;
    if (!(d.norm() > 0.0)) break;
    const Eigen::VectorXd x_old = x, g_old = g;
    if (!ParabolicLine(&c, &x, &fx, d / d.norm(), step)) return;
    step = std::max((x - x_old).norm(), 1e-12);
    if (!gradient(x, fx, &g)) return;
    const Eigen::VectorXd sk = x - x_old, yk = g - g_old;
    const double sy = sk.dot(yk);
    if (sy > 1e-300) {  // the BFGS update of the inverse Hessian
      const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
      H = (I - sk * yk.transpose() / sy) * H * (I - yk * sk.transpose() / sy) +
          sk * sk.transpose() / sy;
    }
  }
}

// The lifted model of a time-invariant plant identified from one impulse
// repetition per input (Markov parameters Y_k = C A^(k-1) B by differences),
// realised by the Eigensystem Realization Algorithm (Ho-Kalman): Hankel
// matrices H0 = [Y_(i+j+1)], H1 = [Y_(i+j+2)], H0 = U S V^T truncated to the
// order n of the singular values above 1e-9 x the largest, A = S^-1/2 U^T H1 V
// S^-1/2, B = the first m columns of S^1/2 V^T, C = the first q rows of U
// S^1/2; then P = the lower block-triangular Toeplitz matrix of C A^(k-1) B.
Eigen::MatrixXd EraModel(const std::vector<Eigen::MatrixXd>& markov,
                         int m,
                         int q,
                         int* order) {
  const int p = static_cast<int>(markov.size());
  const int blocks = std::max(1, (p - 1) / 2);
  Eigen::MatrixXd H0(q * blocks, m * blocks), H1(q * blocks, m * blocks);
  for (int i = 0; i < blocks; ++i) {
    for (int j = 0; j < blocks; ++j) {
      H0.block(i * q, j * m, q, m) = markov[i + j];
      H1.block(i * q, j * m, q, m) =
          i + j + 1 < p ? markov[i + j + 1] : Eigen::MatrixXd::Zero(q, m);
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(
      H0, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& sv = svd.singularValues();
  int n = 0;
  while (n < sv.size() && sv(n) > 1e-9 * sv(0)) ++n;
  if (order) *order = n;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(q * p, m * p);
  if (n == 0) return P;
  const Eigen::VectorXd root = sv.head(n).cwiseSqrt();
  const Eigen::MatrixXd Un = svd.matrixU().leftCols(n),
                        Vn = svd.matrixV().leftCols(n);
  const Eigen::MatrixXd A = root.cwiseInverse().asDiagonal() *
                            (Un.transpose() * H1 * Vn) *
                            root.cwiseInverse().asDiagonal();
  const Eigen::MatrixXd B = (root.asDiagonal() * Vn.transpose()).leftCols(m);
  const Eigen::MatrixXd C = (Un * root.asDiagonal()).topRows(q);
  Eigen::MatrixXd AkB = B;  // A^(k-1) B
  for (int k = 0; k < p; ++k) {
    const Eigen::MatrixXd Y = C * AkB;
    for (int t = k; t < p; ++t) P.block(t * q, (t - k) * m, q, m) = Y;
    AkB = A * AkB;
  }
  return P;
}

// A run whose last repetition tracks worse than the initial input says so.
void NoteDivergence(IlcResult* r) {
  if (r->sse.size() < 2 || !(r->sse.back() > r->sse.front())) return;
  r->diverged = true;
  char text[160];
  std::snprintf(text, sizeof(text),
                "diverged: the last repetition's SSE is %.3g times the "
                "initial input's; ",
                r->sse.back() / r->sse.front());
  r->message = text + r->message;
}

}  // namespace

IlcResult RunIlc(const Repetition& repeat,
                 const Eigen::MatrixXd& y_desired,
                 const Eigen::MatrixXd& u0,
                 const Eigen::MatrixXd& P0,
                 const IlcOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ilc: " + why);
  const int m = static_cast<int>(u0.cols()),
            q = static_cast<int>(y_desired.cols());
  const auto p = u0.rows();
  if (y_desired.rows() != p)
    throw std::invalid_argument("ilc: u0 and y_D differ in steps");
  if (P0.rows() != q * p || P0.cols() != m * p)
    throw std::invalid_argument("ilc: P0 must be qp x mp");
  IlcResult r;
  r.u = u0;
  r.P = P0;
  const Eigen::VectorXd yd = Lift(y_desired);
  if (options.method == "direct-search" || options.method == "bfgs-fd" ||
      options.method == "powell" || options.method == "rosenbrock") {
    RunSearch(repeat, yd, m, options, &r);
    if (!r.failed) {
      r.message = r.converged_at >= 0 ? "converged at repetition " +
                                            std::to_string(r.converged_at)
                                      : "the repetition limit was reached";
    }
    NoteDivergence(&r);
    return r;
  }
  if (options.method == "era") {
    // Identify P (m impulse repetitions), then the model-inverse law with it.
    Eigen::VectorXd e0;
    try {
      e0 = Lift(repeat(r.u)) - yd;
    } catch (const std::runtime_error& failure) {
      r.message = std::string("repetition 0 failed: ") + failure.what();
      r.failed = true;
      return r;
    }
    Record(&r, e0.squaredNorm(), StepKind::kInitial);
    std::vector<Eigen::MatrixXd> markov(p, Eigen::MatrixXd::Zero(q, m));
    const double probe = options.probe * (1.0 + Lift(r.u).norm());
    for (int i = 0; i < m; ++i) {
      Eigen::MatrixXd u = r.u;
      u(0, i) += probe;
      Eigen::VectorXd ei;
      try {
        ei = Lift(repeat(u)) - yd;
      } catch (const std::runtime_error& failure) {
        r.message = "repetition " + std::to_string(i + 1) +
                    " failed: " + failure.what();
        r.failed = true;
        return r;
      }
      Record(&r, ei.squaredNorm(), StepKind::kLearned);
      for (Eigen::Index t = 0; t < p; ++t)
        markov[t].col(i) = (ei - e0).segment(t * q, q) / probe;
    }
    int order = 0;
    IlcOptions inverse = options;
    inverse.method = "inverse";
    inverse.max_repetitions = std::max(1, options.max_repetitions - m);
    const Eigen::MatrixXd P = EraModel(markov, m, q, &order);
    IlcResult rest = RunIlc(repeat, y_desired, r.u, P, inverse);
    // Repetition 0 is shared; the identification repetitions come between.
    for (size_t k = 1; k < rest.sse.size(); ++k) {
      Record(&r, rest.sse[k], rest.steps[k]);
    }
    r.u = rest.u;
    r.P = P;
    r.failed = rest.failed;
    r.converged_at = -1;
    for (size_t k = 0; k < r.sse.size(); ++k) {
      if (r.sse[k] <= options.tolerance * r.sse[0]) {
        r.converged_at = static_cast<int>(k);
        break;
      }
    }
    r.message =
        "ERA order " + std::to_string(order) + "; " +
        (rest.failed ? rest.message
         : r.converged_at >= 0
             ? "converged at repetition " + std::to_string(r.converged_at)
             : std::string("the repetition limit was reached"));
    r.diverged = rest.diverged;  // rest's message says so
    return r;
  }
  Eigen::VectorXd e = Lift(repeat(r.u)) - yd;
  Record(&r, e.squaredNorm(), StepKind::kInitial);
  const double sse0 = r.sse[0];
  if (sse0 == 0.0) {
    r.converged_at = 0;
    r.message = "the initial input already tracks exactly";
    return r;
  }
  if (options.identify_p0 && options.method == "secant" && m != 1)
    throw std::invalid_argument(
        "ilc: P^0 identified from the first repetition needs one input");
  const Eigen::MatrixXd P0_pinv = PseudoInverse(P0);
  const auto n = static_cast<size_t>(m * p);  // at most mp independent steps
  StepWindow window(n - 1, options.reorthogonalise ? 2 : 1);
  size_t updates = 0;  // secant updates made: the pairs the model satisfies
  std::string note;    // said before why the learning stopped
  // The inverse of P^k kept by Sherman-Morrison rank-one updates (O((mp)^2))
  // when P is square and invertible; otherwise, or when an update is near
  // singular, the pseudo-inverse is computed afresh (O((mp)^3)).
  const bool square = P0.rows() == P0.cols();
  bool have_inverse = false;
  Eigen::MatrixXd inverse;
  auto refresh = [&]() {
    if (square) {
      Eigen::FullPivLU<Eigen::MatrixXd> lu(r.P);
      have_inverse = lu.isInvertible();
      if (have_inverse) inverse = lu.inverse();
    }
  };
  if (options.method == "secant" && options.update == "rank-one") refresh();
  for (int k = 0; k < options.max_repetitions; ++k) {
    if (r.sse.back() <= options.tolerance * sse0) {
      r.converged_at = k;
      break;
    }
    Eigen::VectorXd v;
    Eigen::VectorXd z;
    StepKind kind = StepKind::kLearned;
    if (options.method == "p-type") {
      // u(t) += -gain e(t + 1): the output of step t is y at t + 1.
      if (q != m)
        throw std::invalid_argument(
            "ilc: p-type needs as many outputs as inputs");
      v = -options.gain * e;
    } else if (options.method == "inverse") {
      v = -P0_pinv * e;
    } else {
      v = have_inverse ? Eigen::VectorXd(-inverse * e)
                       : Eigen::VectorXd(-PseudoInverse(r.P) * e);
      const StepWindow::Projection along = window.Project(v);
      z = along.z;
      const bool barnes = options.rho > 0.0 && !(along.cosine > options.rho);
      const bool ill = options.condition_limit > 0.0 &&
                       !(along.amplification <= options.condition_limit);
      if ((barnes || ill) && updates >= n &&
          r.steps.back() != StepKind::kNoUpdate) {
        // The model satisfies mp secant pairs of independent steps: for a
        // linear plant it is the plant, and its step is exact wherever it
        // points (eqs. 24-32: the final step is a combination of the earlier
        // ones, not of the window's last mp - 1). Apply it; learn nothing from
        // it, since z^k barely overlaps it. If it does not converge, the next
        // step is tested again and replaced.
        kind = StepKind::kNoUpdate;
      } else if (barnes || ill) {
        // Barnes' test failed: a small step along the update direction z^k
        // (the paper's rule). The window would be ill conditioned: a step
        // along z^k large enough for the model to learn that direction to
        // about the accuracy the rejected step offered, and sized by the
        // model so the error does not jump. A fresh direction when v lies in
        // the span of the window.
        if (!(z.norm() > 0.0)) {
          for (Eigen::Index i = 0; i < v.size() && !(z.norm() > 0.0); ++i)
            z = window.Project(Eigen::VectorXd::Unit(v.size(), i)).z;
        }
        kind = barnes ? StepKind::kBarnes : StepKind::kConditioning;
        const double small = options.small_step * (1.0 + Lift(r.u).norm());
        const double own = z.norm();  // the rejected step's part along z^k
        z /= own;
        if (barnes) {
          v = small * z;
        } else {
          // The model's best step along z^k (the minimum of the predicted
          // SSE), at least the small step and at most the rejected step.
          const Eigen::VectorXd Pz = r.P * z;
          const double best =
              Pz.squaredNorm() > 0.0 ? -Pz.dot(e) / Pz.squaredNorm() : small;
          const double size =
              std::clamp(std::max(std::abs(best), own), small, v.norm());
          v = (best < 0.0 ? -size : size) * z;
        }
      }
    }
    const Eigen::MatrixXd u_next = r.u + Unlift(v, m);
    Eigen::VectorXd e_next;
    try {
      e_next = Lift(repeat(u_next)) - yd;
    } catch (const std::runtime_error& failure) {
      // A repetition that fails (the plant ran away, the rig refused) ends the
      // learning cleanly with the last good input.
      r.message =
          "repetition " + std::to_string(k + 1) + " failed: " + failure.what();
      r.failed = true;
      NoteDivergence(&r);
      return r;
    }
    bool identified = false;
    if (options.method == "secant" && options.identify_p0 && k == 0) {
      // P^1: the time-invariant model that fits the first step exactly.
      try {
        r.P = IdentifyToeplitz(v, e_next - e, q);
        identified = true;
        ++updates;
        if (options.update == "rank-one") refresh();
      } catch (const std::invalid_argument& why) {
        note = std::string(why.what()) + "; the secant update instead; ";
      }
    }
    if (options.method == "secant" && kind != StepKind::kNoUpdate) {
      const double zv = z.dot(v);
      if (identified) {
        // The window records the step; P already satisfies its pair.
      } else if (zv != 0.0) {
        const Eigen::VectorXd a = (e_next - e - r.P * v) / zv;
        r.P += a * z.transpose();
        if (have_inverse) {
          const Eigen::VectorXd Ia = inverse * a;
          const Eigen::RowVectorXd zI = z.transpose() * inverse;
          const double denominator = 1.0 + zI.dot(a);
          if (std::abs(denominator) > 1e-10) {
            inverse -= Ia * zI / denominator;
          } else {
            refresh();
          }
        }
        ++updates;
      }
      window.Push(v);
    }
    r.u = u_next;
    e = e_next;
    Record(&r, e.squaredNorm(), kind);
  }
  if (r.converged_at < 0 && r.sse.back() <= options.tolerance * sse0)
    r.converged_at = static_cast<int>(r.sse.size()) - 1;
  r.message = note + (r.converged_at >= 0 ? "converged at repetition " +
                                                std::to_string(r.converged_at)
                                          : "the repetition limit was reached");
  NoteDivergence(&r);
  return r;
}

Eigen::MatrixXd IdentityModel(int steps,
                              int outputs,
                              int inputs,
                              double scale) {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(outputs * steps, inputs * steps);
  for (int t = 0; t < steps; ++t)
    for (int j = 0; j < std::min(outputs, inputs); ++j)
      P(t * outputs + j, t * inputs + j) = scale;
  return P;
}

Repetition PlantRepetition(const std::string& plant,
                           int steps,
                           double horizon) {
  plants::MechanicalPlantKind kind;
  if (!plants::FromString(plant, &kind))
    throw std::invalid_argument("unknown plant '" + plant +
                                "' (linear-msd, nonlinear-msd or pendulum)");
  if (steps < 1 || !(horizon > 0.0))
    throw std::invalid_argument("ilc: steps >= 1 and horizon > 0 needed");
  const double h = horizon / steps;
  return [kind, steps, h](const Eigen::MatrixXd& u) {
    auto input = std::make_shared<Eigen::MatrixXd>(u);
    plants::DiagramBuilder b;
    b.AddBlock<plants::SampledSignal>(
        "input", h, 1,
        [input, h, steps](double t, Eigen::Ref<Eigen::VectorXd> y) {
          const long k = std::min<long>(std::lround(t / h), steps - 1);
          y[0] = (*input)(k, 0);
        });
    b.AddBlock<plants::MechanicalPlant>("plant", kind);
    b.Connect("input", "y", "plant", "T");
    const auto diagram = b.Build();
    const auto alpha = diagram->Signal("plant", "alpha");
    plants::Context context = diagram->CreateDefaultContext();
    plants::SimulatorOptions o;
    o.t_final = steps * h;
    o.cvode.rtol = 1e-12;
    o.cvode.atol = 1e-14;
    Eigen::MatrixXd y(steps, 1);
    long hit = 0;
    const auto summary =
        plants::Simulate(*diagram, o, &context,
                         [&](const plants::Diagram&, const plants::Context& c) {
                           if (hit >= 1 && hit <= steps)
                             y(hit - 1, 0) = c.signals[alpha.offset];
                           ++hit;
                         });
    if (!summary.ok())
      throw std::runtime_error("the repetition failed: " + summary.message);
    return y;
  };
}

Eigen::MatrixXd DefaultTrajectory(int steps, double horizon) {
  Eigen::MatrixXd y(steps, 1);
  for (int t = 1; t <= steps; ++t)
    y(t - 1, 0) = 1.0 - std::cos(std::numbers::pi * t / steps);
  (void)horizon;  // the shape is in units of the horizon
  return y;
}

Eigen::MatrixXd LinearMsdModel(int steps, double horizon) {
  const auto repeat = PlantRepetition("linear-msd", steps, horizon);
  // The response to a unit input over step 0 gives the Markov parameters;
  // the plant is time invariant, so the matrix is Toeplitz.
  Eigen::MatrixXd unit = Eigen::MatrixXd::Zero(steps, 1);
  unit(0, 0) = 1.0;
  const Eigen::MatrixXd markov = repeat(unit);
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(steps, steps);
  for (int i = 0; i < steps; ++i)
    for (int j = 0; j <= i; ++j) P(i, j) = markov(i - j, 0);
  return P;
}

Trajectory ParseTrajectoryCsv(const std::string& text,
                              const std::string& source) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    throw std::invalid_argument(source + ":" + std::to_string(line_no) + ": " +
                                what);
  };
  std::vector<std::vector<double>> rows;
  size_t columns = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line_no == 1) {
      columns =
          static_cast<size_t>(std::count(line.begin(), line.end(), ',')) + 1;
      if (columns < 2)
        fail("the header needs t and at least one output column");
      continue;
    }
    if (line.empty()) continue;
    std::vector<double> row;
    std::istringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) {
      char* end = nullptr;
      const double x = std::strtod(cell.c_str(), &end);
      while (end && *end == ' ') ++end;
      if (cell.empty() || (end && *end != '\0') || !std::isfinite(x))
        fail("not a finite number: '" + cell + "'");
      row.push_back(x);
    }
    if (row.size() != columns)
      fail("expected " + std::to_string(columns) + " values, got " +
           std::to_string(row.size()));
    rows.push_back(std::move(row));
  }
  if (line_no == 0) fail("empty file: expected a header row");
  if (rows.empty()) fail("no steps after the header");
  Trajectory tr;
  tr.h = rows[0][0];
  if (!(tr.h > 0.0)) {
    line_no = 2;
    fail("the first step's time must be h > 0 (rows are t = h, 2h, ..., p h)");
  }
  tr.y.resize(static_cast<Eigen::Index>(rows.size()),
              static_cast<Eigen::Index>(columns - 1));
  for (size_t k = 0; k < rows.size(); ++k) {
    if (std::abs(rows[k][0] - tr.h * static_cast<double>(k + 1)) >
        1e-6 * tr.h) {
      line_no = static_cast<int>(k) + 2;
      fail("time " + std::to_string(rows[k][0]) + " is not step " +
           std::to_string(k + 1) +
           " x h = " + std::to_string(tr.h * static_cast<double>(k + 1)));
    }
    for (size_t i = 1; i < columns; ++i)
      tr.y(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(i - 1)) =
          rows[k][i];
  }
  return tr;
}

Trajectory LoadTrajectoryCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw std::invalid_argument(path + ": cannot read the trajectory file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseTrajectoryCsv(buffer.str(), path);
}

}  // namespace adaptune::ilc
