#include "adaptive/mrac.h"

#include <stdexcept>

namespace adaptune::adaptive {

DirectMrac::DirectMrac(std::string name,
                       int model_order,
                       double period,
                       const MracWeights& weights,
                       double sigma1,
                       double sigma2,
                       double L,
                       double Ltilde)
    : Block(std::move(name)), n_(model_order + 2) {
  if (model_order < 1 || n_ > kMaxRegressor) {
    throw std::invalid_argument(
        "controller: the reference model order must be 1.." +
        std::to_string(kMaxRegressor - 2));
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
  DeclareInputPort("y_p");
  DeclareInputPort("y_m");
  DeclareInputPort("x_m", model_order);
  DeclareInputPort("u_m");
  DeclareOutputPort("u_p");
  DeclareOutputPort("e_y");
  DeclareOutputPort("K", 2 * n_);
  DeclareParameter("sigma1", sigma1);
  DeclareParameter("sigma2", sigma2);
  DeclareParameter("L", L);
  DeclareParameter("Ltilde", Ltilde);
  DeclareDiscreteState(Eigen::VectorXd::Zero(2 * n_), period);
}

bool DirectMrac::HasDirectFeedthrough(int /*input_port*/) const { return true; }

void DirectMrac::Gains(const plants::BlockContext& context, Step* s) const {
  const auto& p = context.parameters();
  const double sigma1 = p[0], sigma2 = p[1], L = p[2], Ltilde = p[3];
  const double h = period();
  s->e = context.scalar_input(1) - context.scalar_input(0);
  const auto x_m = context.input(2);
  s->r[0] = s->e;
  for (int i = 1; i < n_ - 1; ++i) s->r[i] = x_m[i - 1];
  s->r[n_ - 1] = context.scalar_input(3);
  const auto xd = context.discrete_state();
  const double a = h * L * s->e, b = h * Ltilde * s->e;
  const double ci = 1.0 / (1.0 + h * sigma1), cp = 1.0 / (1.0 + h * sigma2);
  s->u = 0.0;
  for (int i = 0; i < n_; ++i) {
    s->KI[i] = (xd[i] + a * s->r[i] * T_[i]) * ci;
    s->KP[i] = (xd[n_ + i] + b * s->r[i] * Tbar_[i]) * cp;
    s->u += (s->KI[i] + s->KP[i]) * s->r[i];
  }
}

void DirectMrac::CalcOutputs(const plants::BlockContext& context,
                             Eigen::Ref<Eigen::VectorXd> y) const {
  Step s;
  Gains(context, &s);
  y[0] = s.u;
  y[1] = s.e;
  for (int i = 0; i < n_; ++i) {
    y[2 + i] = s.KI[i];
    y[2 + n_ + i] = s.KP[i];
  }
}

void DirectMrac::CalcOutput(const plants::BlockContext& context,
                            int port,
                            Eigen::Ref<Eigen::VectorXd> y) const {
  Eigen::VectorXd all(2 + 2 * n_);
  CalcOutputs(context, all);
  const int offset[] = {0, 1, 2}, size[] = {1, 1, 2 * n_};
  y = all.segment(offset[port], size[port]);
}

void DirectMrac::CalcUpdate(const plants::BlockContext& context,
                            Eigen::Ref<Eigen::VectorXd> xd_next) const {
  Step s;
  Gains(context, &s);
  for (int i = 0; i < n_; ++i) {
    xd_next[i] = s.KI[i];
    xd_next[n_ + i] = s.KP[i];
  }
}

}  // namespace adaptune::adaptive
