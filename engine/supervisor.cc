#include "engine/supervisor.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "adaptive/closed_loop.h"
#include "engine/clips.h"
#include "engine/hooke_jeeves.h"

namespace adaptune::engine {
namespace {

double L(double x, double y, double eps = 1e-12) {
  return std::abs(std::log((std::abs(x) + eps) / (std::abs(y) + eps)));
}

double SecondsSince(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

std::string Number(double x) {
  std::ostringstream out;
  out.precision(4);
  out << x;
  return out.str();
}

}  // namespace

std::string DefaultSupervisorRulesFile() {
  return RulesDirectory() + "/supervisor.clp";
}
std::string SupervisorVetoesFile() {
  return RulesDirectory() + "/supervisor_vetoes.clp";
}

adaptive::Signature ExpectedSignature(const adaptive::Region& region,
                                      const adaptive::ControllerParameters& S) {
  adaptive::ClosedLoop loop(region);
  const auto run = loop.Run(S, /*record_trace=*/true);
  const double from =
      0.5 * (region.performance.measure_from + region.simulation.horizon);
  std::vector<double> t, u;
  for (const auto& s : run.trace) {
    if (s.t < from) continue;
    t.push_back(s.t);
    u.push_back(s.u_p);
  }
  adaptive::Signature sig = adaptive::EffortSignature(t, u);
  sig.reference_omega =
      adaptive::ReferenceSettings::Of(region.reference.omega, 0);
  sig.reference_zeta =
      adaptive::ReferenceSettings::Of(region.reference.zeta, 0);
  return sig;
}

namespace {

// The poles of a model (the eigenvalues of A), by magnitude, then by
// imaginary part.
std::vector<std::complex<double>> Poles(const plants::LinearModel& m) {
  std::vector<std::complex<double>> p;
  if (m.A.rows() == 0) return p;
  const Eigen::EigenSolver<Eigen::MatrixXd> solver(m.A, false);
  for (Eigen::Index i = 0; i < m.A.rows(); ++i)
    p.push_back(solver.eigenvalues()[i]);
  std::sort(p.begin(), p.end(), [](const auto& x, const auto& y) {
    return std::abs(x) != std::abs(y) ? std::abs(x) < std::abs(y)
                                      : x.imag() < y.imag();
  });
  return p;
}

// The damping of a pole, -Re p / |p| (1 for a pole at 0).
double Damping(std::complex<double> p) {
  return std::abs(p) > 0.0 ? -p.real() / std::abs(p) : 1.0;
}

// The model's high-frequency gain: the first of D, C B, C A B, ... that is
// not zero, its Frobenius norm, and which one it is (n + 1: none).
std::pair<double, int> HighFrequencyGain(const plants::LinearModel& m) {
  if (m.D.norm() > 0.0) return {m.D.norm(), 0};
  Eigen::MatrixXd AkB = m.B;
  for (Eigen::Index k = 0; k < m.A.rows(); ++k) {
    const double g = (m.C * AkB).norm();
    if (g > 0.0) return {g, static_cast<int>(k) + 1};
    AkB = m.A * AkB;
  }
  return {0.0, static_cast<int>(m.A.rows()) + 1};
}

// Two linear plants of one kind and size: pole by pole (in the order above)
// 0.5 L(|p|) + 0.25 |its damping's change|, so that a complex pair counts
// as a mode does, plus L(high-frequency gain), or 1 more when that gain is
// another Markov parameter; 10 when the pole counts differ.
double PlantDistance(const plants::LinearModel& a,
                     const plants::LinearModel& b) {
  const auto pa = Poles(a), pb = Poles(b);
  if (pa.size() != pb.size()) return 10.0;
  double d = 0.0;
  for (size_t i = 0; i < pa.size(); ++i) {
    d += 0.5 * L(std::abs(pa[i]), std::abs(pb[i]), 1e-6) +
         0.25 * std::abs(Damping(pa[i]) - Damping(pb[i]));
  }
  const auto ga = HighFrequencyGain(a), gb = HighFrequencyGain(b);
  d += ga.second != gb.second ? 1.0 : L(ga.first, gb.first);
  return d;
}

}  // namespace

double DefinitionDistance(const adaptive::Region& a,
                          const adaptive::Region& b) {
  using adaptive::ReferenceSettings;
  double d = 0.0;
  const int q = std::min(a.outputs(), b.outputs());
  for (int i = 0; i < q; ++i) {
    d += L(ReferenceSettings::Of(a.reference.omega, i),
           ReferenceSettings::Of(b.reference.omega, i)) +
         L(ReferenceSettings::Of(a.reference.zeta, i),
           ReferenceSettings::Of(b.reference.zeta, i));
  }
  // Plants of other kinds or sizes are far apart; modal plants compare mode
  // by mode, the others pole by pole and by their gain.
  const bool same_kind =
      a.plant.kind == b.plant.kind && a.outputs() == b.outputs();
  if (!same_kind) d += 10.0;
  const auto& ma = a.plant.modal.modes;
  const auto& mb = b.plant.modal.modes;
  if (same_kind && a.plant.kind != "modal") {
    d += PlantDistance(a.plant.Model(), b.plant.Model());
  } else if (a.plant.kind != "modal" || b.plant.kind != "modal") {
  } else if (ma.size() != mb.size()) {
    d += 10.0;
  } else {
    for (size_t i = 0; i < ma.size(); ++i) {
      d += L(ma[i].frequency, mb[i].frequency) +
           0.5 * L(ma[i].damping, mb[i].damping, 1e-6);
    }
  }
  if (a.disturbance != b.disturbance) {
    d += 2.0;
  } else if (a.disturbance != "none") {
    d += L(a.disturbance_model.amplitude, b.disturbance_model.amplitude);
    if (a.disturbance == "sinusoid")
      d += L(a.disturbance_model.frequency, b.disturbance_model.frequency);
  }
  return d;
}

namespace {

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string Values(const std::vector<double>& v) {
  std::string out = v.size() == 1 ? "" : "[";
  for (size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + Number(v[i]);
  return out + (v.size() == 1 ? "" : "]");
}

// Per-output lists: equal when every output's value is (a single number
// stands for every output).
bool SamePerOutput(const std::vector<double>& a,
                   const std::vector<double>& b,
                   int q) {
  for (int i = 0; i < q; ++i) {
    if (adaptive::ReferenceSettings::Of(a, i) !=
        adaptive::ReferenceSettings::Of(b, i))
      return false;
  }
  return true;
}

}  // namespace

bool SameTask(const adaptive::Region& a,
              const adaptive::Region& b,
              std::string* why) {
  // x is a's value, y b's: "key y, not x" reads as b's difference.
  auto differ = [why](const std::string& key, const std::string& x,
                      const std::string& y) {
    if (why) *why = key + " " + y + ", not " + x;
    return false;
  };
  if (a.controller.kind != b.controller.kind)
    return differ("controller.kind", a.controller.kind, b.controller.kind);
  if (a.parameters.names() != b.parameters.names())
    return differ("parameters", "{" + Join(a.parameters.names()) + "}",
                  "{" + Join(b.parameters.names()) + "}");
  if (a.TunedNames() != b.TunedNames())
    return differ("controller.tuned", "{" + Join(a.TunedNames()) + "}",
                  "{" + Join(b.TunedNames()) + "}");
  if (a.plant.kind != b.plant.kind)
    return differ("plant.kind", a.plant.kind, b.plant.kind);
  if (a.outputs() != b.outputs() || a.plant.inputs() != b.plant.inputs())
    return differ(
        "plant size",
        std::to_string(a.plant.inputs()) + " x " + std::to_string(a.outputs()),
        std::to_string(b.plant.inputs()) + " x " + std::to_string(b.outputs()));
  const int q = a.outputs();
  const auto& ra = a.reference;
  const auto& rb = b.reference;
  if (ra.schedule.size() != rb.schedule.size())
    return differ("reference.command",
                  std::to_string(ra.schedule.size()) + " steps",
                  std::to_string(rb.schedule.size()) + " steps");
  for (size_t k = 0; k < ra.schedule.size(); ++k) {
    if (ra.schedule[k].t != rb.schedule[k].t ||
        !SamePerOutput(ra.schedule[k].value, rb.schedule[k].value, q))
      return differ(
          "reference.command step " + std::to_string(k + 1),
          Number(ra.schedule[k].t) + " s: " + Values(ra.schedule[k].value),
          Number(rb.schedule[k].t) + " s: " + Values(rb.schedule[k].value));
  }
  if (ra.schedule.empty() && !SamePerOutput(ra.command, rb.command, q))
    return differ("reference.command", Values(ra.command), Values(rb.command));
  if (ra.alternate != rb.alternate)
    return differ("reference.alternate", Number(ra.alternate),
                  Number(rb.alternate));
  if (!SamePerOutput(ra.y0, rb.y0, q))
    return differ("reference.y0", Values(ra.y0), Values(rb.y0));
  if (!SamePerOutput(ra.ydot0, rb.ydot0, q))
    return differ("reference.ydot0", Values(ra.ydot0), Values(rb.ydot0));
  if (a.plant.kind == "modal") {
    const auto& ma = a.plant.modal.modes;
    const auto& mb = b.plant.modal.modes;
    for (size_t i = 0; i < std::min(ma.size(), mb.size()); ++i) {
      if (ma[i].q0 != mb[i].q0 || ma[i].qdot0 != mb[i].qdot0)
        return differ("plant.modes[" + std::to_string(i) + "] initial state",
                      Values({ma[i].q0, ma[i].qdot0}),
                      Values({mb[i].q0, mb[i].qdot0}));
    }
  } else if (a.plant.kind == "state-space") {
    std::vector<double> xa = a.plant.x0, xb = b.plant.x0;
    const size_t n = std::max(xa.size(), xb.size());
    xa.resize(n, 0.0);
    xb.resize(n, 0.0);
    if (xa != xb) return differ("plant.x0", Values(xa), Values(xb));
  }
  if (a.simulation.horizon != b.simulation.horizon)
    return differ("simulation.horizon", Number(a.simulation.horizon),
                  Number(b.simulation.horizon));
  if (a.performance.measure_from != b.performance.measure_from)
    return differ("performance.measure_from",
                  Number(a.performance.measure_from),
                  Number(b.performance.measure_from));
  return true;
}

double SignatureDistance(const adaptive::Signature& o,
                         const adaptive::Signature& e) {
  return L(o.reference_omega, e.reference_omega) +
         L(o.reference_zeta, e.reference_zeta) + L(o.effort_rms, e.effort_rms) +
         std::min(o.effort_line_share, e.effort_line_share) *
             L(o.effort_frequency, e.effort_frequency);
}

std::vector<KnownRegion> LoadKnownRegions(const database::KnowledgeBase& kb,
                                          std::vector<std::string>* notes) {
  std::vector<KnownRegion> known;
  for (const auto& record : kb.ListRegions()) {
    // Regions of the closed loops adaptune simulates (the earlier form's
    // "antenna", or a plant kind); not an external evaluator's or a learning
    // task's.
    if (record.plant != "antenna" && record.plant != "modal" &&
        record.plant != "state-space" && record.plant != "transfer-function")
      continue;
    auto frame = kb.CurrentFrame(record.name, std::string("hooke-jeeves"));
    if (!frame) continue;
    KnownRegion k;
    try {
      k.region = adaptive::ParseRegion(
          record.definition, "region '" + record.name + "' in " + kb.path());
      k.optimum = k.region.parameters;
      for (const auto& [name, value] : frame->optimal_params)
        k.optimum.Set(name, value);
      k.expected = ExpectedSignature(k.region, k.optimum);
    } catch (const std::exception& e) {
      if (notes)
        notes->push_back("skipped region '" + record.name + "': " + e.what());
      continue;
    }
    k.frame = std::move(*frame);
    known.push_back(std::move(k));
  }
  return known;
}

struct Supervisor::Impl {
  std::vector<KnownRegion> known;
  adaptive::PerformanceWeights weights;
  SupervisorOptions options;
  ClipsEnvironment env;
  std::set<int64_t> loaded_frames;
  int active = -1;  // index into known
  // Each firing as it is recorded, flat (no allocation per firing): the
  // rule, the facts it matched (their indices in fired_facts, each fact
  // copied once into `log`) and the changes it made (in fired_changes).
  // TraceEntry values are made from them only when asked (firings(),
  // trace()), and their facts rendered as text only by trace().
  struct Fired {
    int window = 0;
    double t = 0.0;
    const char* rule = "";  // CLIPS's own name (the rules are never removed)
    size_t facts_begin = 0, facts_end = 0;
    size_t changes_begin = 0, changes_end = 0;
  };
  std::vector<Fired> fired;
  std::vector<long long> fired_facts;
  std::vector<ParameterChange> fired_changes;
  ClipsEnvironment::FactLog log;
  std::vector<TraceEntry> trace;  // fired[0, trace.size()) made into entries
  size_t rendered = 0;            // entries whose facts are text

  void MakeEntries() {
    for (size_t i = trace.size(); i < fired.size(); ++i) {
      const Fired& f = fired[i];
      TraceEntry& e = trace.emplace_back();
      e.window = f.window;
      e.t = f.t;
      e.rule = f.rule;
      e.changes.assign(fired_changes.begin() + f.changes_begin,
                       fired_changes.begin() + f.changes_end);
    }
  }
  void Render() {
    MakeEntries();
    std::unordered_map<long long, std::string> texts;  // each fact once
    for (; rendered < trace.size(); ++rendered) {
      const Fired& f = fired[rendered];
      for (size_t k = f.facts_begin; k < f.facts_end; ++k) {
        auto text = texts.find(fired_facts[k]);
        if (text == texts.end())
          text = texts.emplace(fired_facts[k], log.Text(fired_facts[k])).first;
        trace[rendered].facts.push_back(text->second);
      }
    }
  }
  void Forget() {
    fired.clear();
    fired_facts.clear();
    fired_changes.clear();
    log.Clear();
    trace.clear();
    rendered = 0;
  }
  std::optional<adaptive::Region> task;  // the region last announced
  long long last_change = 0;
  std::vector<RegionDecision> decisions;
  std::vector<std::string> notes;
  bool said_empty = false;
  bool vetoes_loaded = false;
  std::string announced;  // the announcement in force ("" when none)

  void LoadRules(const KnownRegion& r) {
    std::string rules =
        GenerateTuningRules(r.frame, weights, options.generation);
    // Generated rules veto their own proposals on the windows before the
    // region's entry and in tabu directions; any other text gets the
    // vetoes' rules beside it (once).
    if (!r.frame.rules.empty() && r.frame.rules != rules) {
      rules = r.frame.rules;
      if (!vetoes_loaded) {
        vetoes_loaded = true;
        // Supervisor rules of the user's own (--rules) that define vetoes of
        // these names keep theirs.
        const bool own_vetoes = env.EvalTrue(
            "(or (member$ no-tuning-on-windows-before-the-region "
            "(get-defrule-list)) (member$ drop-a-tabu-proposal "
            "(get-defrule-list)))");
        if (!own_vetoes) env.LoadFile(SupervisorVetoesFile());
        notes.push_back("the rules of frame " + std::to_string(r.frame.id) +
                        " (region '" + r.region.name +
                        "') are not those adaptune generates from the frame: " +
                        (own_vetoes
                             ? std::string("the supervisor rules' own vetoes "
                                           "drop what they propose on the "
                                           "windows before the region and in "
                                           "tabu directions")
                             : std::string("the supervisor's vetoes "
                                           "(kb/supervisor_vetoes.clp) are "
                                           "loaded beside them")));
      }
    }
    // The verdict on disk: every supervision of this knowledge base loads
    // the same texts.
    env.LoadString(rules,
                   "tuning rules of frame " + std::to_string(r.frame.id) +
                       " (region '" + r.region.name + "')",
                   /*keep_verdict_on_disk=*/true);
  }

  void Enter(int k,
             int window,
             double t,
             const std::string& how,
             double distance,
             const std::string& note) {
    const KnownRegion& r = known[k];
    if (loaded_frames.insert(r.frame.id).second) {
      for (const auto& [name, value] : r.frame.optimal_params) {
        env.AssertString("(optimum (region " + ClipsString(r.region.name) +
                         ") (parameter " + name + ") (value " +
                         ClipsNumber(value) + "))");
      }
      if (options.tuning_rules) LoadRules(r);
    }
    active = k;
    env.AssertString("(region-entered (window " + std::to_string(window) +
                     ") (region " + ClipsString(r.region.name) + ") (frame " +
                     std::to_string(r.frame.id) + ") (how " + how +
                     ") (distance " + ClipsNumber(distance) + "))");
    decisions.push_back(
        {window, t, r.region.name, r.frame.id, how, distance, note});
    if (!note.empty()) notes.push_back(note);
  }

  // Of two candidates at distances d and best_d, whether d wins: nearer by
  // more than 1e-9 (relative), or as near and the region in use (known is in
  // region-id order, so the first stored wins the remaining ties).
  bool Better(double d, int i, double best_d, int best) const {
    if (best < 0) return true;
    const double tie = 1e-9 * std::max(1.0, std::abs(best_d));
    if (d < best_d - tie) return true;
    return std::abs(d - best_d) <= tie && i == active && best != active;
  }

  void Announced(const adaptive::Region& region, int window, double t) {
    if (known.empty()) {
      SayEmpty();
      return;
    }
    if (region.name == announced) return;  // still in force
    announced = region.name;
    task = region;
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    std::string other_tasks;
    for (size_t i = 0; i < known.size(); ++i) {
      const int k = static_cast<int>(i);
      if (known[i].region.name == region.name) {
        best = k;
        best_d = 0.0;
        break;
      }
      std::string why;
      if (!SameTask(region, known[i].region, &why)) {
        other_tasks += (other_tasks.empty() ? "" : "; ") + std::string("'") +
                       known[i].region.name + "': " + why;
        continue;
      }
      const double d = DefinitionDistance(region, known[i].region);
      if (Better(d, k, best_d, best)) {
        best_d = d;
        best = k;
      }
    }
    if (best < 0) {
      const std::string kept = active >= 0 ? "keeping the frame of '" +
                                                 known[active].region.name + "'"
                                           : "keeping the starting parameters";
      decisions.push_back(
          {window, t, active >= 0 ? known[active].region.name : std::string(),
           active >= 0 ? known[active].frame.id : 0, "kept", 0.0, ""});
      notes.push_back("t = " + Number(t) + " s: region '" + region.name +
                      "' has no frame and no known region poses its task (" +
                      other_tasks + "); " + kept);
      return;
    }
    if (known[best].region.name == region.name) {
      Enter(best, window, t, "announced", 0.0, "");
    } else {
      Enter(best, window, t, "nearest", best_d,
            "t = " + Number(t) + " s: region '" + region.name +
                "' has no frame; using the nearest known region of its "
                "task, '" +
                known[best].region.name + "' (distance " + Number(best_d) +
                ")");
    }
  }

  void Identify(const adaptive::WindowReport& w) {
    announced.clear();
    if (known.empty()) {
      SayEmpty();
      return;
    }
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < known.size(); ++i) {
      const int k = static_cast<int>(i);
      if (task && !SameTask(*task, known[i].region)) continue;
      const double d = SignatureDistance(w.observed, known[i].expected);
      if (Better(d, k, best_d, best)) {
        best_d = d;
        best = k;
      }
    }
    if (best < 0) return;  // no known region poses the task: keep
    if (best == active) return;
    if (active >= 0) {
      const double current =
          SignatureDistance(w.observed, known[active].expected);
      if (!(best_d + options.switch_margin < current)) return;
    }
    Enter(best, w.index, w.t1, "identified", best_d,
          "t = " + Number(w.t1) + " s: the observed window matches region '" +
              known[best].region.name + "' (distance " + Number(best_d) +
              (active >= 0 ? ", current '" + known[active].region.name + "' " +
                                 Number(SignatureDistance(
                                     w.observed, known[active].expected))
                           : std::string()) +
              ")");
  }

  void SayEmpty() {
    if (said_empty) return;
    said_empty = true;
    notes.emplace_back(
        "the knowledge base holds no frame of a region of this task: the "
        "supervisor keeps the starting S (run `adaptune learn --scenario` "
        "first)");
  }

  // Each firing's trace entry, made as CLIPS is about to fire it, and the
  // changes its right-hand side asserted, read once it has run.
  struct Recorder : ClipsEnvironment::FiringObserver {
    Impl* impl = nullptr;
    int window = 0;
    double t = 0.0;
    std::vector<ParameterChange>* changes = nullptr;

    void Before(const ClipsEnvironment::Activation& next) override {
      Fired& f = impl->fired.emplace_back();
      f.window = window;
      f.t = t;
      f.rule = next.rule_name;
      f.facts_begin = f.facts_end = impl->fired_facts.size();
      f.changes_begin = f.changes_end = impl->fired_changes.size();
      // The matched facts are copied, not printed: trace() renders them. A
      // fact never changes (a modify asserts a new one), so one copy serves
      // every firing it matches. Without explain_facts nothing is kept.
      if (!impl->options.explain_facts) return;
      for (size_t i = 0; i < next.facts.size(); ++i) {
        impl->fired_facts.push_back(next.facts[i]);
        impl->log.Keep(next.facts[i], next.handles[i]);
      }
      f.facts_end = impl->fired_facts.size();
    }
    void After() override {
      for (const auto& c : impl->env.FactsOf("change", impl->last_change)) {
        impl->last_change = std::max(impl->last_change, c.index);
        ParameterChange p;
        p.parameter = c["parameter"].text();
        p.old_value = c["old"].number();
        p.new_value = c["new"].number();
        p.reason = c["reason"].text();
        // A format and its values (kb/supervisor.clp's change template): the
        // text made here, not in CLIPS.
        const auto values = c.slots.find("reason-values");
        if (values != c.slots.end() && !values->second.list().empty()) {
          try {
            p.reason = FormatLikeClips(p.reason, values->second.list());
          } catch (const RuleError& e) {
            throw RuleError(std::string("the reason of the change rule ") +
                            impl->fired.back().rule + " asserted: " + e.what());
          }
        }
        changes->push_back(p);
        impl->fired_changes.push_back(std::move(p));
      }
      impl->fired.back().changes_end = impl->fired_changes.size();
    }
  };

  std::vector<ParameterChange> Fire(int window, double t) {
    std::vector<ParameterChange> changes;
    Recorder recorder;
    recorder.impl = this;
    recorder.window = window;
    recorder.t = t;
    recorder.changes = &changes;
    env.RunObserved(options.max_firings_per_cycle, &recorder);
    const auto next = env.NextActivation();
    if (!next.rule.empty()) {
      throw RuleError("the supervisor's rules fired more than " +
                      std::to_string(options.max_firings_per_cycle) +
                      " times in one window (last: " + next.rule +
                      "): a rule keeps re-activating itself");
    }
    return changes;
  }
};

Supervisor::Supervisor(std::vector<KnownRegion> known,
                       const adaptive::ControllerParameters& start,
                       const adaptive::PerformanceWeights& weights,
                       const SupervisorOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->known = std::move(known);
  impl_->weights = weights;
  impl_->options = options;
  auto& env = impl_->env;
  env.LoadFile(options.rules_file.empty() ? DefaultSupervisorRulesFile()
                                          : options.rules_file);
  env.Reset();
  env.AssertString("(supervisor-settings (range " + ClipsNumber(options.range) +
                   "))");
  for (const auto& name : start.names()) {
    const double v = start.Get(name);
    const double floor = v / options.envelope, ceiling = v * options.envelope;
    env.AssertString(
        "(parameter (name " + name + ") (value " + ClipsNumber(v) + ") (low " +
        ClipsNumber(std::max(floor, v / options.range)) + ") (high " +
        ClipsNumber(std::min(ceiling, v * options.range)) + ") (floor " +
        ClipsNumber(floor) + ") (ceiling " + ClipsNumber(ceiling) + "))");
  }
}

Supervisor::~Supervisor() = default;

std::vector<ParameterChange> Supervisor::Start(
    const adaptive::Region* announced) {
  if (announced) {
    impl_->Announced(*announced, -1, 0.0);
  } else if (impl_->known.empty()) {
    impl_->SayEmpty();
  }
  return impl_->Fire(-1, 0.0);
}

std::vector<ParameterChange> Supervisor::Cycle(
    const adaptive::WindowReport& w, const adaptive::Region* announced) {
  if (!w.metrics) return {};
  const auto& m = *w.metrics;
  using Slot = ClipsEnvironment::Slot;
  impl_->env.Assert("window",
                    {Slot::Integer("index", w.index), Slot::Float("t", w.t1),
                     Slot::Float("rms", m.rms), Slot::Float("me", m.me),
                     Slot::Float("st", m.st), Slot::Float("pi", m.pi),
                     Slot::Symbol("settled", m.settled ? "yes" : "no")});
  if (announced) {
    impl_->Announced(*announced, w.index, w.t1);
  } else {
    impl_->Identify(w);
  }
  return impl_->Fire(w.index, w.t1);
}

const std::vector<TraceEntry>& Supervisor::trace() const {
  impl_->Render();
  return impl_->trace;
}
const std::vector<TraceEntry>& Supervisor::firings() const {
  impl_->MakeEntries();
  return impl_->trace;
}
void Supervisor::ForgetFirings() { impl_->Forget(); }
const std::vector<RegionDecision>& Supervisor::decisions() const {
  return impl_->decisions;
}
const std::vector<std::string>& Supervisor::notes() const {
  return impl_->notes;
}
std::string Supervisor::active_region() const {
  return impl_->active >= 0 ? impl_->known[impl_->active].region.name : "";
}

SupervisedScenario RunSupervisedScenario(const adaptive::Scenario& scenario,
                                         std::vector<KnownRegion> known,
                                         const SupervisorOptions& options,
                                         bool record_samples) {
  SupervisedScenario out;
  const auto& base = scenario.base;
  SupervisorOptions with_envelope = options;
  with_envelope.envelope = std::min(options.envelope, scenario.envelope);
  Supervisor supervisor(std::move(known), scenario.parameters,
                        base.performance.weights, with_envelope);
  // The region the scenario announces for window w, if it announces one then.
  std::vector<adaptive::Region> regions;
  for (int s = 0; s < static_cast<int>(scenario.segments.size()); ++s)
    regions.push_back(adaptive::ScenarioRegion(scenario, s));
  // The announcement in force for window w: its segment's region when the
  // scenario announces that segment, otherwise none.
  auto announced_for = [&](int w) -> const adaptive::Region* {
    if (w >= scenario.num_windows()) return nullptr;
    const int s = scenario.SegmentOfWindow(w);
    return scenario.segments[s].announced ? &regions[s] : nullptr;
  };

  adaptive::ScenarioRun supervised(scenario, scenario.parameters,
                                   record_samples);
  double simulation = 0.0, supervising = 0.0;
  auto apply = [&](const std::vector<ParameterChange>& changes) {
    for (const auto& c : changes)
      supervised.SetParameter(c.parameter, c.new_value);
  };
  auto s0 = std::chrono::steady_clock::now();
  apply(supervisor.Start(announced_for(0)));
  supervising += SecondsSince(s0);
  while (!supervised.done()) {
    auto r0 = std::chrono::steady_clock::now();
    auto w = supervised.NextWindow();
    simulation += SecondsSince(r0);
    auto c0 = std::chrono::steady_clock::now();
    apply(supervisor.Cycle(w, announced_for(w.index + 1)));
    supervising += SecondsSince(c0);
    out.supervised.push_back(std::move(w));
  }
  auto f0 = std::chrono::steady_clock::now();
  adaptive::ScenarioRun fixed(scenario, scenario.parameters, record_samples);
  while (!fixed.done()) out.fixed.push_back(fixed.NextWindow());
  simulation += SecondsSince(f0);
  out.trace = supervisor.trace();  // facts rendered when explain_facts
  out.decisions = supervisor.decisions();
  out.notes = supervisor.notes();
  out.supervised_samples = supervised.trace();
  out.fixed_samples = fixed.trace();
  out.supervisor_seconds = supervising;
  out.simulation_seconds = simulation;
  return out;
}

}  // namespace adaptune::engine
