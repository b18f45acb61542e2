#include "adaptive/region.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

namespace adaptune::adaptive {
namespace {

void RequirePositive(config::Archive* a, const char* key, double value) {
  if (!(value > 0.0) || !std::isfinite(value))
    a->Fail(key, "must be a positive number, got " + std::to_string(value));
}
void RequireNonNegative(config::Archive* a, const char* key, double value) {
  if (!(value >= 0.0) || !std::isfinite(value))
    a->Fail(key, "must be >= 0, got " + std::to_string(value));
}
void RequireFinite(config::Archive* a, const char* key, double value) {
  if (!std::isfinite(value)) a->Fail(key, "must be a finite number");
}

void SerializeMode(config::Archive* a, plants::StructuralMode* m) {
  a->Visit("frequency", &m->frequency, "omega_i, rad/s");
  a->Visit("damping", &m->damping, "zeta_i");
  a->Visit("gain", &m->gain, "b_i, colocated actuator / sensor participation");
  a->Visit("q0", &m->q0, "initial modal displacement");
  a->Visit("qdot0", &m->qdot0, "initial modal velocity");
  RequirePositive(a, "frequency", m->frequency);
  RequireNonNegative(a, "damping", m->damping);
  RequireFinite(a, "gain", m->gain);
  RequireFinite(a, "q0", m->q0);
  RequireFinite(a, "qdot0", m->qdot0);
}

void SerializeStructure(config::Archive* a, plants::FlexibleStructureModel* s) {
  a->Visit("rate_blend", &s->rate_blend,
           "s; y = sum b_i (q_i + rate_blend q_i')");
  RequireNonNegative(a, "rate_blend", s->rate_blend);
  a->VisitArray<plants::StructuralMode>(
      "modes", &s->modes, &SerializeMode,
      "one table per boom-dish mode (plants/flexible_structure.h)");
  if (s->modes.empty())
    a->Fail("modes", "needs at least one [[structure.modes]] table");
}

}  // namespace

void ControllerParameters::Serialize(config::Archive* a) {
  a->VisitParameter("sigma1", &sigma1, &limits[0],
                    "leak of K_I, 1/s (Gao et al. eq. 3)");
  a->VisitParameter("sigma2", &sigma2, &limits[1], "leak of K_P, 1/s (eq. 4)");
  a->VisitParameter("L", &L, &limits[2], "adaptation rate of K_I (eq. 3)");
  a->VisitParameter("Ltilde", &Ltilde, &limits[3],
                    "adaptation rate of K_P (eq. 4)");
  // The reader checks what it reads; this catches values set otherwise
  // (simulate --set).
  for (const auto& name : Names()) {
    const std::string why = config::CheckParameter(Get(name), Limits(name));
    if (!why.empty()) a->Fail(name, why);
  }
}

const config::ParameterLimits& ControllerParameters::Limits(
    const std::string& name) const {
  const auto& names = Names();
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return limits[i];
  }
  Get(name);  // throws with the list of names
  return limits[0];
}

config::ParameterLimits& ControllerParameters::Limits(const std::string& name) {
  return const_cast<config::ParameterLimits&>(
      static_cast<const ControllerParameters*>(this)->Limits(name));
}

const std::vector<std::string>& ControllerParameters::Names() {
  static const std::vector<std::string> names = {"sigma1", "sigma2", "L",
                                                 "Ltilde"};
  return names;
}

double ControllerParameters::Get(const std::string& name) const {
  if (name == "sigma1") return sigma1;
  if (name == "sigma2") return sigma2;
  if (name == "L") return L;
  if (name == "Ltilde") return Ltilde;
  throw std::invalid_argument("unknown parameter '" + name +
                              "' (expected sigma1, sigma2, L or Ltilde)");
}

void ControllerParameters::Set(const std::string& name, double value) {
  if (name == "sigma1") {
    sigma1 = value;
  } else if (name == "sigma2") {
    sigma2 = value;
  } else if (name == "L") {
    L = value;
  } else if (name == "Ltilde") {
    Ltilde = value;
  } else {
    Get(name);  // throws with the list of names
  }
}

void ControllerSettings::Serialize(config::Archive* a) {
  a->Visit("sample_period", &sample_period,
           "s, the digital controller's period h");
  a->Visit("T", &T,
           "diagonal of T (eq. 3), weights of r~ = [e_y, y_m, y_m', u_m]");
  a->Visit("Tbar", &Tbar, "diagonal of Tbar (eq. 4)");
  RequirePositive(a, "sample_period", sample_period);
  for (const char* key : {"T", "Tbar"}) {
    const auto& v = std::string(key) == "T" ? T : Tbar;
    if (v.size() != 4)
      a->Fail(key, "needs 4 entries (one per entry of r~), got " +
                       std::to_string(v.size()));
    for (double w : v) {
      if (!(w >= 0.0) || !std::isfinite(w))
        a->Fail(key, "entries must be >= 0");
    }
  }
}

void ReferenceSettings::Serialize(config::Archive* a) {
  a->Visit("omega", &omega, "natural frequency of the reference model, rad/s");
  a->Visit("zeta", &zeta, "damping ratio (Gao et al.: 1.0)");
  a->Visit("y0", &y0, "initial output y_m(0)");
  a->Visit("ydot0", &ydot0, "initial rate y_m'(0)");
  a->Visit("command", &command, "u_m, a constant command (0: regulation)");
  // Written only when used, so that regions without slews keep their text.
  if (a->is_reader() || alternate != 0.0) {
    a->Visit("alternate", &alternate,
             "s; > 0: u_m alternates +command, -command, ... this often");
  }
  RequireNonNegative(a, "alternate", alternate);
  RequirePositive(a, "omega", omega);
  RequirePositive(a, "zeta", zeta);
  RequireFinite(a, "y0", y0);
  RequireFinite(a, "ydot0", ydot0);
  RequireFinite(a, "command", command);
}

void PerformanceSettings::Serialize(config::Archive* a) {
  a->Visit("settling_fraction", &settling.fraction,
           "ST band = fraction * the reference's transition");
  a->Visit("settling_hold", &settling.hold,
           "s; y_p must stay in the band this long to count as settled");
  if (a->is_reader() || measure_from != 0.0) {
    a->Visit("measure_from", &measure_from,
             "s; the metrics cover the run from here to the horizon");
  }
  if (!(settling.fraction > 0.0 && settling.fraction < 1.0)) {
    a->Fail("settling_fraction", "must be in (0, 1)");
  }
  RequireNonNegative(a, "settling_hold", settling.hold);
  RequireNonNegative(a, "measure_from", measure_from);
  struct Weights {
    PerformanceWeights* w;
    void Serialize(config::Archive* a) {
      a->Visit("rms", &w->rms, "w1 (Gao et al. eq. 5)");
      a->Visit("me", &w->me, "w2");
      a->Visit("st", &w->st, "w3");
      RequireNonNegative(a, "rms", w->rms);
      RequireNonNegative(a, "me", w->me);
      RequireNonNegative(a, "st", w->st);
    }
  } weights_view{&weights};
  a->VisitTable("weights", &weights_view, "PI = rms RMS + me ME + st ST");
}

void SimulationSettings::Serialize(config::Archive* a) {
  a->Visit("horizon", &horizon, "s, length of one run");
  a->Visit("method", &method,
           "auto | exact (matrix exponential, linear plants) | cvode");
  a->Visit("integrator", &integrator, "CVODE method: bdf | adams");
  a->Visit("rtol", &rtol, "CVODE relative tolerance");
  a->Visit("atol", &atol, "CVODE absolute tolerance");
  a->Visit("divergence_limit", &divergence_limit,
           "a state above this ends the run as diverged");
  RequirePositive(a, "horizon", horizon);
  if (method != "auto" && method != "exact" && method != "cvode") {
    a->Fail("method",
            "must be \"auto\", \"exact\" or \"cvode\", got \"" + method + "\"");
  }
  if (integrator != "bdf" && integrator != "adams") {
    a->Fail("integrator",
            "must be \"bdf\" or \"adams\", got \"" + integrator + "\"");
  }
  RequirePositive(a, "rtol", rtol);
  RequirePositive(a, "atol", atol);
  RequirePositive(a, "divergence_limit", divergence_limit);
}

void Region::Serialize(config::Archive* a) {
  a->Visit("name", &name, "the operating region's name (the database key)");
  a->Visit("description", &description, "free text");
  a->Visit("plant", &plant, "plant variant: antenna");
  a->Visit("disturbance", &disturbance,
           "disturbance type: none | step | sinusoid | noise "
           "(adaptive/disturbance.h)");
  if (name.empty()) a->Fail("name", "must not be empty");
  if (plant != "antenna")
    a->Fail("plant", "must be \"antenna\", got \"" + plant + "\"");
  DisturbanceKind kind;
  if (!FromString(disturbance, &kind)) {
    a->Fail("disturbance",
            "must be \"none\", \"step\", \"sinusoid\" or \"noise\", got \"" +
                disturbance + "\"");
  }
  a->VisitTable("parameters", &parameters,
                "S = {sigma1, sigma2, L, Ltilde}, the tuned set");
  a->VisitTable("controller", &controller,
                "fixed parts of the direct MRAC (adaptive/mrac.h)");
  a->VisitTable("reference", &reference,
                "second-order reference model (adaptive/reference_model.h)");
  struct StructureView {
    plants::FlexibleStructureModel* s;
    void Serialize(config::Archive* a) { SerializeStructure(a, s); }
  } structure_view{&structure};
  a->VisitTable("structure", &structure_view,
                "the flexible structure (plants/flexible_structure.h)");
  a->VisitTable("performance", &performance, "metrics (adaptive/metrics.h)");
  a->VisitTable("simulation", &simulation, "how one run is simulated");
  a->VisitTable("disturbance_model", &disturbance_model,
                "size and timing of the disturbance");
  a->VisitTable("search", &search,
                "how `adaptune learn` searches (the command line overrides)");
  if (kind == DisturbanceKind::kSinusoid &&
      !(disturbance_model.frequency > 0.0))
    a->Fail("disturbance_model", "a sinusoid needs frequency > 0");
  if (!(performance.measure_from + 2 * controller.sample_period <=
        simulation.horizon)) {
    a->Fail("performance",
            "measure_from must leave at least two samples before the horizon");
  }
  if (controller.sample_period > simulation.horizon) {
    a->Fail("simulation",
            "horizon must be longer than controller.sample_period");
  }
  auto text = [](double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%.3g", x);
    return std::string(buffer);
  };
  const double samples = simulation.horizon / controller.sample_period;
  if (samples > kMaxSamplesPerRun) {
    a->Fail("controller.sample_period",
            "= " + text(controller.sample_period) + " s over a horizon of " +
                text(simulation.horizon) + " s makes " + text(samples) +
                " samples per run, more than " + text(kMaxSamplesPerRun) +
                " (raise controller.sample_period or shorten "
                "simulation.horizon)");
  }
  const double states = 2.0 * static_cast<double>(structure.modes.size());
  if (structure.modes.size() > static_cast<size_t>(kMaxModes)) {
    a->Fail("structure.modes",
            "has " + std::to_string(structure.modes.size()) +
                " modes, more than " + std::to_string(kMaxModes) + " (a " +
                text(states) + "-state model)");
  }
  if (samples * states * states > kMaxRunWork) {
    a->Fail("structure.modes",
            ": " + std::to_string(structure.modes.size()) + " modes over " +
                text(samples) + " samples is " +
                text(samples * states * states) +
                " multiply-adds per run, more than " + text(kMaxRunWork) +
                " (fewer modes, a longer sample_period or a shorter horizon)");
  }
}

Region DefaultAntennaRegion() {
  Region r;
  r.description =
      "Gao, Peek & Antsaklis (1988) section 5: initial deflection regulation "
      "of one 12th-order "
      "boom-dish subsystem of a large space antenna, reference model with zeta "
      "= 1.0";
  // T = Tbar = 2000 I: with L = Ltilde = 50 the closed loop settles in about
  // 3.4 s and learning has room to improve PI, as in Gao et al. Tables 1 and 2
  // (calibration: docs/antenna.md).
  r.controller.T = {2000.0, 2000.0, 2000.0, 2000.0};
  r.controller.Tbar = {2000.0, 2000.0, 2000.0, 2000.0};
  r.structure = plants::DefaultAntennaModel();
  return r;
}

Region ParseRegion(const std::string& toml_text, const std::string& source) {
  Region r = DefaultAntennaRegion();
  config::ReadToml(toml_text, source,
                   [&r](config::Archive* a) { r.Serialize(a); });
  return r;
}

Region LoadRegionFile(const std::string& path) {
  Region r = DefaultAntennaRegion();
  config::ReadTomlFile(path, [&r](config::Archive* a) { r.Serialize(a); });
  return r;
}

std::string RegionToToml(const Region& region, bool with_parameters) {
  Region copy = region;
  std::set<std::string> omit;
  if (!with_parameters) {
    omit.insert("parameters");
    omit.insert("search");
  }
  if (region.disturbance == "none") omit.insert("disturbance_model");
  return "# adaptune operating region (adaptune simulate --region FILE)\n" +
         config::WriteToml([&copy](config::Archive* a) { copy.Serialize(a); },
                           omit);
}

void ValidateRegion(const Region& region) { RegionToToml(region); }

double ReferenceSettings::CommandAt(double t) const {
  if (!(alternate > 0.0)) return command;
  const auto episode = static_cast<long>(std::floor(t / alternate + 1e-9));
  return episode % 2 == 0 ? command : -command;
}

Disturbance DisturbanceOf(const Region& region) {
  Disturbance d;
  FromString(region.disturbance, &d.kind);
  d.settings = region.disturbance_model;
  return d;
}

}  // namespace adaptune::adaptive
