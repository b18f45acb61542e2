#include "adaptive/region.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "adaptive/mrac.h"
#include "adaptive/pid.h"
#include "plants/linear_plants.h"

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

// ---- The tuned set ----------------------------------------------------------

namespace {

const char* ParameterDoc(const std::string& name) {
  if (name == "sigma1") return "leak of K_I, 1/s (Gao et al. eq. 3)";
  if (name == "sigma2") return "leak of K_P, 1/s (eq. 4)";
  if (name == "L") return "adaptation rate of K_I (eq. 3)";
  if (name == "Ltilde") return "adaptation rate of K_P (eq. 4)";
  if (name.rfind("kp", 0) == 0) return "proportional gain";
  if (name.rfind("ki", 0) == 0) return "integral gain, 1/s";
  if (name.rfind("kd", 0) == 0) return "derivative gain, s";
  return "";
}

config::ParameterLimits NonNegative() {
  config::ParameterLimits l;
  l.lower = 0.0;
  return l;
}

}  // namespace

ControllerParameters::ControllerParameters(
    std::vector<config::TunedParameter> p)
    : p_(std::move(p)) {
  for (const auto& q : p_) names_.push_back(q.name);
}

ControllerParameters::ControllerParameters() : ControllerParameters(Mrac()) {}

ControllerParameters ControllerParameters::Mrac() {
  return ControllerParameters({{"sigma1", 0.5, NonNegative()},
                               {"sigma2", 6.0, NonNegative()},
                               {"L", 50.0, NonNegative()},
                               {"Ltilde", 50.0, NonNegative()}});
}

ControllerParameters ControllerParameters::Pid(int loops) {
  std::vector<config::TunedParameter> p;
  const auto names = PidParameterNames(loops);
  for (size_t k = 0; k < names.size(); ++k)
    p.push_back({names[k], k % 3 == 0 ? 1.0 : 0.0, {}});
  return ControllerParameters(std::move(p));
}

const std::vector<std::string>& ControllerParameters::MracNames() {
  static const std::vector<std::string> names = {"sigma1", "sigma2", "L",
                                                 "Ltilde"};
  return names;
}

int ControllerParameters::Index(const std::string& name) const {
  for (size_t i = 0; i < names_.size(); ++i) {
    if (names_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

bool ControllerParameters::Has(const std::string& name) const {
  return Index(name) >= 0;
}

double ControllerParameters::Get(const std::string& name) const {
  const int i = Index(name);
  if (i < 0) {
    std::string list;
    for (const auto& n : names_) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown parameter '" + name +
                                "' (the controller's are " + list + ")");
  }
  return p_[static_cast<size_t>(i)].initial;
}

void ControllerParameters::Set(const std::string& name, double value) {
  Get(name);  // throws with the list of names
  p_[static_cast<size_t>(Index(name))].initial = value;
}

const config::ParameterLimits& ControllerParameters::Limits(
    const std::string& name) const {
  Get(name);
  return p_[static_cast<size_t>(Index(name))].limits;
}

config::ParameterLimits& ControllerParameters::Limits(const std::string& name) {
  Get(name);
  return p_[static_cast<size_t>(Index(name))].limits;
}

void ControllerParameters::Serialize(config::Archive* a) {
  for (auto& p : p_)
    a->VisitParameter(p.name.c_str(), &p.initial, &p.limits,
                      ParameterDoc(p.name));
  // The reader checks what it reads; this catches values set otherwise
  // (simulate --set).
  for (const auto& p : p_) {
    const std::string why = config::CheckParameter(p.initial, p.limits);
    if (!why.empty()) a->Fail(p.name, why);
  }
}

// ---- The plant
// ----------------------------------------------------------------

namespace {

bool IsRectangular(const std::vector<std::vector<double>>& m, size_t cols) {
  for (const auto& row : m) {
    if (row.size() != cols) return false;
  }
  return true;
}

std::string Shape(size_t rows, size_t cols) {
  return std::to_string(rows) + " x " + std::to_string(cols);
}

void CheckMatrix(config::Archive* a,
                 const char* key,
                 const std::vector<std::vector<double>>& m,
                 size_t rows,
                 size_t cols,
                 const std::string& why) {
  if (m.size() != rows || !IsRectangular(m, cols)) {
    size_t widest = 0;
    for (const auto& r : m) widest = std::max(widest, r.size());
    a->Fail(key,
            "must be " + Shape(rows, cols) + " (" + why + "), got " +
                (IsRectangular(m, m.empty() ? 0 : m[0].size())
                     ? Shape(m.size(), m.empty() ? 0 : m[0].size())
                     : std::to_string(m.size()) + " rows of unequal length"));
  }
  for (const auto& r : m) {
    for (double x : r)
      if (!std::isfinite(x)) a->Fail(key, "entries must be finite");
  }
}

void SerializeEntry(config::Archive* a, PlantSettings::Entry* e) {
  a->Visit("row", &e->row, "output, from 1");
  a->Visit("col", &e->col, "input, from 1");
  a->Visit("num", &e->num, "numerator, descending powers of s");
  a->Visit("den", &e->den, "denominator, descending powers of s");
  a->Visit("delay", &e->delay, "dead time, s (whole controller samples)");
  if (e->row < 1) a->Fail("row", "must be 1 or more");
  if (e->col < 1) a->Fail("col", "must be 1 or more");
  const std::string why = plants::CheckTransferFunction(e->num, e->den);
  if (!why.empty()) a->Fail("den", why);
  RequireNonNegative(a, "delay", e->delay);
}

}  // namespace

int PlantSettings::inputs() const {
  if (kind == "state-space")
    return B.empty() ? 0 : static_cast<int>(B[0].size());
  if (kind == "transfer-function" && !entries.empty()) {
    int m = 0;
    for (const auto& e : entries) m = std::max(m, e.col);
    return m;
  }
  return 1;
}

int PlantSettings::outputs() const {
  if (kind == "state-space") return static_cast<int>(C.size());
  if (kind == "transfer-function" && !entries.empty()) {
    int q = 0;
    for (const auto& e : entries) q = std::max(q, e.row);
    return q;
  }
  return 1;
}

int PlantSettings::states() const {
  if (kind == "modal") return 2 * static_cast<int>(modal.modes.size());
  if (kind == "state-space") return static_cast<int>(A.size());
  int n = 0;
  for (const auto& e : TransferEntries()) {
    size_t first = 0;
    while (first < e.den.size() && e.den[first] == 0.0) ++first;
    n += static_cast<int>(e.den.size() - first) - 1;
  }
  return n;
}

std::vector<PlantSettings::Entry> PlantSettings::TransferEntries() const {
  if (!entries.empty()) return entries;
  return {Entry{1, 1, num, den, delay}};
}

plants::LinearModel PlantSettings::Model() const {
  plants::LinearModel model;
  if (kind == "modal") {
    const plants::FlexibleStructure structure("plant", modal);
    structure.GetLinearModel(structure.default_parameters(), &model);
    return model;
  }
  if (kind == "state-space") {
    const int n = states(), m = inputs(), q = outputs();
    auto rows = [](const std::vector<std::vector<double>>& v, int r, int c) {
      Eigen::MatrixXd out = Eigen::MatrixXd::Zero(r, c);
      for (int i = 0; i < r && i < static_cast<int>(v.size()); ++i) {
        const auto& row = v[static_cast<size_t>(i)];
        for (int j = 0; j < c && j < static_cast<int>(row.size()); ++j)
          out(i, j) = row[static_cast<size_t>(j)];
      }
      return out;
    };
    return {rows(A, n, n), rows(B, n, m), rows(C, q, n), rows(D, q, m)};
  }
  std::vector<plants::TransferEntry> te;
  for (const auto& e : TransferEntries())
    te.push_back({e.row - 1, e.col - 1, e.num, e.den, 0});
  return plants::RealiseTransferMatrix(te, outputs());
}

void PlantSettings::Serialize(config::Archive* a) {
  a->Visit("kind", &kind, "modal | state-space | transfer-function");
  if (kind == "modal") {
    a->Visit("rate_blend", &modal.rate_blend,
             "s; y = sum b_i (q_i + rate_blend q_i')");
    a->VisitArray<plants::StructuralMode>(
        "modes", &modal.modes, &SerializeMode,
        "one table per mode (plants/flexible_structure.h)");
    RequireNonNegative(a, "rate_blend", modal.rate_blend);
    if (modal.modes.empty())
      a->Fail("modes", "needs at least one [[plant.modes]] table");
  } else if (kind == "state-space") {
    a->Visit("A", &A, "state matrix, rows");
    a->Visit("B", &B, "input matrix, rows");
    a->Visit("C", &C, "output matrix, rows");
    // Written only when there is a direct term, read always.
    bool direct = false;
    for (const auto& r : D)
      for (double x : r) direct = direct || x != 0.0;
    if (a->is_reader() || direct) a->Visit("D", &D, "direct term, rows");
    bool nonzero_x0 = false;
    for (double x : x0) nonzero_x0 = nonzero_x0 || x != 0.0;
    if (a->is_reader() || nonzero_x0) a->Visit("x0", &x0, "initial state");
    const size_t n = A.size();
    if (C.empty()) a->Fail("C", "needs at least one row (one output)");
    if (B.empty() && n > 0) a->Fail("B", "needs one row per state");
    const size_t m = B.empty() ? (D.empty() ? 0 : D[0].size()) : B[0].size();
    if (m == 0) a->Fail("B", "needs at least one column (one input)");
    CheckMatrix(a, "A", A, n, n, "square");
    CheckMatrix(a, "B", B, n, m, "one row per state of A");
    CheckMatrix(a, "C", C, C.size(), n, "one column per state of A");
    if (D.empty()) D.assign(C.size(), std::vector<double>(m, 0.0));
    CheckMatrix(a, "D", D, C.size(), m,
                "one row per output, one column per input");
    if (x0.empty()) x0.assign(n, 0.0);
    if (x0.size() != n)
      a->Fail("x0", "needs " + std::to_string(n) + " entries, one per state");
    for (double x : x0)
      if (!std::isfinite(x)) a->Fail("x0", "entries must be finite");
  } else if (kind == "transfer-function") {
    if (a->is_reader() || entries.empty()) {
      a->Visit("num", &num, "numerator, descending powers of s (SISO)");
      a->Visit("den", &den, "denominator, descending powers of s (SISO)");
      a->Visit("delay", &delay, "dead time, s (whole controller samples)");
    }
    if (a->is_reader() || !entries.empty()) {
      a->VisitArray<Entry>("entries", &entries, &SerializeEntry,
                           "a matrix: one table per non-zero entry");
    }
    if (entries.empty()) {
      const std::string why = plants::CheckTransferFunction(num, den);
      if (!why.empty()) a->Fail(num.empty() ? "num" : "den", why);
      RequireNonNegative(a, "delay", delay);
    } else {
      if (!num.empty() || !den.empty())
        a->Fail("num",
                "give either num and den or [[plant.entries]], not both");
      for (size_t i = 0; i < entries.size(); ++i) {
        for (size_t j = 0; j < i; ++j) {
          if (entries[i].row == entries[j].row &&
              entries[i].col == entries[j].col)
            a->Fail("entries", "entry " + std::to_string(i + 1) +
                                   " repeats row " +
                                   std::to_string(entries[i].row) + ", col " +
                                   std::to_string(entries[i].col));
        }
      }
    }
  } else {
    a->Fail("kind",
            "must be \"modal\", \"state-space\" or "
            "\"transfer-function\", got \"" +
                kind + "\"");
  }
}

// ---- The controller
// -------------------------------------------------------------

void ControllerSettings::Serialize(config::Archive* a) {
  a->Visit("kind", &kind, "mrac (Gao et al. eqs. 1-4) | pid");
  a->Visit("sample_period", &sample_period,
           "s, the digital controller's period h");
  if (kind == "mrac") {
    a->Visit("T", &T,
             "diagonal of T (eq. 3), weights of r~ = [e_y, y_m, y_m', u_m] "
             "per output");
    a->Visit("Tbar", &Tbar, "diagonal of Tbar (eq. 4)");
  } else if (kind == "pid") {
    a->Visit("derivative_filter", &derivative_filter,
             "Tf, s: D_k = (Tf D_{k-1} + kd (e_k - e_{k-1})) / (Tf + h)");
    if (a->is_reader() || std::isfinite(u_min))
      a->Visit("u_min", &u_min, "lower limit of u (conditional integration)");
    if (a->is_reader() || std::isfinite(u_max))
      a->Visit("u_max", &u_max, "upper limit of u");
    if (a->is_reader() || !pairing.empty())
      a->Visit("pairing", &pairing, "loop i drives input pairing[i] (from 1)");
    if (a->is_reader() || !tuned.empty())
      a->Visit("tuned", &tuned, "the gains a learning session tunes (all)");
  }
  RequirePositive(a, "sample_period", sample_period);
  if (kind == "mrac") {
    for (const char* key : {"T", "Tbar"}) {
      const auto& v = std::string(key) == "T" ? T : Tbar;
      for (double w : v) {
        if (!(w >= 0.0) || !std::isfinite(w))
          a->Fail(key, "entries must be >= 0");
      }
    }
  } else if (kind == "pid") {
    RequireNonNegative(a, "derivative_filter", derivative_filter);
    if (std::isnan(u_min) || std::isnan(u_max) || !(u_min < u_max))
      a->Fail("u_min", "must be below u_max");
  } else {
    a->Fail("kind", "must be \"mrac\" or \"pid\", got \"" + kind + "\"");
  }
}

// ---- The reference
// ----------------------------------------------------------------

namespace {

// A number (one value for every output) or an array (one per output).
void VisitPerOutput(config::Archive* a,
                    const char* key,
                    std::vector<double>* v,
                    const char* doc) {
  if (a->is_reader()) {
    if (a->KindOf(key) == config::NodeKind::kNumber) {
      double x = 0.0;
      a->Visit(key, &x, doc);
      *v = {x};
    } else {
      a->Visit(key, v, doc);
    }
  } else if (v->size() == 1) {
    a->Visit(key, &(*v)[0], doc);
  } else {
    a->Visit(key, v, doc);
  }
  if (v->empty()) a->Fail(key, "needs a number, or one per output");
  for (double x : *v)
    if (!std::isfinite(x)) a->Fail(key, "must be finite");
}

void SerializeStep(config::Archive* a, ReferenceSettings::Step* s) {
  a->Visit("t", &s->t, "s, when u_m takes the value");
  VisitPerOutput(a, "value", &s->value, "u_m from t on (per output)");
  RequireNonNegative(a, "t", s->t);
}

}  // namespace

void ReferenceSettings::Serialize(config::Archive* a) {
  VisitPerOutput(a, "omega", &omega,
                 "natural frequency of the reference model, rad/s");
  VisitPerOutput(a, "zeta", &zeta, "damping ratio (Gao et al.: 1.0)");
  VisitPerOutput(a, "y0", &y0, "initial output y_m(0)");
  VisitPerOutput(a, "ydot0", &ydot0, "initial rate y_m'(0)");
  // The command: a number or one per output, or a schedule of steps.
  if (a->is_reader() ? a->KindOf("command") == config::NodeKind::kArrayOfTables
                     : !schedule.empty()) {
    a->VisitArray<Step>("command", &schedule, &SerializeStep,
                        "u_m in steps: {t, value}, in time order");
    if (schedule.empty()) a->Fail("command", "needs at least one step");
    for (size_t i = 1; i < schedule.size(); ++i) {
      if (!(schedule[i].t > schedule[i - 1].t))
        a->Fail("command", "steps must be in increasing time order");
    }
  } else {
    VisitPerOutput(a, "command", &command,
                   "u_m, a constant command (0: regulation)");
  }
  // Written only when used, so that regions without slews keep their text.
  if (a->is_reader() || alternate != 0.0) {
    a->Visit("alternate", &alternate,
             "s; > 0: u_m alternates +command, -command, ... this often");
  }
  RequireNonNegative(a, "alternate", alternate);
  for (double w : omega)
    if (!(w > 0.0)) a->Fail("omega", "must be a positive number");
  for (double z : zeta)
    if (!(z > 0.0)) a->Fail("zeta", "must be a positive number");
}

double ReferenceSettings::CommandAt(double t, int i) const {
  if (!schedule.empty()) {
    double value = 0.0;  // before the first step
    for (const auto& s : schedule) {
      if (t + 1e-9 >= s.t) value = Of(s.value, i);
    }
    return value;
  }
  const double c = Of(command, i);
  if (!(alternate > 0.0)) return c;
  const auto episode = static_cast<long>(std::floor(t / alternate + 1e-9));
  return episode % 2 == 0 ? c : -c;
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

std::vector<std::string> Region::TunedNames() const {
  if (controller.kind == "pid" && !controller.tuned.empty())
    return controller.tuned;
  return parameters.names();
}

void Region::Serialize(config::Archive* a) {
  a->Visit("name", &name, "the operating region's name (the database key)");
  a->Visit("description", &description, "free text");
  // A region file of the earlier form: `plant = "antenna"` and [structure].
  const bool legacy =
      a->is_reader() && (a->KindOf("plant") == config::NodeKind::kString ||
                         (a->KindOf("plant") == config::NodeKind::kAbsent &&
                          a->KindOf("structure") == config::NodeKind::kTable));
  std::string legacy_plant = "antenna";
  if (legacy) a->Visit("plant", &legacy_plant, "plant variant (earlier form)");
  a->Visit("disturbance", &disturbance,
           "disturbance type: none | step | sinusoid | noise "
           "(adaptive/disturbance.h)");
  if (name.empty()) a->Fail("name", "must not be empty");
  if (legacy && legacy_plant != "antenna") {
    a->Fail("plant",
            "must be \"antenna\" in a region file of the earlier form, got \"" +
                legacy_plant +
                "\" (the current form has a [plant] table with kind = "
                "\"modal\", \"state-space\" or \"transfer-function\")");
  }
  DisturbanceKind kind;
  if (!FromString(disturbance, &kind)) {
    a->Fail("disturbance",
            "must be \"none\", \"step\", \"sinusoid\" or \"noise\", got \"" +
                disturbance + "\"");
  }
  if (legacy) {
    plant = PlantSettings{};
    plant.kind = "modal";
    struct StructureView {
      plants::FlexibleStructureModel* s;
      void Serialize(config::Archive* b) { SerializeStructure(b, s); }
    } structure_view{&plant.modal};
    a->VisitTable("structure", &structure_view,
                  "the flexible structure (earlier form of [plant])");
  } else {
    a->VisitTable("plant", &plant, "the plant (continuous, linear)");
  }
  a->VisitTable("controller", &controller,
                "the digital controller (adaptive/mrac.h, adaptive/pid.h)");
  // The tuned set is the controller's: its names follow the kind (and the
  // PID's number of loops); values given for the same names are kept.
  const int q = plant.outputs();
  if (a->is_reader()) {
    ControllerParameters expected = controller.kind == "pid"
                                        ? ControllerParameters::Pid(q)
                                        : ControllerParameters::Mrac();
    if (expected.names() != parameters.names()) parameters = expected;
  }
  a->VisitTable("parameters", &parameters,
                controller.kind == "pid"
                    ? "the PID's gains, the tuned set (kp, ki, kd per loop)"
                    : "S = {sigma1, sigma2, L, Ltilde}, the tuned set");
  a->VisitTable("reference", &reference,
                "second-order reference model per output "
                "(adaptive/reference_model.h)");
  a->VisitTable("performance", &performance, "metrics (adaptive/metrics.h)");
  a->VisitTable("simulation", &simulation, "how one run is simulated");
  a->VisitTable("search", &search,
                "how `adaptune learn` searches (the command line overrides)");
  a->VisitTable("disturbance_model", &disturbance_model,
                "size and timing of the disturbance");

  // What the parts must agree on.
  const int m = plant.inputs();
  const double h = controller.sample_period;
  if (controller.kind == "mrac") {
    if (m != q) {
      a->Fail("controller.kind",
              "\"mrac\" needs a square plant (as many inputs as outputs); the "
              "plant has " +
                  std::to_string(m) + " inputs and " + std::to_string(q) +
                  " outputs");
    }
    if (q > DirectMrac::kMaxOutputs)
      a->Fail("controller.kind", "\"mrac\" takes at most " +
                                     std::to_string(DirectMrac::kMaxOutputs) +
                                     " outputs");
    for (const char* key : {"controller.T", "controller.Tbar"}) {
      const auto& v =
          std::string(key) == "controller.T" ? controller.T : controller.Tbar;
      if (static_cast<int>(v.size()) != 4 * q)
        a->Fail(key, "needs " + std::to_string(4 * q) +
                         " entries (4 per output: e_y, y_m, y_m', u_m), got " +
                         std::to_string(v.size()));
    }
  } else {
    if (m != q) {
      a->Fail("controller.kind",
              "\"pid\" runs one loop per output and needs as many inputs; the "
              "plant has " +
                  std::to_string(m) + " inputs and " + std::to_string(q) +
                  " outputs");
    }
    if (!controller.pairing.empty()) {
      std::vector<int> seen(static_cast<size_t>(q), 0);
      bool ok = static_cast<int>(controller.pairing.size()) == q;
      for (double p : controller.pairing) {
        const int k = static_cast<int>(p);
        ok = ok && p == k && k >= 1 && k <= q &&
             seen[static_cast<size_t>(k - 1)]++ == 0;
      }
      if (!ok)
        a->Fail("controller.pairing", "must be a permutation of 1.." +
                                          std::to_string(q) +
                                          " (loop i drives input pairing[i])");
    }
    for (const auto& t : controller.tuned) {
      if (!parameters.Has(t))
        a->Fail("controller.tuned", "names '" + t + "', not a gain of the PID");
    }
  }
  for (const auto& [key, v] :
       {std::pair<const char*, const std::vector<double>*>{"reference.omega",
                                                           &reference.omega},
        {"reference.zeta", &reference.zeta},
        {"reference.y0", &reference.y0},
        {"reference.ydot0", &reference.ydot0},
        {"reference.command", &reference.command}}) {
    if (v->size() != 1 && static_cast<int>(v->size()) != q)
      a->Fail(key, "needs one number, or " + std::to_string(q) +
                       " (one per output), got " + std::to_string(v->size()));
  }
  for (size_t s = 0; s < reference.schedule.size(); ++s) {
    const auto& v = reference.schedule[s].value;
    if (v.size() != 1 && static_cast<int>(v.size()) != q)
      a->Fail("reference.command", "step " + std::to_string(s + 1) +
                                       " needs one value, or one per output");
  }
  // Delays in whole samples.
  if (plant.kind == "transfer-function") {
    const auto entries = plant.TransferEntries();
    for (size_t e = 0; e < entries.size(); ++e) {
      const double d = entries[e].delay / h;
      if (std::abs(d - std::round(d)) > 1e-9 * std::max(1.0, d)) {
        const std::string key =
            plant.entries.empty()
                ? std::string("plant.delay")
                : "plant.entries[" + std::to_string(e + 1) + "].delay";
        char text[160];
        std::snprintf(text, sizeof(text),
                      "= %g s is not a whole number of controller samples "
                      "(sample_period %g s)",
                      entries[e].delay, h);
        a->Fail(key, text);
      }
    }
  }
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
  if (plant.kind == "modal" &&
      plant.modal.modes.size() > static_cast<size_t>(kMaxModes)) {
    a->Fail("plant.modes",
            "has " + std::to_string(plant.modal.modes.size()) +
                " modes, more than " + std::to_string(kMaxModes) + " (a " +
                text(2.0 * plant.modal.modes.size()) + "-state model)");
  }
  const double states = plant.states() + 2.0 * q;
  if (states > 2 * kMaxModes) {
    a->Fail("plant", "has " + text(states) + " states, more than " +
                         text(2 * kMaxModes));
  }
  if (samples * states * states > kMaxRunWork) {
    a->Fail(plant.kind == "modal" ? "plant.modes" : "plant",
            ": " + text(states) + " states over " + text(samples) +
                " samples is " + text(samples * states * states) +
                " multiply-adds per run, more than " + text(kMaxRunWork) +
                " (a smaller model, a longer sample_period or a shorter "
                "horizon)");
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
  r.plant.kind = "modal";
  r.plant.modal = plants::DefaultAntennaModel();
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

Disturbance DisturbanceOf(const Region& region) {
  Disturbance d;
  FromString(region.disturbance, &d.kind);
  d.settings = region.disturbance_model;
  return d;
}

}  // namespace adaptune::adaptive
