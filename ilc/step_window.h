#pragma once
// The secant learner's window of previous steps (ilc/ilc.h): the last mp - 1
// steps that the update direction z^k is kept orthogonal to, as an orthonormal
// basis Q, and R^-1 for the normalised steps W = Q R, which the conditioning
// test reads.

#include <Eigen/Dense>
#include <cmath>
#include <deque>
#include <limits>
#include <vector>

namespace adaptune::ilc {

// The window of previous steps that z^k is kept orthogonal to (the last
// mp - 1): an orthonormal basis Q grown by Gram-Schmidt (twice by default:
// one pass loses orthogonality when the steps shrink by orders of magnitude,
// as they do near convergence), and R^-1 for the normalised steps W = Q R.
// |R^-1|_F = |pinv(W)|_F says how well the steps determine the model along
// the directions they span: the model along Q's columns is the measured
// differences times R^-1, so their round-off grows by that factor. Adding a
// step costs O(mp * window); the basis is rebuilt when the oldest step drops
// out.
class StepWindow {
 public:
  struct Projection {
    Eigen::VectorXd z;     // v less its part in the window's span
    double cosine = 1.0;   // |z| / |v| (Barnes' eq. 37 for this z)
    double amplification;  // |R^-1|_F of the window with v added
    Eigen::VectorXd b;     // Q^T v / |v|: v's column of R above the cosine
  };
  StepWindow(size_t capacity, int passes)
      : capacity_(capacity), passes_(passes) {}

  Projection Project(const Eigen::VectorXd& v) const {
    Projection out;
    const double norm = v.norm();
    Eigen::VectorXd& b = out.b;
    b = Eigen::VectorXd::Zero(static_cast<long>(basis_.size()));
    out.z = v;
    for (int pass = 0; pass < passes_; ++pass) {
      for (size_t i = 0; i < basis_.size(); ++i) {
        const double c = basis_[i].dot(out.z);
        out.z -= c * basis_[i];
        b(static_cast<long>(i)) += c;
      }
    }
    if (!(norm > 0.0)) {
      out.cosine = 0.0;
      out.amplification = std::numeric_limits<double>::infinity();
      return out;
    }
    out.cosine = out.z.norm() / norm;
    if (!(out.cosine > 0.0)) {
      out.amplification = std::numeric_limits<double>::infinity();
      return out;
    }
    b /= norm;
    const Eigen::VectorXd column = rinv_.triangularView<Eigen::Upper>() * b;
    out.amplification = std::sqrt(rinv_f2_ + (column.squaredNorm() + 1.0) /
                                                 (out.cosine * out.cosine));
    return out;
  }

  void Push(const Eigen::VectorXd& v) {
    steps_.push_back(v);
    if (steps_.size() <= capacity_) {
      Append(v);
      return;
    }
    steps_.pop_front();
    basis_.clear();
    rinv_.resize(0, 0);
    rinv_f2_ = 0.0;
    for (const auto& step : steps_) Append(step);
  }

 private:
  void Append(const Eigen::VectorXd& v) {
    const Projection along = Project(v);
    if (!(along.cosine > 1e-12)) return;  // dependent: adds no direction
    const auto r = static_cast<long>(basis_.size());
    // The new column of R for v / |v| is (b, cosine), so R^-1 gains the
    // column (-R^-1 b / cosine, 1 / cosine).
    const Eigen::VectorXd& b = along.b;
    Eigen::MatrixXd grown = Eigen::MatrixXd::Zero(r + 1, r + 1);
    grown.topLeftCorner(r, r) = rinv_;
    grown.col(r).head(r) =
        -(rinv_.triangularView<Eigen::Upper>() * b) / along.cosine;
    grown(r, r) = 1.0 / along.cosine;
    rinv_ = std::move(grown);
    rinv_f2_ = along.amplification * along.amplification;
    basis_.emplace_back(along.z / along.z.norm());
  }

  size_t capacity_;
  int passes_;
  std::deque<Eigen::VectorXd> steps_;
  std::vector<Eigen::VectorXd> basis_;
  Eigen::MatrixXd rinv_;  // upper triangular, one row and column per basis
  double rinv_f2_ = 0.0;  // |R^-1|_F^2
};

}  // namespace adaptune::ilc
