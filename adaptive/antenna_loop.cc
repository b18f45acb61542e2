#include "adaptive/antenna_loop.h"

#include "adaptive/mrac.h"
#include "adaptive/reference_model.h"
#include "plants/primitives.h"

namespace adaptune::adaptive {

AntennaLoop::AntennaLoop(const Region& region, bool open_loop)
    : region_(region), open_loop_(open_loop) {
  ValidateRegion(region_);
  plants::DiagramBuilder builder;
  builder.AddBlock<plants::Constant>("command", region_.reference.command);
  builder.AddBlock<ReferenceModel>("reference", region_.reference.omega,
                                   region_.reference.zeta, region_.reference.y0,
                                   region_.reference.ydot0);
  builder.AddBlock<plants::FlexibleStructure>("antenna", region_.structure);
  builder.Connect("command", "y", "reference", "u_m");
  if (open_loop_) {
    // u_p = 0 held at the controller's rate, so both loops share one sample
    // grid.
    builder.AddBlock<plants::SampledSignal>(
        "zero_input", region_.controller.sample_period, 1,
        [](double, Eigen::Ref<Eigen::VectorXd> y) { y.setZero(); });
    builder.Connect("zero_input", "y", "antenna", "u");
  } else {
    const auto& S = region_.parameters;
    builder.AddBlock<DirectMrac>(
        "controller", 2, region_.controller.sample_period,
        MracWeights{region_.controller.T, region_.controller.Tbar}, S.sigma1,
        S.sigma2, S.L, S.Ltilde);
    builder.Connect("antenna", "y", "controller", "y_p");
    builder.Connect("reference", "y_m", "controller", "y_m");
    builder.Connect("reference", "x_m", "controller", "x_m");
    builder.Connect("command", "y", "controller", "u_m");
    builder.Connect("controller", "u_p", "antenna", "u");
  }
  diagram_ = builder.Build();
  y_p_ = diagram_->Signal("antenna", "y");
  y_m_ = diagram_->Signal("reference", "y_m");
  deflection_ = diagram_->Signal("antenna", "deflection");
  if (!open_loop_) {
    u_p_ = diagram_->Signal("controller", "u_p");
    K_ = diagram_->Signal("controller", "K");
  }
}

plants::SimulatorOptions AntennaLoop::simulator_options() const {
  plants::SimulatorOptions o;
  o.t_final = region_.simulation.horizon;
  plants::FromString(region_.simulation.method, &o.method);
  plants::FromString(region_.simulation.integrator, &o.cvode.method);
  o.cvode.rtol = region_.simulation.rtol;
  o.cvode.atol = region_.simulation.atol;
  o.divergence_limit = region_.simulation.divergence_limit;
  return o;
}

RunResult AntennaLoop::Run(
    const ControllerParameters& S,
    bool record_trace,
    std::optional<plants::SimulationMethod> method) const {
  RunResult result;
  result.params = S;
  plants::Context context = diagram_->CreateDefaultContext();
  if (!open_loop_) {
    for (const auto& name : ControllerParameters::Names()) {
      diagram_->SetParameter(&context, "controller", name, S.Get(name));
    }
  }
  auto options = simulator_options();
  if (method) options.method = *method;

  ErrorHistory history;
  const auto expected =
      static_cast<size_t>(options.t_final / region_.controller.sample_period) +
      2;
  history.t.reserve(expected);
  history.e.reserve(expected);
  history.y_m.reserve(expected);
  history.y_p.reserve(expected);
  const bool closed = !open_loop_;
  auto observer = [&](const plants::Diagram&, const plants::Context& c) {
    const double yp = c.signals[y_p_.offset];
    const double ym = c.signals[y_m_.offset];
    history.t.push_back(c.time);
    history.e.push_back(ym - yp);
    history.y_m.push_back(ym);
    history.y_p.push_back(yp);
    if (record_trace) {
      TraceSample s;
      s.t = c.time;
      s.y_p = yp;
      s.y_m = ym;
      s.e_y = ym - yp;
      s.u_p = closed ? c.signals[u_p_.offset] : 0.0;
      s.deflection = c.signals[deflection_.offset];
      if (closed) s.K = c.signals.segment(K_.offset, K_.size);
      result.trace.push_back(std::move(s));
    }
  };
  result.summary = plants::Simulate(*diagram_, options, &context, observer);
  if (result.summary.ok() && history.t.size() >= 2) {
    history.y_final =
        region_.reference.command;  // unit DC gain of the reference model
    result.metrics = ComputeMetrics(history, region_.performance.settling,
                                    region_.performance.weights);
  }
  return result;
}

}  // namespace adaptune::adaptive
