#include "engine/evaluator_region.h"

#include <cctype>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace adaptune::engine {

void EvaluatorRegion::Serialize(config::Archive* a) {
  a->Visit("name", &name, "the operating region's name (the database key)");
  a->Visit("description", &description, "free text");
  a->Visit("disturbance", &disturbance, "disturbance type of the region");
  if (name.empty()) a->Fail("name", "must not be empty");
  a->VisitParameters("parameters", &parameters,
                     "the tuned parameters: a starting value, or {initial, "
                     "lower, upper, scale}");
  if (parameters.empty() && !definition_only)
    a->Fail("parameters", "needs at least one parameter");
  for (const auto& p : parameters) {
    // A parameter name is a CLIPS symbol and a bare TOML key.
    bool ok = !p.name.empty() &&
              std::isalpha(static_cast<unsigned char>(p.name[0]));
    for (char c : p.name)
      ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' ||
                  c == '-');
    if (!ok)
      a->Fail("parameters", "name '" + p.name +
                                "' must start with a letter and hold only "
                                "letters, digits, _ or -");
  }
  struct Evaluator {
    EvaluatorRegion* r;
    void Serialize(config::Archive* b) {
      b->Visit("command", &r->command,
               "run once through /bin/sh -c; JSON lines on stdin / stdout");
      b->Visit("timeout_s", &r->timeout_s, "seconds one experiment may take");
      // Written only when changed, so that existing regions keep their text.
      if (b->is_reader() || r->max_reply_mib != 64.0) {
        b->Visit("max_reply_mib", &r->max_reply_mib,
                 "the longest answer line, MiB; a longer one fails the trial");
      }
      if (r->command.empty()) b->Fail("command", "must not be empty");
      if (!(r->timeout_s > 0.0) || !std::isfinite(r->timeout_s))
        b->Fail("timeout_s", "must be positive");
      if (!(r->max_reply_mib > 0.0) || !(r->max_reply_mib <= 4096.0))
        b->Fail("max_reply_mib", "must be a positive number of MiB, at most 4096");
    }
  } evaluator{this};
  a->VisitTable("evaluator", &evaluator, "the external process (INTERFACE.md)");
  if (a->is_reader() && command.empty())
    a->Fail("evaluator", "is missing: an evaluator region needs its command");
  struct Performance {
    adaptive::PerformanceWeights* w;
    void Serialize(config::Archive* b) {
      struct Weights {
        adaptive::PerformanceWeights* w;
        void Serialize(config::Archive* c) {
          c->Visit("rms", &w->rms, "w1");
          c->Visit("me", &w->me, "w2");
          c->Visit("st", &w->st, "w3");
          for (const auto& [key, x] : {std::pair<const char*, double>{"rms", w->rms},
                                       {"me", w->me},
                                       {"st", w->st}}) {
            if (!(x >= 0.0) || !std::isfinite(x))
              c->Fail(key, "must be a number >= 0");
          }
        }
      } weights{w};
      b->VisitTable("weights", &weights, "PI = rms RMS + me ME + st ST");
    }
  } performance{&weights};
  a->VisitTable("performance", &performance,
                "how PI weighs the evaluator's metrics");
  a->VisitTable("search", &search,
                "how `adaptune learn` searches (the command line overrides)");
}

std::vector<double> EvaluatorRegion::Initial() const {
  std::vector<double> values;
  for (const auto& p : parameters) values.push_back(p.initial);
  return values;
}

bool IsEvaluatorRegionFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return config::HasTopLevelKey(text.str(), path, "evaluator");
}

EvaluatorRegion LoadEvaluatorRegion(const std::string& path) {
  EvaluatorRegion r;
  config::ReadTomlFile(path, [&r](config::Archive* a) { r.Serialize(a); });
  return r;
}

EvaluatorRegion ParseEvaluatorRegion(const std::string& toml_text,
                                     const std::string& source) {
  EvaluatorRegion r;
  config::ReadToml(toml_text, source,
                   [&r](config::Archive* a) { r.Serialize(a); });
  return r;
}

std::string EvaluatorRegionToToml(const EvaluatorRegion& region,
                                  bool with_parameters) {
  EvaluatorRegion copy = region;
  std::set<std::string> omit;
  if (!with_parameters) {
    omit.insert("parameters");
    omit.insert("search");
  }
  return config::WriteToml([&copy](config::Archive* a) { copy.Serialize(a); },
                           omit);
}

EvaluatorRegion ParseEvaluatorDefinition(
    const std::string& toml_text,
    const std::string& source,
    std::vector<config::TunedParameter> parameters) {
  EvaluatorRegion r;
  r.definition_only = true;
  config::ReadToml(toml_text, source,
                   [&r](config::Archive* a) { r.Serialize(a); });
  r.definition_only = false;
  r.parameters = std::move(parameters);
  return r;
}

}  // namespace adaptune::engine
