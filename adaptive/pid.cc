#include "adaptive/pid.h"

#include <algorithm>
#include <stdexcept>

namespace adaptune::adaptive {

std::vector<std::string> PidParameterNames(int loops) {
  std::vector<std::string> names;
  for (int i = 1; i <= loops; ++i) {
    for (const char* base : {"kp", "ki", "kd"}) {
      std::string name = base;
      if (loops > 1) {
        name += '_';  // += : GCC 12 warns falsely on "_" + string
        name += std::to_string(i);
      }
      names.push_back(name);
    }
  }
  return names;
}

Pid::Pid(std::string name,
         int loops,
         double period,
         const PidSettings& settings,
         const std::vector<double>& gains)
    : Block(std::move(name)), loops_(loops), settings_(settings) {
  if (loops < 1) throw std::invalid_argument("pid: needs at least one loop");
  if (settings_.pairing.empty()) {
    for (int i = 0; i < loops; ++i) settings_.pairing.push_back(i);
  }
  std::vector<int> sorted = settings_.pairing;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < loops; ++i) {
    if (static_cast<int>(sorted.size()) != loops || sorted[i] != i)
      throw std::invalid_argument("pid: pairing must be a permutation");
  }
  if (static_cast<int>(gains.size()) != 3 * loops)
    throw std::invalid_argument("pid: needs kp, ki, kd for every loop");
  DeclareInputPort("y_p", loops);
  DeclareInputPort("y_m", loops);
  DeclareOutputPort("u_p", loops);
  DeclareOutputPort("e_y", loops);
  const auto names = PidParameterNames(loops);
  for (size_t k = 0; k < names.size(); ++k)
    DeclareParameter(names[k], gains[k]);
  DeclareDiscreteState(Eigen::VectorXd::Zero(4 * loops), period);
}

bool Pid::HasDirectFeedthrough(int /*input_port*/) const { return true; }

Pid::Loop Pid::Compute(const double* p,
                       const double* xd,
                       double e,
                       int i) const {
  const double kp = p[3 * i], ki = p[3 * i + 1], kd = p[3 * i + 2];
  const double h = period(), Tf = settings_.derivative_filter;
  const double I_prev = xd[4 * i], D_prev = xd[4 * i + 1];
  Loop l;
  l.e = e;
  const double e_prev = xd[4 * i + 3] != 0.0 ? xd[4 * i + 2] : l.e;
  l.I = I_prev + ki * h * l.e;
  l.D = (Tf * D_prev + kd * (l.e - e_prev)) / (Tf + h);
  l.v = kp * l.e + l.I + l.D;
  l.u = std::min(std::max(l.v, settings_.u_min), settings_.u_max);
  if (l.v < settings_.u_min || l.v > settings_.u_max) l.I = I_prev;
  return l;
}

double Pid::Step(const double* p,
                 const double* xd,
                 const double* y_p,
                 const double* y_m,
                 double* u_p,
                 double* xd_next) const {
  double magnitude = 0.0;
  for (int i = 0; i < loops_; ++i) {
    const Loop l = Compute(p, xd, y_m[i] - y_p[i], i);
    if (u_p != nullptr) u_p[settings_.pairing[i]] = l.u;
    xd_next[4 * i] = l.I;
    xd_next[4 * i + 1] = l.D;
    xd_next[4 * i + 2] = l.e;
    xd_next[4 * i + 3] = 1.0;
    magnitude += (std::abs(l.I) + std::abs(l.D)) + (std::abs(l.e) + 1.0);
  }
  return magnitude;
}

void Pid::CalcOutputs(const plants::BlockContext& context,
                      Eigen::Ref<Eigen::VectorXd> y) const {
  const double* p = context.parameters().data();
  const double* xd = context.discrete_state().data();
  const auto y_p = context.input(0), y_m = context.input(1);
  for (int i = 0; i < loops_; ++i) {
    const Loop l = Compute(p, xd, y_m[i] - y_p[i], i);
    y[settings_.pairing[i]] = l.u;
    y[loops_ + i] = l.e;
  }
}

void Pid::CalcOutput(const plants::BlockContext& context,
                     int port,
                     Eigen::Ref<Eigen::VectorXd> y) const {
  Eigen::VectorXd all(2 * loops_);
  CalcOutputs(context, all);
  y = all.segment(port * loops_, loops_);
}

void Pid::CalcUpdate(const plants::BlockContext& context,
                     Eigen::Ref<Eigen::VectorXd> xd_next) const {
  Step(context.parameters().data(), context.discrete_state().data(),
       context.input(0).data(), context.input(1).data(), nullptr,
       xd_next.data());
}

}  // namespace adaptune::adaptive
