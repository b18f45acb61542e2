// Gao et al.'s Hooke-Jeeves (the CLIPS rules of kb/hooke_jeeves.clp) against
// NLopt's derivative-free methods on the antenna problem and on 4-D test
// functions.
//   build/bench/optimizer_comparison [budget]
// Score (Moré and Wild's data-profile test): the number of evaluations after
// which a method has found f <= f_L + tau (f(x0) - f_L), tau = 0.01, where f_L
// is the best value any method found within the budget; "-" when a method never
// gets there. A failed antenna run counts as PI = 1e3 for NLopt (the rules
// count it as +infinity).

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <nlopt.hpp>
#include <string>
#include <vector>

#include "adaptive/region.h"
#include "engine/hooke_jeeves.h"
#include "engine/learn_session.h"

namespace {

using namespace adaptune;
using Objective = std::function<double(const std::vector<double>&)>;

struct Problem {
  std::string name;
  std::vector<double> x0;
  Objective f;
};

struct Trace {
  std::vector<double> values;  // f of every evaluation, in order
  double best() const {
    double b = std::numeric_limits<double>::infinity();
    for (double v : values) b = std::min(b, v);
    return b;
  }
};

Trace RunHookeJeeves(const Problem& p,
                     int budget,
                     const std::string& strategy) {
  Trace t;
  std::vector<engine::ParameterSpec> specs;
  for (size_t i = 0; i < p.x0.size(); ++i) {
    std::string name = "x";
    name += std::to_string(i + 1);
    // The box every method gets (Box below): the sign of the start, 100 x
    // |x0| on the other side.
    config::ParameterLimits box;
    const double a = std::abs(p.x0[i]);
    box.lower = p.x0[i] > 0 ? 0.0 : -100 * a;
    box.upper = p.x0[i] > 0 ? 100 * a : 0.0;
    specs.push_back({name, p.x0[i], box});
  }
  engine::HookeJeevesOptions o;
  o.max_evaluations = budget;
  o.strategy = strategy;
  engine::RunHookeJeeves(specs, o, [&](const engine::Experiment& e) {
    engine::ExperimentOutcome out;
    out.pi = p.f(e.values);
    out.ok = std::isfinite(out.pi);
    out.status = out.ok ? "ok" : "failed";
    t.values.push_back(out.ok ? out.pi : 1e3);
    return out;
  });
  return t;
}

Trace RunNlopt(const Problem& p, nlopt::algorithm algorithm, int budget) {
  Trace t;
  const unsigned n = static_cast<unsigned>(p.x0.size());
  nlopt::opt opt(algorithm, n);
  std::vector<double> lower(n), upper(n), step(n);
  for (unsigned i = 0; i < n; ++i) {
    // The same box the Hooke-Jeeves rules get: the sign of the start is kept
    // (zero is a bound); 100 x |x0| on the other side.
    const double a = std::abs(p.x0[i]);
    lower[i] = p.x0[i] > 0 ? 0.0 : -100 * a;
    upper[i] = p.x0[i] > 0 ? 100 * a : 0.0;
    step[i] = 0.1 * a;  // 10 % of the start, as the rules' first step
  }
  opt.set_lower_bounds(lower);
  opt.set_upper_bounds(upper);
  opt.set_initial_step(step);
  opt.set_maxeval(budget);
  opt.set_ftol_abs(1e-12);
  struct Data {
    const Problem* p;
    Trace* t;
  } data{&p, &t};
  opt.set_min_objective(
      [](const std::vector<double>& x, std::vector<double>&, void* d) {
        auto* dd = static_cast<Data*>(d);
        double v = dd->p->f(x);
        if (!std::isfinite(v)) v = 1e3;
        dd->t->values.push_back(v);
        return v;
      },
      &data);
  std::vector<double> x = p.x0;
  double f = 0;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // Stopped early (roundoff, forced stop): what it evaluated still counts.
  }
  return t;
}

int EvaluationsToSolve(const Trace& t, double f0, double fL, double tau) {
  const double target = fL + tau * (f0 - fL);
  for (size_t k = 0; k < t.values.size(); ++k) {
    if (t.values[k] <= target) return static_cast<int>(k + 1);
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  const int budget = argc > 1 ? std::atoi(argv[1]) : 2000;
  nlopt::srand(20261212);  // PRAXIS draws random numbers: a fixed seed makes
                           // the table repeatable
  const auto region = adaptive::DefaultAntennaRegion();
  const auto antenna = engine::RegionExperimenter(region);
  std::vector<Problem> problems = {
      {"antenna PI",
       {0.5, 6.0, 50.0, 50.0},
       [&](const std::vector<double>& x) {
         const auto o = antenna({0, x, ""});
         return o.ok ? o.pi : std::numeric_limits<double>::infinity();
       }},
      {"Rosenbrock 4-D",
       {0.5, 2.0, 1.5, 0.7},
       [](const std::vector<double>& x) {
         double s = 0;
         for (int i = 0; i < 3; ++i)
           s += 100 * std::pow(x[i + 1] - x[i] * x[i], 2) +
                std::pow(1 - x[i], 2);
         return s;
       }},
      {"rotated quadratic 4-D (cond 1e3)",
       {1.0, 1.0, 1.0, 1.0},
       [](const std::vector<double>& x) {
         // f = sum_i lambda_i (q_i . (x - c))^2 with an orthonormal q (a
         // Householder reflection).
         const double c[4] = {2.0, 3.0, 0.5, 1.5},
                      lambda[4] = {1.0, 10.0, 100.0, 1000.0};
         const double v[4] = {0.5, 0.5, 0.5, 0.5};
         double s = 0;
         for (int i = 0; i < 4; ++i) {
           double qi = 0;
           for (int j = 0; j < 4; ++j)
             qi += ((i == j ? 1.0 : 0.0) - 2 * v[i] * v[j]) * (x[j] - c[j]);
           s += lambda[i] * qi * qi;
         }
         return s;
       }},
      {"Wood 4-D",
       {2.0, 0.5, 2.0, 0.5},
       [](const std::vector<double>& x) {
         return 100 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1 - x[0], 2) +
                90 * std::pow(x[3] - x[2] * x[2], 2) + std::pow(1 - x[2], 2) +
                10.1 * (std::pow(x[1] - 1, 2) + std::pow(x[3] - 1, 2)) +
                19.8 * (x[1] - 1) * (x[3] - 1);
       }},
  };
  struct Method {
    std::string name;
    std::function<Trace(const Problem&)> run;
  };
  std::vector<Method> methods = {
      {"Hooke-Jeeves, Gao (kb/)",
       [&](const Problem& p) { return RunHookeJeeves(p, budget, "gao"); }},
      {"Hooke-Jeeves, parabolic (kb/)",
       [&](const Problem& p) {
         return RunHookeJeeves(p, budget, "parabolic");
       }},
      {"model (kb/)",
       [&](const Problem& p) { return RunHookeJeeves(p, budget, "model"); }},
      {"NLopt BOBYQA",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_BOBYQA, budget); }},
      {"NLopt Sbplx",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_SBPLX, budget); }},
      {"NLopt PRAXIS",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_PRAXIS, budget); }},
      {"NLopt COBYLA",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_COBYLA, budget); }},
      {"NLopt Nelder-Mead",
       [&](const Problem& p) {
         return RunNlopt(p, nlopt::LN_NELDERMEAD, budget);
       }},
  };
  std::printf(
      "budget %d evaluations; score = evaluations to reach f_L + 0.01 (f(x0) - "
      "f_L)\n\n",
      budget);
  for (const auto& p : problems) {
    std::vector<Trace> traces;
    for (const auto& m : methods) traces.push_back(m.run(p));
    const double f0 = p.f(p.x0);
    double fL = std::numeric_limits<double>::infinity();
    for (const auto& t : traces) fL = std::min(fL, t.best());
    std::printf("%s: f(x0) = %.6g, f_L = %.6g\n", p.name.c_str(), f0, fL);
    std::printf("  %-30s %12s %12s %14s %14s\n", "method", "evaluations",
                "score", "to 1.01 f_L", "best f");
    for (size_t i = 0; i < methods.size(); ++i) {
      const int score = EvaluationsToSolve(traces[i], f0, fL, 0.01);
      // The literal reading "best PI + 1 %": f <= 1.01 f_L (meaningful where
      // f_L > 0: the antenna).
      const int within =
          fL > 0 ? EvaluationsToSolve(traces[i], fL, 1.01 * fL, 0.0) : -1;
      std::printf("  %-30s %12zu %12s %14s %14.6g\n", methods[i].name.c_str(),
                  traces[i].values.size(),
                  score < 0 ? "-" : std::to_string(score).c_str(),
                  within < 0 ? "-" : std::to_string(within).c_str(),
                  traces[i].best());
    }
    std::printf("\n");
  }
  return 0;
}
