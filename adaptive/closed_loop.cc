#include "adaptive/closed_loop.h"

#include <algorithm>
#include <cmath>

#include "adaptive/mrac.h"
#include "adaptive/pid.h"
#include "adaptive/reference_model.h"
#include "plants/linear_plants.h"
#include "plants/primitives.h"

namespace adaptune::adaptive {

namespace {

bool AllZero(const Eigen::MatrixXd& m) { return (m.array() == 0.0).all(); }

std::vector<double> PerOutput(const std::vector<double>& v, int q) {
  std::vector<double> out;
  for (int i = 0; i < q; ++i) out.push_back(ReferenceSettings::Of(v, i));
  return out;
}

}  // namespace

ClosedLoop::ClosedLoop(const Region& region,
                       bool open_loop,
                       std::shared_ptr<const LoopSignals> signals,
                       int delay_history)
    : region_(region), open_loop_(open_loop), signals_(std::move(signals)) {
  ValidateRegion(region_);
  const double h = region_.controller.sample_period;
  const int q = region_.plant.outputs(), m = region_.plant.inputs();
  const auto& ref = region_.reference;
  if (!signals_ && (region_.disturbance != "none")) {
    // The region's own disturbance (its command stays the region's).
    auto own = std::make_shared<LoopSignals>();
    const Disturbance d = DisturbanceOf(region_);
    own->actuator = [d](double t) { return d.Actuator(t); };
    own->sensor = [d](long k, double t) { return d.Sensor(k, t); };
    signals_ = std::move(own);
  }
  plants::DiagramBuilder builder;
  bool uniform_constant = ref.schedule.empty() && !(ref.alternate > 0.0);
  for (int i = 1; i < q && uniform_constant; ++i)
    uniform_constant = ReferenceSettings::Of(ref.command, i) ==
                       ReferenceSettings::Of(ref.command, 0);
  if (signals_ && signals_->command) {
    const auto sig = signals_;
    builder.AddBlock<plants::SampledSignal>(
        "command", h, q, [sig](double t, Eigen::Ref<Eigen::VectorXd> y) {
          y.setConstant(sig->command(t));
        });
  } else if (uniform_constant) {
    builder.AddBlock<plants::Constant>(
        "command", ReferenceSettings::Of(ref.command, 0), q);
  } else {
    const ReferenceSettings reference = ref;
    builder.AddBlock<plants::SampledSignal>(
        "command", h, q,
        [reference, q](double t, Eigen::Ref<Eigen::VectorXd> y) {
          for (int i = 0; i < q; ++i) y[i] = reference.CommandAt(t, i);
        });
  }
  builder.AddBlock<ReferenceModel>("reference", PerOutput(ref.omega, q),
                                   PerOutput(ref.zeta, q), PerOutput(ref.y0, q),
                                   PerOutput(ref.ydot0, q));
  builder.Connect("command", "y", "reference", "u_m");

  // The plant, and where its sampled output comes from.
  const auto& plant = region_.plant;
  std::string output_block = "plant", output_port = "y";
  std::string input_block = "plant", input_port = "u";
  // The direct term D reaches the sampled output one sample late, through
  // its own delay line (linear_plants.h).
  auto add_direct = [&](const Eigen::MatrixXd& D, std::vector<int> columns,
                        std::vector<int> delays) {
    builder.AddBlock<plants::DelayBank>("direct_delay", m, std::move(columns),
                                        std::move(delays), h, delay_history);
    plants::LinearModel direct{Eigen::MatrixXd(0, 0),
                               Eigen::MatrixXd(0, D.cols()),
                               Eigen::MatrixXd(D.rows(), 0), D};
    builder.AddBlock<plants::LinearSystem>("direct", direct,
                                           Eigen::VectorXd(0));
    builder.AddBlock<plants::Sum>("output", "++", q);
    builder.Connect("direct_delay", "v", "direct", "u");
    builder.Connect("plant", "y", "output", "in0");
    builder.Connect("direct", "y", "output", "in1");
    output_block = "output";
  };
  std::vector<std::pair<std::string, std::string>> plant_inputs;  // fed by u
  // The same plant for the fused loop: its channels, its direct term.
  InputChannels channels, direct_channels;
  Eigen::MatrixXd direct_term;
  if (plant.kind == "modal") {
    builder.AddBlock<plants::FlexibleStructure>("plant", plant.modal);
    plant_inputs.emplace_back("plant", "u");
    channels = {{0}, {0}};
  } else if (plant.kind == "state-space") {
    const int n = plant.states();
    plants::LinearModel lm = plant.Model();
    const Eigen::MatrixXd D = lm.D;
    lm.D.setZero();
    Eigen::VectorXd x0 = Eigen::VectorXd::Zero(n);
    for (int i = 0; i < n && i < static_cast<int>(plant.x0.size()); ++i)
      x0[i] = plant.x0[static_cast<size_t>(i)];
    builder.AddBlock<plants::LinearSystem>("plant", lm, x0);
    plant_inputs.emplace_back("plant", "u");
    for (int j = 0; j < m; ++j) {
      channels.columns.push_back(j);
      channels.delays.push_back(0);
    }
    if (!AllZero(D)) {
      std::vector<int> columns, delays;
      for (int j = 0; j < m; ++j) {
        columns.push_back(j);
        delays.push_back(1);
      }
      direct_channels = {columns, delays};
      direct_term = D;
      add_direct(D, columns, delays);
      plant_inputs.emplace_back("direct_delay", "u");
    }
  } else {  // transfer-function
    std::vector<int> columns, delays;
    for (const auto& e : plant.TransferEntries()) {
      columns.push_back(e.col - 1);
      delays.push_back(static_cast<int>(std::lround(e.delay / h)));
    }
    plants::LinearModel lm = plant.Model();
    const Eigen::MatrixXd D = lm.D;
    lm.D.setZero();
    builder.AddBlock<plants::LinearSystem>("plant", lm,
                                           Eigen::VectorXd::Zero(lm.A.rows()));
    // Every entry has an input of its own: u_col, delayed by its dead time.
    builder.AddBlock<plants::DelayBank>("delay", m, columns, delays, h,
                                        delay_history);
    builder.Connect("delay", "v", "plant", "u");
    plant_inputs.emplace_back("delay", "u");
    channels = {columns, delays};
    if (!AllZero(D)) {
      // With a dead time of a sample or more the direct term is already
      // late enough: only entries without one are a sample late.
      std::vector<int> late = delays;
      for (int& d : late) d = std::max(d, 1);
      direct_channels = {columns, late};
      direct_term = D;
      add_direct(D, columns, late);
      plant_inputs.emplace_back("direct_delay", "u");
    }
  }
  // The control fans out to every block that takes the plant's input.
  if (plant_inputs.size() == 1) {
    input_block = plant_inputs[0].first;
    input_port = plant_inputs[0].second;
  } else {
    builder.AddBlock<plants::Gain>("input", 1.0, m);
    for (const auto& [block, port] : plant_inputs)
      builder.Connect("input", "y", block, port);
    input_block = "input";
    input_port = "u";
  }

  // Where the control enters, and where the sensed output comes from:
  // straight through, or through the disturbance sums.
  std::string actuator_block = input_block, actuator_port = input_port;
  std::string sensed_block = output_block, sensed_port = output_port;
  if (signals_ && (signals_->actuator || signals_->sensor)) {
    const auto sig = signals_;
    builder.AddBlock<plants::SampledSignal>(
        "force_disturbance", h, m,
        [sig](double t, Eigen::Ref<Eigen::VectorXd> y) {
          y.setZero();
          if (sig->actuator) y[0] = sig->actuator(t);
        });
    builder.AddBlock<plants::Sum>("actuator", "++", m);
    builder.Connect("actuator", "y", input_block, input_port);
    builder.Connect("force_disturbance", "y", "actuator", "in1");
    actuator_block = "actuator";
    actuator_port = "in0";
    builder.AddBlock<plants::SampledSignal>(
        "sensor_noise", h, q,
        [sig, h](double t, Eigen::Ref<Eigen::VectorXd> y) {
          y.setZero();
          if (sig->sensor) y[0] = sig->sensor(std::lround(t / h), t);
        });
    builder.AddBlock<plants::Sum>("sensor", "++", q);
    builder.Connect(output_block, output_port, "sensor", "in0");
    builder.Connect("sensor_noise", "y", "sensor", "in1");
    sensed_block = "sensor";
    sensed_port = "y";
  }
  if (open_loop_) {
    // u_p = 0 held at the controller's rate, so both loops share one sample
    // grid.
    builder.AddBlock<plants::SampledSignal>(
        "zero_input", h, m,
        [](double, Eigen::Ref<Eigen::VectorXd> y) { y.setZero(); });
    builder.Connect("zero_input", "y", actuator_block, actuator_port);
  } else {
    const auto& S = region_.parameters;
    if (region_.controller.kind == "mrac") {
      builder.AddBlock<DirectMrac>(
          "controller", q, 2, h,
          MracWeights{region_.controller.T, region_.controller.Tbar},
          S.Get("sigma1"), S.Get("sigma2"), S.Get("L"), S.Get("Ltilde"));
      builder.Connect("reference", "x_m", "controller", "x_m");
      builder.Connect("command", "y", "controller", "u_m");
      has_gains_ = true;
    } else {
      PidSettings settings;
      settings.derivative_filter = region_.controller.derivative_filter;
      settings.u_min = region_.controller.u_min;
      settings.u_max = region_.controller.u_max;
      for (double p : region_.controller.pairing)
        settings.pairing.push_back(static_cast<int>(p) - 1);
      std::vector<double> gains;
      for (const auto& name : S.names()) gains.push_back(S.Get(name));
      builder.AddBlock<Pid>("controller", q, h, settings, gains);
    }
    builder.Connect(sensed_block, sensed_port, "controller", "y_p");
    builder.Connect("reference", "y_m", "controller", "y_m");
    builder.Connect("controller", "u_p", actuator_block, actuator_port);
  }
  diagram_ = builder.Build();
  y_p_ = diagram_->Signal(sensed_block, sensed_port);
  y_m_ = diagram_->Signal("reference", "y_m");
  if (plant.kind == "modal") {
    deflection_ = diagram_->Signal("plant", "deflection");
    has_deflection_ = true;
  }
  if (!open_loop_) {
    u_p_ = diagram_->Signal("controller", "u_p");
    if (has_gains_) K_ = diagram_->Signal("controller", "K");
  }
  if (!open_loop_ && simulator_options().IsValid(nullptr)) {
    fused_ = std::make_unique<FusedLoop>(region_, *diagram_, channels,
                                         direct_term, direct_channels,
                                         simulator_options(), signals_);
  }
}

plants::SimulatorOptions ClosedLoop::simulator_options() const {
  plants::SimulatorOptions o;
  o.t_final = region_.simulation.horizon;
  plants::FromString(region_.simulation.method, &o.method);
  plants::FromString(region_.simulation.integrator, &o.cvode.method);
  o.cvode.rtol = region_.simulation.rtol;
  o.cvode.atol = region_.simulation.atol;
  o.divergence_limit = region_.simulation.divergence_limit;
  return o;
}

plants::Context ClosedLoop::Start(const ControllerParameters& S) const {
  plants::Context context = diagram_->CreateDefaultContext();
  if (!open_loop_) {
    for (const auto& name : S.names())
      diagram_->SetParameter(&context, "controller", name, S.Get(name));
  }
  return context;
}

void ClosedLoop::SetParameter(plants::Context* context,
                              const std::string& name,
                              double value) const {
  region_.parameters.Get(name);  // throws for an unknown name
  if (!open_loop_) diagram_->SetParameter(context, "controller", name, value);
}

TraceSample ClosedLoop::Sample(const plants::Context& c) const {
  TraceSample s;
  Fill(c, &s);
  return s;
}

void ClosedLoop::Fill(const plants::Context& c, TraceSample* s) const {
  // Assigned in place: a sample of the same loop has the same sizes, so a
  // reused TraceSample allocates nothing.
  s->t = c.time;
  s->y_p_all = c.signals.segment(y_p_.offset, y_p_.size);
  s->y_m_all = c.signals.segment(y_m_.offset, y_m_.size);
  s->y_p = s->y_p_all[0];
  s->y_m = s->y_m_all[0];
  s->e_y = s->y_m - s->y_p;
  if (!open_loop_) {
    s->u_p_all = c.signals.segment(u_p_.offset, u_p_.size);
    s->u_p = s->u_p_all[0];
  } else {
    s->u_p_all.setZero(region_.plant.inputs());
    s->u_p = 0.0;
  }
  if (has_deflection_) s->deflection = c.signals[deflection_.offset];
  if (has_gains_ && !open_loop_) s->K = c.signals.segment(K_.offset, K_.size);
}

plants::SimulatorSummary ClosedLoop::Advance(
    plants::Context* context,
    double t_end,
    const std::function<void(const TraceSample&)>& sample) const {
  auto options = simulator_options();
  options.t_final = t_end;
  TraceSample s;  // one, refilled at every sample
  auto observer = [&](const plants::Diagram&, const plants::Context& c) {
    Fill(c, &s);
    sample(s);
  };
  return plants::Simulate(*diagram_, options, context, observer);
}

RunResult ClosedLoop::Run(
    const ControllerParameters& S,
    bool record_trace,
    std::optional<plants::SimulationMethod> method) const {
  return RunWith(S, record_trace, method, true);
}

RunResult ClosedLoop::RunOnDiagram(
    const ControllerParameters& S,
    bool record_trace,
    std::optional<plants::SimulationMethod> method) const {
  return RunWith(S, record_trace, method, false);
}

RunResult ClosedLoop::RunWith(const ControllerParameters& S,
                              bool record_trace,
                              std::optional<plants::SimulationMethod> method,
                              bool allow_fused) const {
  RunResult result;
  result.params = S;
  auto options = simulator_options();
  if (method) options.method = *method;

  const int q = region_.plant.outputs();
  // The error histories, kept from run to run on this thread: a run's four
  // vectors per output (157 KB for two outputs over 24.5 s at 10 ms) allocated
  // and freed every run had the allocator hand the memory back to the system
  // and fault it in again, which cost a third of a dense plant's run.
  thread_local std::vector<ErrorHistory> kept;
  std::vector<ErrorHistory>& history = kept;
  history.resize(static_cast<size_t>(q));
  const auto expected =
      static_cast<size_t>(options.t_final / region_.controller.sample_period) +
      2;
  const bool fused = allow_fused && fused_ && !record_trace &&
                     options.method != plants::SimulationMethod::kCvode;
  for (auto& h : history) {
    // The fused loop writes every recorded sample of a finished run in place
    // (FusedLoop::Run), so it gets the vectors as the last run left them: of
    // the right size, nothing is cleared or zero-filled (filling vectors it
    // then overwrote was 30 M of a learning session's 643 M instructions in
    // its experiments, BENCHMARKS.md).
    if (!fused) {
      for (auto* v : {&h.t, &h.e, &h.y_m, &h.y_p}) {
        v->clear();
        v->reserve(expected);
      }
    }
    h.y_final = 0.0;
  }
  if (fused) {
    result.summary = fused_->Run(S, &history);
  } else {
    plants::Context context = Start(S);
    const double measure_from = region_.performance.measure_from - 1e-9;
    auto observer = [&](const plants::Diagram&, const plants::Context& c) {
      if (c.time >= measure_from) {
        for (int i = 0; i < q; ++i) {
          const double yp = c.signals[y_p_.offset + i];
          const double ym = c.signals[y_m_.offset + i];
          auto& h = history[static_cast<size_t>(i)];
          h.t.push_back(c.time);
          h.e.push_back(ym - yp);
          h.y_m.push_back(ym);
          h.y_p.push_back(yp);
        }
      }
      if (record_trace) result.trace.push_back(Sample(c));
    };
    result.summary = plants::Simulate(*diagram_, options, &context, observer);
  }
  if (result.summary.ok() && history[0].t.size() >= 2) {
    // The reference model has unit DC gain: each output settles on its last
    // command.
    for (int i = 0; i < q; ++i) {
      history[static_cast<size_t>(i)].y_final = region_.reference.CommandAt(
          options.t_final - 0.5 * region_.controller.sample_period, i);
    }
    result.metrics = ComputeMetrics(history, region_.performance.settling,
                                    region_.performance.weights);
  }
  return result;
}

}  // namespace adaptune::adaptive
