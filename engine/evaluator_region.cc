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
  a->VisitNamedNumbers("parameters", &parameters,
                       "the tuned parameters and their starting values");
  if (parameters.empty()) a->Fail("parameters", "needs at least one parameter");
  for (const auto& [p, v] : parameters) {
    // A parameter name is a CLIPS symbol and a bare TOML key.
    bool ok = !p.empty() && std::isalpha(static_cast<unsigned char>(p[0]));
    for (char c : p)
      ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' ||
                  c == '-');
    if (!ok)
      a->Fail("parameters", "name '" + p +
                                "' must start with a letter and hold only "
                                "letters, digits, _ or -");
    if (!std::isfinite(v)) a->Fail("parameters", "'" + p + "' must be finite");
  }
  struct Evaluator {
    EvaluatorRegion* r;
    void Serialize(config::Archive* b) {
      b->Visit("command", &r->command,
               "run once through /bin/sh -c; JSON lines on stdin / stdout");
      b->Visit("timeout_s", &r->timeout_s, "seconds one experiment may take");
      if (r->command.empty()) b->Fail("command", "must not be empty");
      if (!(r->timeout_s > 0.0) || !std::isfinite(r->timeout_s))
        b->Fail("timeout_s", "must be positive");
    }
  } evaluator{this};
  a->VisitTable("evaluator", &evaluator, "the external process (INTERFACE.md)");
  struct Performance {
    adaptive::PerformanceWeights* w;
    void Serialize(config::Archive* b) {
      struct Weights {
        adaptive::PerformanceWeights* w;
        void Serialize(config::Archive* c) {
          c->Visit("rms", &w->rms, "w1");
          c->Visit("me", &w->me, "w2");
          c->Visit("st", &w->st, "w3");
          for (double x : {w->rms, w->me, w->st}) {
            if (!(x >= 0.0)) c->Fail("rms", "weights must be >= 0");
          }
        }
      } weights{w};
      b->VisitTable("weights", &weights, "PI = rms RMS + me ME + st ST");
    }
  } performance{&weights};
  a->VisitTable("performance", &performance,
                "how PI weighs the evaluator's metrics");
}

bool IsEvaluatorRegionFile(const std::string& path) {
  // Read leniently just to look for the table: the strict reader runs next and
  // reports errors.
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const auto first = line.find_first_not_of(" \t");
    if (first != std::string::npos &&
        line.compare(first, 11, "[evaluator]") == 0)
      return true;
  }
  return false;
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
  if (!with_parameters) omit.insert("parameters");
  return config::WriteToml([&copy](config::Archive* a) { copy.Serialize(a); },
                           omit);
}

}  // namespace adaptune::engine
