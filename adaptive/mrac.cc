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
  T_ = Eigen::Map<const Eigen::VectorXd>(weights.T.data(), n_);
  Tbar_ = Eigen::Map<const Eigen::VectorXd>(weights.Tbar.data(), n_);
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

void DirectMrac::Gains(const plants::BlockContext& context,
                       Vec* KI,
                       Vec* KP,
                       Vec* r,
                       double* e) const {
  const auto& p = context.parameters();
  const double sigma1 = p[0], sigma2 = p[1], L = p[2], Ltilde = p[3];
  const double h = period();
  *e = context.scalar_input(1) - context.scalar_input(0);
  r->resize(n_);
  (*r)[0] = *e;
  r->segment(1, n_ - 2) = context.input(2);
  (*r)[n_ - 1] = context.scalar_input(3);
  const auto xd = context.discrete_state();
  *KI = (xd.head(n_) + (h * L * *e) * r->cwiseProduct(T_)) / (1.0 + h * sigma1);
  *KP = (xd.tail(n_) + (h * Ltilde * *e) * r->cwiseProduct(Tbar_)) /
        (1.0 + h * sigma2);
}

void DirectMrac::CalcOutput(const plants::BlockContext& context,
                            int port,
                            Eigen::Ref<Eigen::VectorXd> y) const {
  Vec KI, KP, r;
  double e = 0.0;
  Gains(context, &KI, &KP, &r, &e);
  switch (port) {
    case 0:
      y[0] = (KI + KP).dot(r);
      break;
    case 1:
      y[0] = e;
      break;
    default:
      y.head(n_) = KI;
      y.tail(n_) = KP;
  }
}

void DirectMrac::CalcUpdate(const plants::BlockContext& context,
                            Eigen::Ref<Eigen::VectorXd> xd_next) const {
  Vec KI, KP, r;
  double e = 0.0;
  Gains(context, &KI, &KP, &r, &e);
  xd_next.head(n_) = KI;
  xd_next.tail(n_) = KP;
}

}  // namespace adaptune::adaptive
