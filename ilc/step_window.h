#pragma once
// The secant learner's window of previous steps (ilc/ilc.h): the last mp - 1
// steps that the update direction z^k is kept orthogonal to, as an orthonormal
// basis Q, and R^-1 for the normalised steps W = Q R, which the conditioning
// test reads.

#include <Eigen/Dense>
#include <algorithm>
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
// step costs O(mp * window); so does dropping the oldest once the window is
// full, by Givens rotations that take Q R of the window less its first column
// back to triangular form and carry R^-1 along (the QR downdate of Fletcher
// and of Gill, Golub, Murray and Saunders), so that a repetition stays
// O((mp)^2) however long the learning runs. Only a window holding a step that
// added no direction (dependent on those before it, which the oldest's leaving
// may change) is rebuilt from its steps, as before.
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

  /// Times the basis was rebuilt from the steps (a dependent step in the
  /// window when the oldest dropped out); every other drop was a downdate.
  size_t rebuilds() const { return rebuilds_; }

  void Push(const Eigen::VectorXd& v) {
    if (capacity_ == 0) return;
    if (steps_.size() == capacity_) {
      const bool first_is_column = has_column_.front();
      steps_.pop_front();
      has_column_.pop_front();
      if (first_is_column && std::all_of(has_column_.begin(), has_column_.end(),
                                         [](bool c) { return c; })) {
        DropFirstColumn();
      } else {
        Rebuild();
      }
    }
    steps_.push_back(v);
    Append(v);
  }

 private:
  void Append(const Eigen::VectorXd& v) {
    const Projection along = Project(v);
    has_column_.push_back(along.cosine > 1e-12);
    if (!has_column_.back()) return;  // dependent: adds no direction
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
    Eigen::MatrixXd r_grown = Eigen::MatrixXd::Zero(r + 1, r + 1);
    r_grown.topLeftCorner(r, r) = r_;
    r_grown.col(r).head(r) = b;
    r_grown(r, r) = along.cosine;
    r_ = std::move(r_grown);
    rinv_f2_ = along.amplification * along.amplification;
    basis_.emplace_back(along.z / along.z.norm());
  }

  void Rebuild() {
    ++rebuilds_;
    basis_.clear();
    has_column_.clear();
    rinv_.resize(0, 0);
    r_.resize(0, 0);
    rinv_f2_ = 0.0;
    for (const auto& step : steps_) Append(step);
  }

  // W = Q R less its first column is Q H, H = R without its first column
  // (upper Hessenberg). Rotations J_j in the planes (j, j+1) take H to
  // [R'; 0]; Q J^T's first k - 1 columns are the new basis, and R'^-1 is
  // rows 1.. and columns ..k-2 of R^-1 J^T (since (J R)^-1 [R'; 0] = [0; I]).
  void DropFirstColumn() {
    const auto k = static_cast<long>(basis_.size());
    if (k <= 1) {
      Rebuild();
      return;
    }
    Eigen::MatrixXd H = r_.rightCols(k - 1);
    Eigen::MatrixXd S = rinv_.triangularView<Eigen::Upper>();
    for (long j = 0; j + 1 < k; ++j) {
      const double a = H(j, j), b = H(j + 1, j), h = std::hypot(a, b);
      const double c = h > 0.0 ? a / h : 1.0, s = h > 0.0 ? b / h : 0.0;
      for (long col = j; col < k - 1; ++col) {
        const double top = H(j, col), bottom = H(j + 1, col);
        H(j, col) = c * top + s * bottom;
        H(j + 1, col) = -s * top + c * bottom;
      }
      H(j + 1, j) = 0.0;
      Rotate(&basis_[static_cast<size_t>(j)],
             &basis_[static_cast<size_t>(j + 1)], c, s);
      Eigen::VectorXd left = S.col(j), right = S.col(j + 1);
      Rotate(&left, &right, c, s);
      S.col(j) = left;
      S.col(j + 1) = right;
    }
    basis_.pop_back();
    r_ = H.topRows(k - 1).triangularView<Eigen::Upper>();
    rinv_ = S.block(1, 0, k - 1, k - 1).triangularView<Eigen::Upper>();
    rinv_f2_ = rinv_.squaredNorm();
  }

  // [x, y] <- [c x + s y, -s x + c y]
  static void Rotate(Eigen::VectorXd* x,
                     Eigen::VectorXd* y,
                     double c,
                     double s) {
    const Eigen::VectorXd old = *x;
    *x = c * old + s * *y;
    *y = -s * old + c * *y;
  }

  size_t capacity_;
  int passes_;
  std::deque<Eigen::VectorXd> steps_;
  std::deque<bool> has_column_;  // per step: it added a direction to Q
  std::vector<Eigen::VectorXd> basis_;
  Eigen::MatrixXd r_;     // upper triangular: W = Q R
  Eigen::MatrixXd rinv_;  // upper triangular, one row and column per basis
  double rinv_f2_ = 0.0;  // |R^-1|_F^2
  size_t rebuilds_ = 0;
};

}  // namespace adaptune::ilc
