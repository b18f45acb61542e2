#include "adaptive/mrac.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace adaptune::adaptive {

DirectMrac::DirectMrac(std::string name,
                       int model_order,
                       double period,
                       const MracWeights& weights,
                       double sigma1,
                       double sigma2,
                       double L,
                       double Ltilde)
    : DirectMrac(std::move(name),
                 1,
                 model_order,
                 period,
                 weights,
                 sigma1,
                 sigma2,
                 L,
                 Ltilde) {}

DirectMrac::DirectMrac(std::string name,
                       int outputs,
                       int model_order,
                       double period,
                       const MracWeights& weights,
                       double sigma1,
                       double sigma2,
                       double L,
                       double Ltilde)
    : Block(std::move(name)), q_(outputs), n_(outputs * (model_order + 2)) {
  if (q_ < 1 || q_ > kMaxOutputs)
    throw std::invalid_argument("controller: the MRAC takes 1.." +
                                std::to_string(kMaxOutputs) + " outputs");
  if (model_order < 1 || n_ > kMaxRegressor) {
    throw std::invalid_argument(
        "controller: the reference model order must be 1.." +
        std::to_string(kMaxRegressor / q_ - 2));
  }
  if (static_cast<int>(weights.T.size()) != n_ ||
      static_cast<int>(weights.Tbar.size()) != n_) {
    throw std::invalid_argument("controller: T and Tbar need " +
                                std::to_string(n_) + " diagonal entries");
  }
  for (int i = 0; i < n_; ++i) {
    T_[i] = weights.T[i];
    Tbar_[i] = weights.Tbar[i];
  }
  DeclareInputPort("y_p", q_);
  DeclareInputPort("y_m", q_);
  DeclareInputPort("x_m", q_ * model_order);
  DeclareInputPort("u_m", q_);
  DeclareOutputPort("u_p", q_);
  DeclareOutputPort("e_y", q_);
  DeclareOutputPort("K", 2 * q_ * n_);
  DeclareParameter("sigma1", sigma1);
  DeclareParameter("sigma2", sigma2);
  DeclareParameter("L", L);
  DeclareParameter("Ltilde", Ltilde);
  DeclareDiscreteState(Eigen::VectorXd::Zero(2 * q_ * n_), period);
}

bool DirectMrac::HasDirectFeedthrough(int /*input_port*/) const { return true; }

namespace {

// The law's sample for Q outputs known at compile time (N = 4 Q: a
// second-order reference model per output), or, for Q = 0, q and n at run
// time: one body, so every size does the same operations in the same order.
// Returns the sum of the new gains' magnitudes (DirectMrac::Step).
template <int Q>
double Law(int q,
           int n,
           const double* T,
           const double* Tbar,
           double h,
           const double* p,
           const double* y_p,
           const double* y_m,
           const double* x_m,
           const double* u_m,
           const double* __restrict K_old,
           double* __restrict K,
           double* u_p,
           double* e_y) {
  if constexpr (Q > 0) {
    q = Q;
    n = 4 * Q;
  }
  const double sigma1 = p[0], sigma2 = p[1], L = p[2], Ltilde = p[3];
  // r~ = [e_y; x_m; u_m]
  double r[DirectMrac::kMaxRegressor], e[DirectMrac::kMaxOutputs];
  int k = 0;
  for (int i = 0; i < q; ++i) r[k++] = e[i] = y_m[i] - y_p[i];
  for (int i = 0; i < n - 2 * q; ++i) r[k++] = x_m[i];
  for (int i = 0; i < q; ++i) r[k++] = u_m[i];
  const double* KI_old = K_old;
  const double* KP_old = KI_old + q * n;
  double* KI = K;
  double* KP = KI + q * n;
  const double ci = 1.0 / (1.0 + h * sigma1), cp = 1.0 / (1.0 + h * sigma2);
  if constexpr (Q == 2) {
    // Both outputs' rows in one pass: the same operations in the same order
    // for each (the same numbers to the bit), the two sums for u side by
    // side rather than one after the other.
    const double a0 = h * L * e[0], b0 = h * Ltilde * e[0];
    const double a1 = h * L * e[1], b1 = h * Ltilde * e[1];
    double u0 = 0.0, u1 = 0.0;
    double m0 = 0.0, m1 = 0.0;  // the gains' magnitudes
    for (int j = 0; j < n; ++j) {
      const double ki0 = (KI_old[j] + a0 * r[j] * T[j]) * ci;
      const double kp0 = (KP_old[j] + b0 * r[j] * Tbar[j]) * cp;
      const double ki1 = (KI_old[n + j] + a1 * r[j] * T[j]) * ci;
      const double kp1 = (KP_old[n + j] + b1 * r[j] * Tbar[j]) * cp;
      KI[j] = ki0;
      KP[j] = kp0;
      KI[n + j] = ki1;
      KP[n + j] = kp1;
      u0 += (ki0 + kp0) * r[j];
      u1 += (ki1 + kp1) * r[j];
      m0 += std::abs(ki0) + std::abs(kp0);
      m1 += std::abs(ki1) + std::abs(kp1);
    }
    u_p[0] = u0;
    u_p[1] = u1;
    e_y[0] = e[0];
    e_y[1] = e[1];
    return m0 + m1;
  }
  double m0 = 0.0, m1 = 0.0;  // the gains' magnitudes
  for (int i = 0; i < q; ++i) {
    const double a = h * L * e[i], b = h * Ltilde * e[i];
    double u = 0.0;
    for (int j = 0; j < n; ++j) {
      const double ki = (KI_old[j] + a * r[j] * T[j]) * ci;
      const double kp = (KP_old[j] + b * r[j] * Tbar[j]) * cp;
      KI[j] = ki;
      KP[j] = kp;
      u += (ki + kp) * r[j];
      m0 += std::abs(ki);
      m1 += std::abs(kp);
    }
    KI_old += n;
    KP_old += n;
    KI += n;
    KP += n;
    u_p[i] = u;
    e_y[i] = e[i];
  }
  return m0 + m1;
}

}  // namespace

double DirectMrac::Step(const double* p,
                        const double* y_p,
                        const double* y_m,
                        const double* x_m,
                        const double* u_m,
                        const double* K_old,
                        double* K,
                        double* u_p,
                        double* e_y) const {
  const double h = period();
  if (n_ == 4 * q_ && q_ == 1) {
    return Law<1>(q_, n_, T_, Tbar_, h, p, y_p, y_m, x_m, u_m, K_old, K, u_p,
                  e_y);
  } else if (n_ == 4 * q_ && q_ == 2) {
    return Law<2>(q_, n_, T_, Tbar_, h, p, y_p, y_m, x_m, u_m, K_old, K, u_p,
                  e_y);
  } else {
    return Law<0>(q_, n_, T_, Tbar_, h, p, y_p, y_m, x_m, u_m, K_old, K, u_p,
                  e_y);
  }
}

void DirectMrac::CalcOutputs(const plants::BlockContext& context,
                             Eigen::Ref<Eigen::VectorXd> y) const {
  // y = [u_p; e_y; K]
  Step(context.parameters().data(), context.input(0).data(),
       context.input(1).data(), context.input(2).data(),
       context.input(3).data(), context.discrete_state().data(),
       y.data() + 2 * q_, y.data(), y.data() + q_);
}

void DirectMrac::CalcOutput(const plants::BlockContext& context,
                            int port,
                            Eigen::Ref<Eigen::VectorXd> y) const {
  Eigen::VectorXd all(2 * q_ + 2 * q_ * n_);
  CalcOutputs(context, all);
  const int offset[] = {0, q_, 2 * q_}, size[] = {q_, q_, 2 * q_ * n_};
  y = all.segment(offset[port], size[port]);
}

void DirectMrac::CalcUpdate(const plants::BlockContext& context,
                            Eigen::Ref<Eigen::VectorXd> xd_next) const {
  xd_next = context.output(2);
}

}  // namespace adaptune::adaptive
