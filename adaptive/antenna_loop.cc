#include "adaptive/antenna_loop.h"

#include <cmath>

#include "adaptive/mrac.h"
#include "adaptive/reference_model.h"
#include "plants/primitives.h"

namespace adaptune::adaptive {

AntennaLoop::AntennaLoop(const Region& region,
                         bool open_loop,
                         std::shared_ptr<const LoopSignals> signals)
    : region_(region), open_loop_(open_loop), signals_(std::move(signals)) {
  ValidateRegion(region_);
  const double h = region_.controller.sample_period;
  if (!signals_ &&
      (region_.disturbance != "none" || region_.reference.alternate > 0.0)) {
    // The region's own disturbance and command.
    auto own = std::make_shared<LoopSignals>();
    const ReferenceSettings reference = region_.reference;
    const Disturbance d = DisturbanceOf(region_);
    own->command = [reference](double t) { return reference.CommandAt(t); };
    own->actuator = [d](double t) { return d.Actuator(t); };
    own->sensor = [d](long k, double t) { return d.Sensor(k, t); };
    signals_ = std::move(own);
  }
  plants::DiagramBuilder builder;
  if (signals_) {
    const auto s = signals_;
    builder.AddBlock<plants::SampledSignal>(
        "command", h, 1,
        [s](double t, Eigen::Ref<Eigen::VectorXd> y) { y[0] = s->command(t); });
  } else {
    builder.AddBlock<plants::Constant>("command", region_.reference.command);
  }
  builder.AddBlock<ReferenceModel>("reference", region_.reference.omega,
                                   region_.reference.zeta, region_.reference.y0,
                                   region_.reference.ydot0);
  builder.AddBlock<plants::FlexibleStructure>("antenna", region_.structure);
  builder.Connect("command", "y", "reference", "u_m");

  // Where the control enters the structure, and where the sensed output comes
  // from: straight through, or through the disturbance sums.
  std::string actuator_block = "antenna", actuator_port = "u";
  std::string sensed_block = "antenna";
  if (signals_) {
    const auto s = signals_;
    builder.AddBlock<plants::SampledSignal>(
        "force_disturbance", h, 1,
        [s](double t, Eigen::Ref<Eigen::VectorXd> y) {
          y[0] = s->actuator(t);
        });
    builder.AddBlock<plants::Sum>("actuator", "++");
    builder.Connect("actuator", "y", "antenna", "u");
    builder.Connect("force_disturbance", "y", "actuator", "in1");
    actuator_block = "actuator";
    actuator_port = "in0";
    builder.AddBlock<plants::SampledSignal>(
        "sensor_noise", h, 1, [s, h](double t, Eigen::Ref<Eigen::VectorXd> y) {
          y[0] = s->sensor(std::lround(t / h), t);
        });
    builder.AddBlock<plants::Sum>("sensor", "++");
    builder.Connect("antenna", "y", "sensor", "in0");
    builder.Connect("sensor_noise", "y", "sensor", "in1");
    sensed_block = "sensor";
  }
  if (open_loop_) {
    // u_p = 0 held at the controller's rate, so both loops share one sample
    // grid.
    builder.AddBlock<plants::SampledSignal>(
        "zero_input", h, 1,
        [](double, Eigen::Ref<Eigen::VectorXd> y) { y.setZero(); });
    builder.Connect("zero_input", "y", actuator_block, actuator_port);
  } else {
    const auto& S = region_.parameters;
    builder.AddBlock<DirectMrac>(
        "controller", 2, h,
        MracWeights{region_.controller.T, region_.controller.Tbar}, S.sigma1,
        S.sigma2, S.L, S.Ltilde);
    builder.Connect(sensed_block, "y", "controller", "y_p");
    builder.Connect("reference", "y_m", "controller", "y_m");
    builder.Connect("reference", "x_m", "controller", "x_m");
    builder.Connect("command", "y", "controller", "u_m");
    builder.Connect("controller", "u_p", actuator_block, actuator_port);
  }
  diagram_ = builder.Build();
  y_p_ = diagram_->Signal(sensed_block, "y");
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

plants::Context AntennaLoop::Start(const ControllerParameters& S) const {
  plants::Context context = diagram_->CreateDefaultContext();
  if (!open_loop_) {
    for (const auto& name : ControllerParameters::Names())
      diagram_->SetParameter(&context, "controller", name, S.Get(name));
  }
  return context;
}

void AntennaLoop::SetParameter(plants::Context* context,
                               const std::string& name,
                               double value) const {
  ControllerParameters{}.Get(name);  // throws for an unknown name
  if (!open_loop_) diagram_->SetParameter(context, "controller", name, value);
}

plants::SimulatorSummary AntennaLoop::Advance(
    plants::Context* context,
    double t_end,
    const std::function<void(const TraceSample&)>& sample) const {
  auto options = simulator_options();
  options.t_final = t_end;
  const bool closed = !open_loop_;
  auto observer = [&](const plants::Diagram&, const plants::Context& c) {
    TraceSample s;
    s.t = c.time;
    s.y_p = c.signals[y_p_.offset];
    s.y_m = c.signals[y_m_.offset];
    s.e_y = s.y_m - s.y_p;
    s.u_p = closed ? c.signals[u_p_.offset] : 0.0;
    s.deflection = c.signals[deflection_.offset];
    if (closed) s.K = c.signals.segment(K_.offset, K_.size);
    sample(s);
  };
  return plants::Simulate(*diagram_, options, context, observer);
}

RunResult AntennaLoop::Run(
    const ControllerParameters& S,
    bool record_trace,
    std::optional<plants::SimulationMethod> method) const {
  RunResult result;
  result.params = S;
  plants::Context context = Start(S);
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
  const double measure_from = region_.performance.measure_from - 1e-9;
  auto observer = [&](const plants::Diagram&, const plants::Context& c) {
    const double yp = c.signals[y_p_.offset];
    const double ym = c.signals[y_m_.offset];
    if (c.time >= measure_from) {
      history.t.push_back(c.time);
      history.e.push_back(ym - yp);
      history.y_m.push_back(ym);
      history.y_p.push_back(yp);
    }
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
    // The reference model has unit DC gain: it settles on the last command.
    history.y_final = region_.reference.CommandAt(
        options.t_final - 0.5 * region_.controller.sample_period);
    result.metrics = ComputeMetrics(history, region_.performance.settling,
                                    region_.performance.weights);
  }
  return result;
}

}  // namespace adaptune::adaptive
