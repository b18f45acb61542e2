#include "adaptive/scenario.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace adaptune::adaptive {
namespace {

void SerializeModeChange(config::Archive* a, ModeChange* m) {
  a->Visit("mode", &m->mode, "which mode, 1-based");
  a->Visit("frequency_scale", &m->frequency_scale,
           "omega_i is multiplied by this");
  a->Visit("damping_scale", &m->damping_scale, "zeta_i is multiplied by this");
  if (m->mode < 1) a->Fail("mode", "must be 1 or more");
  if (!(m->frequency_scale > 0.0) || !std::isfinite(m->frequency_scale))
    a->Fail("frequency_scale", "must be a positive number");
  if (!(m->damping_scale >= 0.0) || !std::isfinite(m->damping_scale))
    a->Fail("damping_scale", "must be >= 0");
}

bool IsWholeMultiple(double x, double step) {
  const double n = std::round(x / step);
  return std::abs(x - n * step) <= 1e-9 * std::max(1.0, std::abs(x));
}

std::string Number(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

// One number as Number writes it, several as [a, b].
std::string Numbers(const std::vector<double>& v) {
  if (v.size() == 1) return Number(v[0]);
  std::string out = "[";
  for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + Number(v[i]);
  return out + "]";
}

// A number or one per output, 0 (written when empty) for the base region's.
void VisitPerOutputOrBase(config::Archive* a,
                          const char* key,
                          std::vector<double>* v,
                          const char* doc) {
  const bool number = a->is_reader()
                          ? a->KindOf(key) != config::NodeKind::kArray
                          : v->size() <= 1;
  if (number) {
    double x = v->empty() ? 0.0 : (*v)[0];
    a->Visit(key, &x, doc);
    if (!(x >= 0.0) || !std::isfinite(x)) a->Fail(key, "must be >= 0");
    if (a->is_reader())
      *v = x > 0.0 ? std::vector<double>{x} : std::vector<double>{};
    return;
  }
  a->Visit(key, v, doc);
  if (v->empty()) a->Fail(key, "needs a number, or one per output");
  for (double x : *v) {
    if (!(x > 0.0) || !std::isfinite(x))
      a->Fail(key, "needs positive numbers, one per output");
  }
}

// The [plant] keys whose values differ between two plants, for a segment's
// description ("A, B").
std::string ChangedPlantKeys(const PlantSettings& a, const PlantSettings& b) {
  std::vector<std::string> keys;
  auto check = [&keys](const char* key, bool same) {
    if (!same) keys.emplace_back(key);
  };
  check("kind", a.kind == b.kind);
  if (b.kind == "modal") {
    check("rate_blend", a.modal.rate_blend == b.modal.rate_blend);
    bool same = a.modal.modes.size() == b.modal.modes.size();
    for (size_t i = 0; same && i < a.modal.modes.size(); ++i) {
      const auto &x = a.modal.modes[i], &y = b.modal.modes[i];
      same = x.frequency == y.frequency && x.damping == y.damping &&
             x.gain == y.gain;
    }
    check("modes", same);
  } else if (b.kind == "state-space") {
    check("A", a.A == b.A);
    check("B", a.B == b.B);
    check("C", a.C == b.C);
    check("D", a.D == b.D);
  } else {
    check("num", a.num == b.num);
    check("den", a.den == b.den);
    check("delay", a.delay == b.delay);
    bool same = a.entries.size() == b.entries.size();
    for (size_t i = 0; same && i < a.entries.size(); ++i) {
      const auto &x = a.entries[i], &y = b.entries[i];
      same = x.row == y.row && x.col == y.col && x.num == y.num &&
             x.den == y.den && x.delay == y.delay;
    }
    check("entries", same);
  }
  std::string out;
  for (const auto& k : keys) out += (out.empty() ? "" : ", ") + k;
  return out;
}

}  // namespace

void Segment::Serialize(config::Archive* a) {
  a->Visit("start", &start, "s; a multiple of the interval");
  a->Visit("region", &region, "the operating region's name");
  a->Visit("description", &description,
           "free text (default: the conditions, in words)");
  a->Visit("announced", &announced,
           "the supervisor is told the region when the segment starts "
           "(otherwise it identifies it from what it observes)");
  a->Visit("learned", &learned,
           "`adaptune learn --scenario` learns this region (false: the "
           "supervisor meets it unprepared)");
  a->Visit("disturbance", &disturbance,
           "none | step | sinusoid | noise (adaptive/disturbance.h)");
  struct ReferenceView {
    Segment* s;
    void Serialize(config::Archive* a) {
      VisitPerOutputOrBase(a, "omega", &s->reference_omega,
                           "rad/s of the reference model, or one per output "
                           "(0: the base region's)");
      VisitPerOutputOrBase(a, "zeta", &s->reference_zeta,
                           "damping ratio of the reference model, or one per "
                           "output (0: the base region's)");
    }
  } reference_view{this};
  a->VisitTable("reference", &reference_view, "changes to the reference model");
  a->VisitTable("disturbance_model", &disturbance_model,
                "size and timing of the disturbance (start: s into the "
                "segment)");
  a->VisitArray<ModeChange>("modes", &modes, &SerializeModeChange,
                            "changes to the structure's modes");
  const bool given = a->is_reader()
                         ? a->KindOf("plant") != config::NodeKind::kAbsent
                         : plant.has_value();
  if (given) {
    if (a->is_reader()) plant = base_plant ? *base_plant : PlantSettings{};
    a->VisitTable("plant", &*plant,
                  "the segment's plant: any key of a region's [plant] table, "
                  "the others the base region's (the same kind, states, "
                  "inputs and outputs)");
  }
  if (region.empty()) a->Fail("region", "must name the operating region");
  if (!(start >= 0.0) || !std::isfinite(start))
    a->Fail("start", "must be >= 0 s");
  DisturbanceKind kind;
  if (!FromString(disturbance, &kind)) {
    a->Fail("disturbance",
            "must be \"none\", \"step\", \"sinusoid\" or \"noise\", got \"" +
                disturbance + "\"");
  }
  if (kind == DisturbanceKind::kSinusoid &&
      !(disturbance_model.frequency > 0.0)) {
    a->Fail("disturbance_model", "a sinusoid needs frequency > 0");
  }
}

void Scenario::Serialize(config::Archive* a) {
  a->Visit("name", &name, "the scenario's name");
  a->Visit("description", &description, "free text");
  a->Visit("base_region", &base_region,
           "region file the segments modify, relative to this file (\"\": "
           "the built-in antenna region)");
  a->Visit("duration", &duration, "s of simulated time");
  a->Visit("interval", &interval,
           "s between slews of the command: one episode, one supervisor "
           "window");
  a->Visit("amplitude", &amplitude,
           "the slew: u_m steps to this, back to 0, and so on");
  if (a->is_reader()) {
    // The base region first: its controller names the parameters.
    if (base_region.empty()) {
      base = DefaultAntennaRegion();
    } else {
      namespace fs = std::filesystem;
      const fs::path p = fs::path(base_region).is_absolute()
                             ? fs::path(base_region)
                             : fs::path(directory) / base_region;
      base = LoadRegionFile(p.string());
    }
    if (base.parameters.names() != parameters.names())
      parameters = base.parameters;
  }
  a->VisitTable("parameters", &parameters,
                "the starting parameters of the base region's controller (the "
                "fixed-parameter run keeps them)");
  a->Visit("envelope", &envelope,
           "offline learning keeps S within [S / envelope, S x envelope] of "
           "the starting S (1e300: unbounded)");
  if (!(envelope >= 1.0)) a->Fail("envelope", "must be >= 1");
  a->VisitArray<Segment>(
      "segments", &segments,
      [this](config::Archive* b, Segment* s) {
        s->base_plant = &base.plant;
        s->Serialize(b);
        s->base_plant = nullptr;
      },
      "the operating regions, in time order");
  if (name.empty()) a->Fail("name", "must not be empty");
  if (!(interval > 0.0) || !std::isfinite(interval))
    a->Fail("interval", "must be a positive number of seconds");
  if (!(duration >= interval) || !std::isfinite(duration))
    a->Fail("duration", "must be at least one interval");
  if (!IsWholeMultiple(duration, interval))
    a->Fail("duration", "must be a whole number of intervals");
  if (duration / interval > 1e5)
    a->Fail("duration", "more than 100000 windows");
  if (!(amplitude != 0.0) || !std::isfinite(amplitude))
    a->Fail("amplitude", "must be a non-zero number");
  if (segments.empty())
    a->Fail("segments", "needs at least one [[segments]] table");
  for (size_t i = 0; i < segments.size(); ++i) {
    const auto& s = segments[i];
    const std::string key = "segments[" + std::to_string(i + 1) + "].start";
    if (i == 0 && s.start != 0.0) a->Fail(key, "the first segment starts at 0");
    if (i > 0 && !(s.start > segments[i - 1].start))
      a->Fail(key, "segments must start in increasing time order");
    if (!(s.start < duration)) a->Fail(key, "starts after the scenario ends");
    if (!IsWholeMultiple(s.start, interval))
      a->Fail(key, "must be a multiple of the interval (" + Number(interval) +
                       " s): regions change between windows");
  }
}

int Scenario::num_windows() const {
  return static_cast<int>(std::lround(duration / interval));
}

int Scenario::SegmentOfWindow(int w) const {
  const double t = (w + 0.5) * interval;
  int s = 0;
  while (s + 1 < static_cast<int>(segments.size()) &&
         segments[s + 1].start <= t)
    ++s;
  return s;
}

double Scenario::SegmentEnd(int s) const {
  return s + 1 < static_cast<int>(segments.size()) ? segments[s + 1].start
                                                   : duration;
}

Region ScenarioRegion(const Scenario& scenario, int s) {
  const Segment& g = scenario.segments.at(s);
  Region r = scenario.base;
  r.name = g.region;
  r.parameters = scenario.parameters;
  // Every output slews from rest.
  r.reference.y0 = {0.0};
  r.reference.ydot0 = {0.0};
  r.reference.command = {scenario.amplitude};
  r.reference.schedule.clear();
  r.reference.alternate = scenario.interval;
  if (!g.reference_omega.empty()) r.reference.omega = g.reference_omega;
  if (!g.reference_zeta.empty()) r.reference.zeta = g.reference_zeta;
  if (g.plant) r.plant = *g.plant;
  auto& modes = r.plant.modal.modes;
  for (auto& m : modes) m.q0 = m.qdot0 = 0.0;
  for (double& x : r.plant.x0) x = 0.0;
  std::ostringstream words;
  words << "slews of u_m between +" << scenario.amplitude << " and -"
        << scenario.amplitude << " every " << scenario.interval
        << " s from rest, the second measured; reference omega "
        << Numbers(r.reference.omega) << " rad/s, zeta "
        << Numbers(r.reference.zeta);
  if (g.plant) {
    const std::string changed = ChangedPlantKeys(scenario.base.plant, r.plant);
    if (!changed.empty()) words << "; plant " << changed << " changed";
  }
  for (const auto& c : g.modes) {
    if (r.plant.kind != "modal") {
      throw config::ConfigError("segment at " + Number(g.start) +
                                " s: mode changes need a modal plant (the "
                                "base region's plant is " +
                                r.plant.kind + ")");
    }
    if (c.mode > static_cast<int>(modes.size())) {
      throw config::ConfigError("segment at " + Number(g.start) + " s: mode " +
                                std::to_string(c.mode) +
                                " does not exist (the structure has " +
                                std::to_string(modes.size()) + ")");
    }
    auto& m = modes[c.mode - 1];
    m.frequency *= c.frequency_scale;
    m.damping *= c.damping_scale;
    words << "; mode " << c.mode << " at " << m.frequency << " rad/s, zeta "
          << m.damping;
  }
  r.disturbance = g.disturbance;
  r.disturbance_model = g.disturbance_model;
  if (g.disturbance != "none") {
    words << "; " << g.disturbance << " disturbance of "
          << g.disturbance_model.amplitude;
    if (g.disturbance == "sinusoid")
      words << " at " << g.disturbance_model.frequency << " rad/s";
  }
  r.description = g.description.empty() ? words.str() : g.description;
  // Two episodes: the first brings the loop to +amplitude and adapts its gains,
  // the second (a slew of twice the amplitude) is measured, as every window of
  // the long run after its first is.
  r.simulation.horizon = 2.0 * scenario.interval;
  r.performance.measure_from = scenario.interval;
  return r;
}

namespace {

// The long run's signals: the scenario's command (the first segment's
// reference settings carry it), and each segment's disturbance, timed from
// the segment's start.
std::shared_ptr<const LoopSignals> LongRunSignals(
    const Scenario& scenario, const std::vector<Region>& regions) {
  std::vector<Disturbance> disturbances;
  std::vector<double> starts;
  for (size_t s = 0; s < regions.size(); ++s) {
    disturbances.push_back(DisturbanceOf(regions[s]));
    starts.push_back(scenario.segments[s].start);
  }
  auto segment_at = [starts](double t) {
    size_t s = 0;
    while (s + 1 < starts.size() && starts[s + 1] <= t + 1e-9) ++s;
    return s;
  };
  auto signals = std::make_shared<LoopSignals>();
  const ReferenceSettings reference = regions[0].reference;
  signals->command = [reference](double t) { return reference.CommandAt(t); };
  signals->actuator = [disturbances, starts, segment_at](double t) {
    const size_t s = segment_at(t);
    return disturbances[s].Actuator(t - starts[s]);
  };
  signals->sensor = [disturbances, starts, segment_at](long k, double t) {
    const size_t s = segment_at(t);
    return disturbances[s].Sensor(k, t - starts[s]);
  };
  return signals;
}

// The long run's loop with segment s's plant: the first segment's region
// otherwise, over the whole duration, every window measured.
// Its delay lines hold the longest dead time of any segment's plant, so that
// a segment may change the dead times and keep the state.
std::shared_ptr<const ClosedLoop> LongRunLoop(
    const Scenario& scenario,
    const std::vector<Region>& regions,
    size_t s,
    const ControllerParameters& start,
    const std::shared_ptr<const LoopSignals>& signals) {
  int history = 0;
  for (const Region& r : regions) {
    if (r.plant.kind != "transfer-function") continue;
    for (const auto& e : r.plant.TransferEntries()) {
      history = std::max(
          history,
          static_cast<int>(std::lround(e.delay / r.controller.sample_period)));
    }
  }
  Region long_run = regions[0];
  long_run.plant = regions[s].plant;
  long_run.parameters = start;
  long_run.simulation.horizon = scenario.duration;
  long_run.performance.measure_from = 0.0;
  return std::make_shared<const ClosedLoop>(long_run, false, signals, history);
}

// A segment's plant as text, before its mode changes: two segments with the
// same text share the long run's loop.
std::string SegmentPlantText(const Scenario& scenario, size_t s) {
  const Segment& g = scenario.segments[s];
  PlantSettings plant = g.plant ? *g.plant : scenario.base.plant;
  return config::WriteToml(
      [&plant](config::Archive* a) { plant.Serialize(a); });
}

// Why the loop `b` cannot take the long run over from `a` ("" when it can):
// the plants' sizes, else the first block whose states or parameters differ.
std::string LayoutDifference(const ClosedLoop& a, const ClosedLoop& b) {
  const PlantSettings &x = a.region().plant, &y = b.region().plant;
  auto differ = [](const std::string& what, const std::string& p,
                   const std::string& q) {
    return what + " " + q + ", not the first segment's " + p;
  };
  if (x.kind != y.kind) return differ("kind", x.kind, y.kind);
  if (x.states() != y.states())
    return differ("states", std::to_string(x.states()),
                  std::to_string(y.states()));
  if (x.inputs() != y.inputs())
    return differ("inputs", std::to_string(x.inputs()),
                  std::to_string(y.inputs()));
  if (x.outputs() != y.outputs())
    return differ("outputs", std::to_string(x.outputs()),
                  std::to_string(y.outputs()));
  const plants::Diagram &d = a.diagram(), &e = b.diagram();
  if (d.num_blocks() != e.num_blocks())
    return "a direct term (D) where the first segment's plant has none, or "
           "none where it has one";
  for (int i = 0; i < d.num_blocks(); ++i) {
    const auto &l = d.layout(i), &m = e.layout(i);
    const std::string name = d.block(i).name();
    if (name != e.block(i).name() || l.x_size != m.x_size ||
        l.outputs_size != m.outputs_size)
      return "block '" + name +
             "' of the loop differs from the first segment's";
    if (l.xd_size != m.xd_size) {
      return name == "delay" || name == "direct_delay"
                 ? "dead times that make the delay line hold " +
                       std::to_string(m.xd_size) + " samples, not " +
                       std::to_string(l.xd_size)
                 : "block '" + name + "' has other discrete states";
    }
    if (d.block(i).default_parameters().size() !=
        e.block(i).default_parameters().size())
      return "block '" + name + "' has other parameters";
  }
  return "";
}

void CheckScenario(Scenario* scenario, const std::string& source) {
  std::map<std::string, std::string> definitions;
  std::vector<Region> regions;
  for (size_t i = 0; i < scenario->segments.size(); ++i) {
    Region r;
    try {
      r = ScenarioRegion(*scenario, static_cast<int>(i));
      ValidateRegion(r);
    } catch (const config::ConfigError& e) {
      throw config::ConfigError(source + ": segments[" + std::to_string(i + 1) +
                                "]: " + e.what());
    }
    const std::string text = RegionToToml(r, false);
    auto [it, inserted] = definitions.emplace(r.name, text);
    if (!inserted && it->second != text) {
      throw config::ConfigError(
          source + ": segments[" + std::to_string(i + 1) + "]: region '" +
          r.name +
          "' is used by an earlier segment with other conditions; give one "
          "of them another name");
    }
    regions.push_back(std::move(r));
  }
  // The long run carries its state from one segment's plant to the next, so
  // each plant a segment gives keeps the base's structure.
  const std::string first = SegmentPlantText(*scenario, 0);
  std::shared_ptr<const LoopSignals> signals;
  std::shared_ptr<const ClosedLoop> base;
  for (size_t i = 1; i < regions.size(); ++i) {
    if (SegmentPlantText(*scenario, i) == first) continue;
    if (!base) {
      signals = LongRunSignals(*scenario, regions);
      base = LongRunLoop(*scenario, regions, 0, scenario->parameters, signals);
    }
    const auto other =
        LongRunLoop(*scenario, regions, i, scenario->parameters, signals);
    const std::string why = LayoutDifference(*base, *other);
    if (!why.empty()) {
      throw config::ConfigError(
          source + ": segments[" + std::to_string(i + 1) +
          "].plant: the long run cannot carry its state over to this plant: " +
          why +
          " (a segment may change the plant's coefficients, not its "
          "structure)");
    }
  }
}

}  // namespace

Scenario BuiltinScenario() {
  Scenario s;
  s.name = "antenna-mission";
  s.description =
      "The built-in antenna slews every 6 s for 288 s through six segments: "
      "nominal, a faster reference model, an unannounced vibration near the "
      "second mode, a softened first mode, a noisy sensor that no session has "
      "learned, and nominal again";
  s.base = DefaultAntennaRegion();
  Segment nominal;
  nominal.start = 0.0;
  nominal.region = "slew-nominal";
  Segment fast;
  fast.start = 48.0;
  fast.region = "slew-fast-reference";
  fast.reference_omega = {3.0};
  Segment vibration;
  vibration.start = 96.0;
  vibration.region = "slew-mode2-vibration";
  vibration.announced = false;
  vibration.disturbance = "sinusoid";
  vibration.disturbance_model.amplitude = 0.05;
  vibration.disturbance_model.frequency = 1.3;
  Segment soft;
  soft.start = 144.0;
  soft.region = "slew-soft-structure";
  soft.modes = {ModeChange{1, 0.75, 0.4}};
  Segment noisy;
  noisy.start = 192.0;
  noisy.region = "slew-noisy-sensor";
  noisy.learned = false;
  noisy.disturbance = "noise";
  noisy.disturbance_model.amplitude = 3e-4;
  noisy.disturbance_model.seed = 7;
  Segment back = nominal;
  back.start = 240.0;
  s.segments = {nominal, fast, vibration, soft, noisy, back};
  CheckScenario(&s, "built-in scenario");
  return s;
}

Scenario ParseScenario(const std::string& toml_text,
                       const std::string& source,
                       const std::string& directory) {
  Scenario s;
  s.segments.clear();
  s.directory = directory;
  config::ReadToml(toml_text, source,
                   [&s](config::Archive* a) { s.Serialize(a); });
  CheckScenario(&s, source);
  return s;
}

Scenario LoadScenarioFile(const std::string& path) {
  std::ifstream in(path);
  if (!in || std::filesystem::is_directory(path))
    throw config::ConfigError(path + ": cannot read the scenario file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseScenario(buffer.str(), path,
                       std::filesystem::path(path).parent_path().string());
}

std::string ScenarioToToml(const Scenario& scenario) {
  Scenario copy = scenario;
  return "# adaptune scenario (adaptune supervise --scenario FILE; "
         "docs/supervisor.md)\n" +
         config::WriteToml([&copy](config::Archive* a) { copy.Serialize(a); });
}

// ---- The long run ---------------------------------------------------------

ScenarioRun::ScenarioRun(const Scenario& scenario,
                         const ControllerParameters& start,
                         bool record_trace)
    : scenario_(scenario), params_(start), record_(record_trace) {
  for (int s = 0; s < static_cast<int>(scenario.segments.size()); ++s)
    regions_.push_back(ScenarioRegion(scenario, s));
  const auto signals = LongRunSignals(scenario, regions_);
  std::string plant;
  for (size_t s = 0; s < regions_.size(); ++s) {
    const std::string text = SegmentPlantText(scenario, s);
    if (s == 0 || text != plant) {
      loops_.push_back(LongRunLoop(scenario, regions_, s, start, signals));
    } else {
      loops_.push_back(loops_.back());
    }
    plant = text;
  }
  loop_ = loops_[0].get();
  context_ = loop_->Start(start);
}

ScenarioRun::~ScenarioRun() = default;

bool ScenarioRun::done() const {
  return stopped_ || next_ >= scenario_.num_windows();
}

void ScenarioRun::SetParameter(const std::string& name, double value) {
  params_.Set(name, value);
  loop_->SetParameter(&context_, name, value);
}

void ScenarioRun::EnterSegment(int s) {
  segment_ = s;
  const Region& r = regions_[s];
  if (loops_[s].get() != loop_) {
    // Another plant of the same structure (CheckScenario made sure): the
    // state, the controller's gains and every other block's parameters
    // carry over; the plant's parameters are the new plant's own.
    const ClosedLoop* next = loops_[s].get();
    plants::Context taken = next->Start(params_);
    const int plant = next->diagram().BlockIndex("plant");
    for (size_t b = 0; b < taken.parameters.size(); ++b) {
      if (static_cast<int>(b) != plant)
        taken.parameters[b] = context_.parameters[b];
    }
    taken.time = context_.time;
    taken.continuous_state = context_.continuous_state;
    taken.discrete_state = context_.discrete_state;
    taken.signals = context_.signals;
    context_ = std::move(taken);
    loop_ = next;
  }
  const auto& d = loop_->diagram();
  const int q = r.outputs();
  for (int i = 0; i < q; ++i) {
    std::string k;  // "", or "_1", "_2", ...
    if (q > 1) {
      k += '_';
      k += std::to_string(i + 1);
    }
    d.SetParameter(&context_, "reference", "omega" + k,
                   ReferenceSettings::Of(r.reference.omega, i));
    d.SetParameter(&context_, "reference", "zeta" + k,
                   ReferenceSettings::Of(r.reference.zeta, i));
  }
  if (!loop_->modal_plant()) return;
  const auto& modes = r.plant.modal.modes;
  for (size_t i = 0; i < modes.size(); ++i) {
    const std::string k = std::to_string(i + 1);
    d.SetParameter(&context_, "plant", "omega_" + k, modes[i].frequency);
    d.SetParameter(&context_, "plant", "zeta_" + k, modes[i].damping);
  }
}

WindowReport ScenarioRun::NextWindow() {
  WindowReport w;
  w.index = next_;
  const int s = scenario_.SegmentOfWindow(next_);
  if (s != segment_) EnterSegment(s);
  w.segment = s;
  w.params = params_;
  w.t0 = next_ * scenario_.interval;
  w.t1 = next_ + 1 == scenario_.num_windows()
             ? scenario_.duration
             : (next_ + 1) * scenario_.interval;
  ++next_;
  const int q = loop_->region().outputs();
  std::vector<ErrorHistory> history(static_cast<size_t>(q));
  std::vector<double> effort;
  const bool first = w.index == 0;
  const auto summary =
      loop_->Advance(&context_, w.t1, [&](const TraceSample& sample) {
        for (int i = 0; i < q; ++i) {
          auto& h = history[static_cast<size_t>(i)];
          h.t.push_back(sample.t);
          h.e.push_back(sample.y_m_all[i] - sample.y_p_all[i]);
          h.y_m.push_back(sample.y_m_all[i]);
          h.y_p.push_back(sample.y_p_all[i]);
        }
        effort.push_back(sample.u_p);
        // The window's first sample is the previous window's last one.
        if (record_ && (first || history[0].t.size() > 1))
          trace_.push_back(sample);
      });
  const auto& h = history[0];
  if (!summary.ok() || h.t.size() < 2) {
    stopped_ = true;
    w.message = summary.message;
    return w;
  }
  for (int i = 0; i < q; ++i) {
    history[static_cast<size_t>(i)].y_final =
        loop_->region().reference.CommandAt(w.t0 + 0.5 * scenario_.interval, i);
  }
  const Region& base = scenario_.base;
  w.metrics = ComputeMetrics(history, base.performance.settling,
                             base.performance.weights);
  // The signature of the effort over the window's second half.
  const double half = 0.5 * (w.t0 + w.t1);
  std::vector<double> t, u;
  for (size_t k = 0; k < h.t.size(); ++k) {
    if (h.t[k] < half) continue;
    t.push_back(h.t[k]);
    u.push_back(effort[k]);
  }
  w.observed = EffortSignature(t, u);
  const Region& r = regions_[s];
  w.observed.reference_omega = ReferenceSettings::Of(r.reference.omega, 0);
  w.observed.reference_zeta = ReferenceSettings::Of(r.reference.zeta, 0);
  return w;
}

Signature EffortSignature(const std::vector<double>& t,
                          const std::vector<double>& u) {
  Signature s;
  const size_t n = u.size();
  if (n < 4) return s;
  double mean = 0.0;
  for (double x : u) mean += x;
  mean /= static_cast<double>(n);
  double power = 0.0;
  for (double x : u) power += (x - mean) * (x - mean);
  power /= static_cast<double>(n);
  s.effort_rms = std::sqrt(power);
  if (!(power > 0.0)) return s;
  // Amplitude spectrum on a logarithmic grid from 0.2 to 50 rad/s. On
  // equally spaced samples the phasor e^{-i omega t_k} is rotated from sample
  // to sample by e^{-i omega dt} and set exactly (cos, sin) every kAnchor
  // samples, so rounding cannot build up: 1/kAnchor of the calls to sincos
  // (which were most of a supervised scenario's time), the same spectrum to
  // about 1e-14 (tests/scenario_test.cc checks it against the direct sums).
  constexpr size_t kAnchor = 32;
  const double dt = (t[n - 1] - t[0]) / static_cast<double>(n - 1);
  bool uniform = dt > 0.0;
  for (size_t k = 0; k < n && uniform; ++k)
    uniform =
        std::abs(t[k] - (t[0] + static_cast<double>(k) * dt)) <= 1e-9 * dt;
  constexpr int kGrid = 120, kLanes = 4;  // frequencies turned side by side
  static_assert(kGrid % kLanes == 0);
  double best = 0.0;
  for (int i0 = 0; i0 < kGrid; i0 += kLanes) {
    double omega[kLanes], re[kLanes] = {}, im[kLanes] = {};
    for (int l = 0; l < kLanes; ++l)
      omega[l] = 0.2 * std::pow(250.0, (i0 + l) / (kGrid - 1.0));
    if (uniform) {
      // Independent recurrences, one per lane: each lane's operations are
      // those of one frequency alone, in the same order.
      double c1[kLanes], s1[kLanes], c[kLanes] = {}, sn[kLanes] = {};
      for (int l = 0; l < kLanes; ++l) {
        c1[l] = std::cos(omega[l] * dt);
        s1[l] = std::sin(omega[l] * dt);
      }
      for (size_t k = 0; k < n; ++k) {
        if (k % kAnchor == 0) {
          for (int l = 0; l < kLanes; ++l) {
            c[l] = std::cos(omega[l] * t[k]);
            sn[l] = std::sin(omega[l] * t[k]);
          }
        }
        const double d = u[k] - mean;
        for (int l = 0; l < kLanes; ++l) {
          re[l] += d * c[l];
          im[l] -= d * sn[l];
          const double c_next = c[l] * c1[l] - sn[l] * s1[l];
          sn[l] = sn[l] * c1[l] + c[l] * s1[l];
          c[l] = c_next;
        }
      }
    } else {
      for (int l = 0; l < kLanes; ++l) {
        for (size_t k = 0; k < n; ++k) {
          re[l] += (u[k] - mean) * std::cos(omega[l] * t[k]);
          im[l] -= (u[k] - mean) * std::sin(omega[l] * t[k]);
        }
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      const double amplitude =
          2.0 * std::hypot(re[l], im[l]) / static_cast<double>(n);
      if (amplitude > best) {
        best = amplitude;
        s.effort_frequency = omega[l];
      }
    }
  }
  s.effort_line_share = std::min(1.0, 0.5 * best * best / power);
  return s;
}

std::optional<double> MeanPi(const std::vector<WindowReport>& windows,
                             int first,
                             int last) {
  double sum = 0.0;
  int n = 0;
  for (int i = first; i < last && i < static_cast<int>(windows.size()); ++i) {
    if (!windows[i].metrics) return std::nullopt;
    sum += windows[i].metrics->pi;
    ++n;
  }
  if (n == 0) return std::nullopt;
  return sum / n;
}

}  // namespace adaptune::adaptive
