#include "adaptive/fused_loop.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "adaptive/closed_loop.h"
#include "adaptive/dense_product.h"
#include "adaptive/mrac.h"
#include "adaptive/pid.h"
#include "plants/flexible_structure.h"
#include "plants/primitives.h"

namespace adaptune::adaptive {

namespace {

std::vector<int> Range(int from, int count) {
  std::vector<int> v(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) v[static_cast<size_t>(i)] = from + i;
  return v;
}

bool AllFinite(const double* v, size_t n) {
  bool finite = true;
  for (size_t i = 0; i < n; ++i) finite = finite && std::isfinite(v[i]);
  return finite;
}

}  // namespace

FusedLoop::FusedLoop(const Region& region,
                     const plants::Diagram& diagram,
                     const InputChannels& plant_inputs,
                     const Eigen::MatrixXd& D,
                     const InputChannels& direct,
                     const plants::SimulatorOptions& options,
                     std::shared_ptr<const LoopSignals> signals)
    : controller_(&diagram.block(diagram.BlockIndex("controller"))),
      plant_inputs_(plant_inputs),
      direct_(direct),
      signals_(std::move(signals)) {
  mrac_ = dynamic_cast<const DirectMrac*>(controller_);
  pid_ = dynamic_cast<const Pid*>(controller_);
  const Eigen::VectorXd& p0 = controller_->default_parameters();
  params0_.assign(p0.data(), p0.data() + p0.size());
  discrete_size_ =
      static_cast<int>(controller_->default_discrete_state().size());
  q_ = region.plant.outputs();
  m_ = region.plant.inputs();

  const plants::Block& plant = diagram.block(diagram.BlockIndex("plant"));
  const plants::Block& reference =
      diagram.block(diagram.BlockIndex("reference"));
  plants::LinearModel pm, rm;
  plant.GetLinearModel(plant.default_parameters(), &pm);
  reference.GetLinearModel(reference.default_parameters(), &rm);
  n_ = static_cast<int>(pm.A.rows());
  C_ = pm.C.topRows(q_);  // a modal plant's second row: its deflection
  modal_ = dynamic_cast<const plants::FlexibleStructure*>(&plant);
  plant_params_.assign(
      plant.default_parameters().data(),
      plant.default_parameters().data() + plant.default_parameters().size());
  x0_.assign(plant.default_continuous_state().data(),
             plant.default_continuous_state().data() + n_);
  D_ = D;

  int longest = 0;
  std::vector<bool> registered(static_cast<size_t>(m_), false);
  for (const InputChannels* c : {&plant_inputs_, &direct_}) {
    for (size_t e = 0; e < c->delays.size(); ++e) {
      longest = std::max(longest, c->delays[e]);
      if (c->delays[e] > 0)
        registered[static_cast<size_t>(c->columns[e])] = true;
    }
  }
  ring_ = longest + 1;
  for (int j = 0; j < m_; ++j) {
    if (registered[static_cast<size_t>(j)]) registered_.push_back(j);
  }

  // The simulator's sample grid (plants/simulator.cc) from t = 0.
  h_ = region.controller.sample_period;
  t_final_ = options.t_final;
  intervals_ = std::max(0L, static_cast<long>(std::ceil(t_final_ / h_ - 1e-9)));
  last_h_ = t_final_ - (intervals_ - 1) * h_;
  measure_from_ = region.performance.measure_from - 1e-9;
  limit_ = options.divergence_limit;

  // The signals the step reads: the plant's channels, then the command.
  const int channels = static_cast<int>(plant_inputs_.columns.size());
  dense_ = n_ > 4 && plants::StateGroups(pm.A).size() == 1;
  if (dense_) {
    // One product a sample gives the next sensed output and the next state:
    // [0; y; x] <- [0 0; C Ad C Bd; Ad Bd] [x; w], over h and over the last
    // interval, with rows of zeros first to the kernel's multiple of four.
    // The buffer is [0; y; x; w]: the product reads its [x; w] and writes the
    // other's [0; y; x], below which the next w goes. w's columns come last,
    // so that the product's passes over x can run while the controller is
    // still computing w (a tenth of the MRAC's sample, BENCHMARKS.md).
    const Eigen::MatrixXd& C = C_;
    dense_rows_ = DenseProductRows(n_ + q_);
    auto stacked = [&](double interval) {
      const plants::DiscretizedModel d =
          plants::DiscretizeZeroOrderHold(pm, interval);
      Eigen::MatrixXd M = Eigen::MatrixXd::Zero(dense_rows_, n_ + channels);
      M.bottomRows(q_ + n_) << C * d.Ad, C * d.Bd, d.Ad, d.Bd;
      return std::vector<double>(M.data(), M.data() + M.size());
    };
    dense_full_ = stacked(h_);
    // As the simulator: a last interval within 1e-12 h of h is a full one.
    dense_last_ =
        std::abs(last_h_ - h_) > 1e-12 * h_ ? stacked(last_h_) : dense_full_;
  } else {
    plan_.Add(pm, h_, last_h_, 0, Range(0, channels));
  }

  // The reference model's run depends on nothing S sets: stepped here once,
  // by the same plan and operations as each run would, and read back by each.
  const auto& ref = region.reference;
  std::vector<double> u_m(static_cast<size_t>(q_));
  plants::ExactPlan reference_plan;
  reference_plan.Add(rm, h_, last_h_, 0, Range(0, q_));
  const Eigen::VectorXd& r0 = reference.default_continuous_state();
  std::vector<double> x_m(r0.data(), r0.data() + r0.size());
  std::vector<double> work(reference_plan.work_size());
  reference_states_ = static_cast<int>(r0.size());
  const size_t stride = static_cast<size_t>(reference_states_ + q_);
  reference_run_.resize(static_cast<size_t>(intervals_ + 1) * stride);
  reference_magnitude_.resize(static_cast<size_t>(intervals_));
  for (long k = 0;; ++k) {
    const double t = TimeAt(k);
    for (int i = 0; i < q_; ++i) {
      u_m[static_cast<size_t>(i)] = signals_ && signals_->command
                                        ? signals_->command(t)
                                        : ref.CommandAt(t, i);
    }
    double* row = reference_run_.data() + static_cast<size_t>(k) * stride;
    std::copy(x_m.begin(), x_m.end(), row);
    std::copy(u_m.begin(), u_m.end(), row + reference_states_);
    if (k >= intervals_) break;
    reference_magnitude_[static_cast<size_t>(k)] = reference_plan.Step(
        k + 1 == intervals_, x_m.data(), row + reference_states_, work.data());
  }
}

double FusedLoop::Delayed(const double* registers,
                          const double* u,
                          long k,
                          int column,
                          int delay) const {
  if (delay == 0) return u[column];
  if (k < delay) return 0.0;  // the input before t = 0
  return registers[((k - delay) % ring_) * m_ + column];
}

plants::SimulatorSummary FusedLoop::Run(
    const ControllerParameters& S, std::vector<ErrorHistory>* history) const {
  std::vector<double> p = params0_;
  for (const auto& name : S.names())
    p[static_cast<size_t>(controller_->ParameterIndex(name))] = S.Get(name);

  plants::SimulatorSummary summary;
  summary.method = plants::SimulationMethod::kExactZoh;
  const int channels = static_cast<int>(plant_inputs_.columns.size());
  const int direct = static_cast<int>(direct_.columns.size());
  // x: the plant's states (the group path's; the dense path keeps them in z).
  // signals: the plant's channels.
  std::vector<double> x = dense_ ? std::vector<double>() : x0_;
  std::vector<double> signals(static_cast<size_t>(channels));
  std::vector<double> work(plan_.work_size());
  std::vector<double> registers(static_cast<size_t>(ring_ * m_), 0.0);
  std::vector<double> discrete(2 * static_cast<size_t>(discrete_size_), 0.0);
  double* xd = discrete.data();  // the sample before's
  double* xd_next = xd + discrete_size_;
  std::vector<double> y_p(static_cast<size_t>(q_)), y_m(y_p), e(y_p),
      u(static_cast<size_t>(m_), 0.0);
  // This sample's reference state and command, from the reference's run.
  const auto states_m = static_cast<size_t>(reference_states_);
  const size_t stride = states_m + static_cast<size_t>(q_);
  const double* x_m = reference_run_.data();
  const double* u_m = x_m + states_m;
  // The dense path's two buffers [rows of zeros; y; x; w].
  const size_t width = static_cast<size_t>(channels + dense_rows_);
  const int y_at = dense_ ? dense_rows_ - n_ - q_ : 0;  // after the zeros
  const int x_at = y_at + q_, w_at = x_at + n_;
  std::vector<double> dense(dense_ ? 2 * width : 0);
  double* z = dense.data();
  double* z_next = dense_ ? z + width : nullptr;  // (no offset on null)
  double* w = dense_ ? z + w_at : signals.data();
  if (dense_) {
    std::copy(x0_.begin(), x0_.begin() + n_, z + x_at);
    Eigen::Map<Eigen::VectorXd>(z + y_at, q_).noalias() =
        C_ * Eigen::Map<const Eigen::VectorXd>(z + x_at, n_);
  }
  Eigen::VectorXd v(direct), dv(q_);  // the direct term's inputs, D v
  const double* plant_state = dense_ ? z + x_at : x.data();

  // The signals from outside the loop, as the diagram's blocks give them
  // (the command is in the reference's run).
  static const std::function<double(double)> kNoSignal;
  static const std::function<double(long, double)> kNoNoise;
  const auto& actuator = signals_ ? signals_->actuator : kNoSignal;
  const auto& sensor = signals_ ? signals_->sensor : kNoNoise;

  // Samples before measure_from are not recorded.
  long first = 0;
  while (first <= intervals_ && !(TimeAt(first) >= measure_from_)) ++first;
  // A finished run writes all `recorded` entries of each vector, so vectors
  // of that size already (a run before on this thread) are not filled first;
  // a run that stops early leaves the rest as it was (and has no metrics).
  const size_t recorded = static_cast<size_t>(intervals_ + 1 - first);
  for (auto& h : *history) {
    for (auto* v : {&h.t, &h.e, &h.y_m, &h.y_p}) v->resize(recorded);
  }

  for (long k = 0;; ++k) {
    const double t = TimeAt(k);
    // This sample's outputs: y_p = C x (the dense product gave it with the
    // state; a modal plant by its own formula), then the direct term.
    if (dense_) {
      for (int i = 0; i < q_; ++i) y_p[static_cast<size_t>(i)] = z[y_at + i];
    } else if (modal_ != nullptr) {
      y_p[0] = modal_->Sensed(plant_params_.data(), plant_state);
    } else {
      Eigen::Map<Eigen::VectorXd>(y_p.data(), q_).noalias() =
          C_ * Eigen::Map<const Eigen::VectorXd>(plant_state, n_);
    }
    if (direct > 0) {
      for (int f = 0; f < direct; ++f) {
        v[f] = Delayed(registers.data(), u.data(), k, direct_.columns[f],
                       direct_.delays[f]);
      }
      dv.noalias() = D_ * v;
      for (int i = 0; i < q_; ++i) y_p[static_cast<size_t>(i)] += dv[i];
    }
    for (int i = 0; i < q_; ++i) y_m[static_cast<size_t>(i)] = x_m[2 * i];
    if (sensor) y_p[0] += sensor(std::lround(t / h_), t);
    if (k >= first) {
      const auto at = static_cast<size_t>(k - first);
      for (int i = 0; i < q_; ++i) {
        auto& h = (*history)[static_cast<size_t>(i)];
        const double ym = y_m[static_cast<size_t>(i)],
                     yp = y_p[static_cast<size_t>(i)];
        h.t[at] = t;
        h.e[at] = ym - yp;
        h.y_m[at] = ym;
        h.y_p[at] = yp;
      }
    }
    ++summary.sample_hits;
    summary.t_end = t;
    if (k >= intervals_) {
      summary.termination = plants::Termination::kFinished;
      summary.message = "reached t_final";
      break;
    }

    // The controller, then what the delays hold.
    // The controller's bound on its new state, from its registers: read back,
    // the state would wait on the stores just made (a sixth of the sample).
    const double magnitude =
        mrac_ != nullptr ? mrac_->Step(p.data(), y_p.data(), y_m.data(), x_m,
                                       u_m, xd, xd_next, u.data(), e.data())
                         : pid_->Step(p.data(), xd, y_p.data(), y_m.data(),
                                      u.data(), xd_next);
    std::swap(xd, xd_next);
    bool discrete_ok = magnitude <= limit_ ||
                       plants::EveryEntryWithinLimit(
                           xd, static_cast<size_t>(discrete_size_), limit_);
    if (actuator) u[0] += actuator(t);  // u is the plant's input from here
    double* slot = registers.data() + (k % ring_) * m_;
    for (int j : registered_) {
      slot[j] = u[static_cast<size_t>(j)];
      discrete_ok = discrete_ok && std::abs(slot[j]) <= limit_;
    }
    for (int c = 0; c < channels; ++c) {
      w[c] = Delayed(registers.data(), u.data(), k, plant_inputs_.columns[c],
                     plant_inputs_.delays[c]);
    }

    // One interval on (the reference's was taken in advance).
    const bool last = k + 1 == intervals_;
    double continuous =
        plan_.Step(last, x.data(), signals.data(), work.data()) +
        reference_magnitude_[static_cast<size_t>(k)];
    x_m += stride;
    u_m += stride;
    if (dense_) {
      DenseProduct(last ? dense_last_.data() : dense_full_.data(), dense_rows_,
                   n_ + channels, z + x_at, z_next);
      std::swap(z, z_next);
      w = z + w_at;
      plant_state = z + x_at;
      continuous += plants::MagnitudeSum(plant_state, static_cast<size_t>(n_));
    }
    ++summary.steps;
    const double t_next = TimeAt(k + 1);
    const bool continuous_ok =
        continuous <= limit_ ||
        (plants::WithinLimit(x.data(), x.size(), limit_) &&
         plants::WithinLimit(plant_state, static_cast<size_t>(n_), limit_) &&
         plants::WithinLimit(x_m, states_m, limit_));
    if (!continuous_ok || !discrete_ok) {
      bool finite = AllFinite(x.data(), x.size()) &&
                    AllFinite(plant_state, static_cast<size_t>(n_)) &&
                    AllFinite(x_m, states_m) &&
                    AllFinite(xd, static_cast<size_t>(discrete_size_));
      for (int j : registered_) finite = finite && std::isfinite(slot[j]);
      summary.termination = plants::Termination::kDiverged;
      summary.t_end = t_next;
      char at[32];
      std::snprintf(at, sizeof(at), "%g s", t_next);
      summary.message =
          std::string(finite ? "a state exceeded the divergence limit at t = "
                             : "a state became NaN or infinite at t = ") +
          at;
      break;
    }
  }
  return summary;
}

}  // namespace adaptune::adaptive
