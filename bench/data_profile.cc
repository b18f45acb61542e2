// How many experiments each search needs: the rule strategies of kb/ (gao,
// parabolic, model) against NLopt's BOBYQA, NEWUOA, Sbplx, Nelder-Mead and
// PRAXIS on sixteen problems of Moré, Garbow and Hillstrom (1981, "Testing
// unconstrained optimization software", ACM TOMS 7), n = 2 to 6, from their
// published starting points, and on the antenna.
//   build/bench/data_profile [BUDGET [METHOD]]     (default 1000, all)
//   build/bench/data_profile antenna-steps [BUDGET]  (the antenna alone, from
//                                                     four first steps)
// With METHOD (a name of the tables' first column, e.g. "model (kb/)"), only
// that method runs and f_L is the lower of f* and what it found.
// ADAPTUNE_PROFILE_TRACE=1 prints the rule strategies' every experiment
// (number, purpose, point, f) on standard error.
//
// The rule strategies run as a user's evaluator region does: an
// EvaluatorProblem with unbounded parameters, a learning session journaled
// into a scratch SQLite knowledge base, the experiment a C++ callable that
// returns rms = f(x) under the PI weights {1, 0, 0}. Repeated points cost no
// experiment (the session answers them from the journal); every NLopt call
// counts. Every method starts at x0 with the rules' first step, 0.1 x the
// parameter's scale (|x0_i|, or 1 where x0_i = 0), and runs until its own
// stopping test or the budget: the rules with pi_tolerance 1e-14 and
// step_tolerance 1e-10, NLopt with xtol_rel 1e-12 (tight for all, so the
// budget is what stops them).
//
// Moré and Wild's data profile (2009): a problem is solved by a method within
// k experiments at tolerance tau when one of its first k experiments has
//   f <= f_L + tau (f(x0) - f_L),
// f_L the lowest f any method found on that problem within the budget.

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlopt.hpp>
#include <string>
#include <vector>

#include "adaptive/region.h"
#include "database/knowledge_base.h"
#include "engine/evaluator_region.h"
#include "engine/learn_session.h"
#include "engine/process_evaluator.h"

namespace {

using namespace adaptune;
using Vector = std::vector<double>;

struct Problem {
  std::string name;
  Vector x0;
  double f_star;  // published optimum (a local one where so stated)
  std::function<double(const Vector&)> f;
};

double SumOfSquares(const Vector& r) {
  double s = 0.0;
  for (double v : r) s += v * v;
  return s;
}

std::vector<Problem> MoreGarbowHillstrom() {
  const double pi = std::acos(-1.0);
  std::vector<Problem> p;
  p.push_back({"Rosenbrock (n=2)", {-1.2, 1.0}, 0.0, [](const Vector& x) {
                 return SumOfSquares({10 * (x[1] - x[0] * x[0]), 1 - x[0]});
               }});
  p.push_back(
      {"Freudenstein-Roth (n=2)", {0.5, -2.0}, 48.9842, [](const Vector& x) {
         return SumOfSquares({-13 + x[0] + ((5 - x[1]) * x[1] - 2) * x[1],
                              -29 + x[0] + ((x[1] + 1) * x[1] - 14) * x[1]});
       }});
  p.push_back(
      {"Powell badly scaled (n=2)", {0.0, 1.0}, 0.0, [](const Vector& x) {
         return SumOfSquares({1e4 * x[0] * x[1] - 1,
                              std::exp(-x[0]) + std::exp(-x[1]) - 1.0001});
       }});
  p.push_back(
      {"Brown badly scaled (n=2)", {1.0, 1.0}, 0.0, [](const Vector& x) {
         return SumOfSquares({x[0] - 1e6, x[1] - 2e-6, x[0] * x[1] - 2});
       }});
  p.push_back({"Beale (n=2)", {1.0, 1.0}, 0.0, [](const Vector& x) {
                 const double y[3] = {1.5, 2.25, 2.625};
                 Vector r;
                 for (int i = 1; i <= 3; ++i)
                   r.push_back(y[i - 1] - x[0] * (1 - std::pow(x[1], i)));
                 return SumOfSquares(r);
               }});
  p.push_back({"Jennrich-Sampson (n=2, m=10)",
               {0.3, 0.4},
               124.362,
               [](const Vector& x) {
                 Vector r;
                 for (int i = 1; i <= 10; ++i)
                   r.push_back(2 + 2 * i -
                               (std::exp(i * x[0]) + std::exp(i * x[1])));
                 return SumOfSquares(r);
               }});
  p.push_back(
      {"helical valley (n=3)", {-1.0, 0.0, 0.0}, 0.0, [pi](const Vector& x) {
         double theta = x[0] > 0   ? std::atan(x[1] / x[0]) / (2 * pi)
                        : x[0] < 0 ? std::atan(x[1] / x[0]) / (2 * pi) + 0.5
                                   : (x[1] >= 0 ? 0.25 : -0.25);
         return SumOfSquares({10 * (x[2] - 10 * theta),
                              10 * (std::hypot(x[0], x[1]) - 1), x[2]});
       }});
  p.push_back({"Bard (n=3)", {1.0, 1.0, 1.0}, 8.21487e-3, [](const Vector& x) {
                 const double y[15] = {0.14, 0.18, 0.22, 0.25, 0.29,
                                       0.32, 0.35, 0.39, 0.37, 0.58,
                                       0.73, 0.96, 1.34, 2.10, 4.39};
                 Vector r;
                 for (int i = 1; i <= 15; ++i) {
                   const double u = i, v = 16 - i, w = std::min(u, v);
                   r.push_back(y[i - 1] - (x[0] + u / (v * x[1] + w * x[2])));
                 }
                 return SumOfSquares(r);
               }});
  p.push_back(
      {"Gaussian (n=3)", {0.4, 1.0, 0.0}, 1.12793e-8, [](const Vector& x) {
         const double y[15] = {0.0009, 0.0044, 0.0175, 0.0540, 0.1295,
                               0.2420, 0.3521, 0.3989, 0.3521, 0.2420,
                               0.1295, 0.0540, 0.0175, 0.0044, 0.0009};
         Vector r;
         for (int i = 1; i <= 15; ++i) {
           const double t = (8.0 - i) / 2.0;
           r.push_back(x[0] * std::exp(-x[1] * (t - x[2]) * (t - x[2]) / 2) -
                       y[i - 1]);
         }
         return SumOfSquares(r);
       }});
  p.push_back({"Box three-dimensional (n=3, m=10)",
               {0.0, 10.0, 20.0},
               0.0,
               [](const Vector& x) {
                 Vector r;
                 for (int i = 1; i <= 10; ++i) {
                   const double t = 0.1 * i;
                   r.push_back(std::exp(-t * x[0]) - std::exp(-t * x[1]) -
                               x[2] * (std::exp(-t) - std::exp(-10 * t)));
                 }
                 return SumOfSquares(r);
               }});
  p.push_back({"Powell singular (n=4)",
               {3.0, -1.0, 0.0, 1.0},
               0.0,
               [](const Vector& x) {
                 return SumOfSquares(
                     {x[0] + 10 * x[1], std::sqrt(5.0) * (x[2] - x[3]),
                      (x[1] - 2 * x[2]) * (x[1] - 2 * x[2]),
                      std::sqrt(10.0) * (x[0] - x[3]) * (x[0] - x[3])});
               }});
  p.push_back(
      {"Wood (n=4)", {-3.0, -1.0, -3.0, -1.0}, 0.0, [](const Vector& x) {
         return SumOfSquares({10 * (x[1] - x[0] * x[0]), 1 - x[0],
                              std::sqrt(90.0) * (x[3] - x[2] * x[2]), 1 - x[2],
                              std::sqrt(10.0) * (x[1] + x[3] - 2),
                              (x[1] - x[3]) / std::sqrt(10.0)});
       }});
  p.push_back({"Kowalik-Osborne (n=4)",
               {0.25, 0.39, 0.415, 0.39},
               3.07505e-4,
               [](const Vector& x) {
                 const double y[11] = {0.1957, 0.1947, 0.1735, 0.1600,
                                       0.0844, 0.0627, 0.0456, 0.0342,
                                       0.0323, 0.0235, 0.0246};
                 const double u[11] = {4.0,   2.0, 1.0,    0.5,    0.25,  0.167,
                                       0.125, 0.1, 0.0833, 0.0714, 0.0625};
                 Vector r;
                 for (int i = 0; i < 11; ++i)
                   r.push_back(y[i] - x[0] * (u[i] * u[i] + u[i] * x[1]) /
                                          (u[i] * u[i] + u[i] * x[2] + x[3]));
                 return SumOfSquares(r);
               }});
  p.push_back({"Brown-Dennis (n=4, m=20)",
               {25.0, 5.0, -5.0, -1.0},
               85822.2,
               [](const Vector& x) {
                 Vector r;
                 for (int i = 1; i <= 20; ++i) {
                   const double t = i / 5.0;
                   const double a = x[0] + t * x[1] - std::exp(t);
                   const double b = x[2] + x[3] * std::sin(t) - std::cos(t);
                   r.push_back(a * a + b * b);
                 }
                 return SumOfSquares(r);
               }});
  p.push_back({"penalty I (n=4)",
               {1.0, 2.0, 3.0, 4.0},
               2.24998e-5,
               [](const Vector& x) {
                 Vector r;
                 double s = 0.0;
                 for (double v : x) {
                   r.push_back(std::sqrt(1e-5) * (v - 1));
                   s += v * v;
                 }
                 r.push_back(s - 0.25);
                 return SumOfSquares(r);
               }});
  p.push_back({"Biggs EXP6 (n=6, m=13)",
               {1.0, 2.0, 1.0, 1.0, 1.0, 1.0},
               5.65565e-3,
               [](const Vector& x) {
                 Vector r;
                 for (int i = 1; i <= 13; ++i) {
                   const double t = 0.1 * i;
                   const double y = std::exp(-t) - 5 * std::exp(-10 * t) +
                                    3 * std::exp(-4 * t);
                   r.push_back(x[2] * std::exp(-t * x[0]) -
                               x[3] * std::exp(-t * x[1]) +
                               x[5] * std::exp(-t * x[4]) - y);
                 }
                 return SumOfSquares(r);
               }});
  return p;
}

// f of every experiment, in order.
using Trace = std::vector<double>;

double Best(const Trace& t, size_t within) {
  double b = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < t.size() && k < within; ++k) b = std::min(b, t[k]);
  return b;
}

double StepScale(double x0) { return x0 != 0.0 ? std::abs(x0) : 1.0; }

// A failed or non-finite experiment: what the NLopt methods see instead.
constexpr double kFailed = 1e30;

class ScratchDirectory {
 public:
  ScratchDirectory() {
    std::string t =
        (std::filesystem::temp_directory_path() / "adaptune-profile-XXXXXX")
            .string();
    if (mkdtemp(t.data()) == nullptr) throw std::runtime_error("mkdtemp");
    path_ = t;
  }
  ~ScratchDirectory() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// A learning session on `problem`, its experiments `f` (non-finite: failed).
Trace RunSession(const engine::LearningProblem& problem,
                 const std::function<double(const Vector&)>& f,
                 const std::string& strategy,
                 int budget,
                 const ScratchDirectory& scratch,
                 double first_step = 0.1,
                 int restarts = 0) {
  static int sessions = 0;
  auto kb = database::KnowledgeBase::Open(
      (scratch.path() / ("kb" + std::to_string(++sessions) + ".sqlite"))
          .string());
  engine::LearnOptions options;
  options.search.strategy = strategy;
  options.search.max_evaluations = budget;
  options.search.initial_step = first_step;
  options.search.pi_tolerance = 1e-14;
  options.search.step_tolerance = 1e-10;
  options.search.restarts = restarts;
  const adaptive::PerformanceWeights weights{1.0, 0.0, 0.0};
  Trace t;
  engine::RunLearningSession(
      &kb, problem,
      [&](const engine::Experiment& e) {
        const double v = f(e.values);
        if (std::getenv("ADAPTUNE_PROFILE_TRACE")) {
          std::fprintf(stderr, "%zu %s", t.size() + 1, e.purpose.c_str());
          for (double x : e.values) std::fprintf(stderr, " %.6g", x);
          std::fprintf(stderr, " -> %.6g\n", v);
        }
        t.push_back(std::isfinite(v) ? v : kFailed);
        if (!std::isfinite(v)) {
          engine::ExperimentOutcome o;
          o.ok = false;
          o.status = "failed";
          return o;
        }
        return engine::MetricsOutcome(v, 0.0, 0.0, weights);
      },
      options);
  return t;
}

// The problem as a user's evaluator region with unbounded parameters.
Trace RunRules(const Problem& p,
               const std::string& strategy,
               int budget,
               const ScratchDirectory& scratch) {
  engine::EvaluatorRegion region;
  region.name = "profile";
  region.command = engine::kProgramCallableCommand;
  for (size_t i = 0; i < p.x0.size(); ++i) {
    std::string name = "x";  // appended: GCC 12 warns (-Wrestrict) on "x" + s
    name += std::to_string(i + 1);
    region.parameters.push_back({name, p.x0[i], {}});
  }
  region.weights = {1.0, 0.0, 0.0};
  return RunSession(engine::EvaluatorProblem(region), p.f, strategy, budget,
                    scratch);
}

Trace RunNlopt(const Problem& p,
               nlopt::algorithm algorithm,
               int budget,
               const Vector& lower = {},
               Vector* best_x = nullptr,
               double first_step = 0.1) {
  const unsigned n = static_cast<unsigned>(p.x0.size());
  nlopt::opt opt(algorithm, n);
  if (!lower.empty()) opt.set_lower_bounds(lower);
  Vector step(n);
  for (unsigned i = 0; i < n; ++i) step[i] = first_step * StepScale(p.x0[i]);
  opt.set_initial_step(step);
  opt.set_maxeval(budget);
  opt.set_xtol_rel(1e-12);
  struct Data {
    const Problem* p;
    Trace t;
    Vector best_x;
  } data{&p, {}, p.x0};
  opt.set_min_objective(
      [](const Vector& x, Vector&, void* d) {
        auto* dd = static_cast<Data*>(d);
        double v = dd->p->f(x);
        if (!std::isfinite(v)) v = kFailed;
        if (dd->t.empty() || v < Best(dd->t, dd->t.size())) dd->best_x = x;
        dd->t.push_back(v);
        return v;
      },
      &data);
  Vector x = p.x0;
  double f = 0;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // Stopped by roundoff or a forced stop: what it evaluated still counts.
  }
  if (best_x != nullptr) *best_x = data.best_x;
  return data.t;
}

int ToSolve(const Trace& t, double f0, double fL, double tau) {
  const double target = fL + tau * (f0 - fL);
  for (size_t k = 0; k < t.size(); ++k)
    if (t[k] <= target) return static_cast<int>(k + 1);
  return -1;
}

// The antenna as the rules see it (the built-in region, Gao et al.'s S0,
// every parameter's declared lower bound 0) and as a function for NLopt.
struct Antenna {
  engine::LearningProblem problem =
      engine::RegionProblem(adaptive::DefaultAntennaRegion());
  engine::Experimenter experiment =
      engine::RegionExperimenter(adaptive::DefaultAntennaRegion());
  Problem f{"antenna", Start(problem), 0.0, [this](const Vector& x) {
              const auto o = experiment({0, x, ""});
              return o.ok ? o.pi : std::numeric_limits<double>::infinity();
            }};
  Antenna() = default;
  Antenna(const Antenna&) = delete;  // f calls this one's experiment

 private:
  static Vector Start(const engine::LearningProblem& p) {
    Vector s0;
    for (const auto& q : p.parameters) s0.push_back(q.initial);
    return s0;
  }
};

// `data_profile antenna-steps [BUDGET]`: the antenna from first steps of 0.1,
// 0.3, 1 and 3 x each parameter's value, every method but NEWUOA (its own
// work on this problem takes minutes per run): the best PI each finds within
// the budget, and the experiments it used. The antenna's PI has many local
// minima; which one a local method ends in depends on how far its first
// steps reach.
int AntennaSteps(int budget, const ScratchDirectory& scratch) {
  const Antenna a;
  const auto& problem = a.problem;
  const Problem& antenna = a.f;
  const Vector zero(antenna.x0.size(), 0.0);
  const std::vector<double> steps = {0.1, 0.3, 1.0, 3.0};
  const std::vector<std::pair<std::string, nlopt::algorithm>> nlopts = {
      {"BOBYQA", nlopt::LN_BOBYQA},
      {"Sbplx", nlopt::LN_SBPLX},
      {"Nelder-Mead", nlopt::LN_NELDERMEAD},
      {"PRAXIS", nlopt::LN_PRAXIS}};
  // The rules' strategies: (name, strategy, restarts).
  const std::vector<std::tuple<std::string, std::string, int>> rules = {
      {"model (kb/)", "model", 0},
      {"model, 2 restarts (kb/)", "model", 2},
      {"model, 4 restarts (kb/)", "model", 4},
      {"parabolic (kb/)", "parabolic", 0},
      {"gao (kb/)", "gao", 0}};
  std::vector<std::string> names;
  for (const auto& r : rules) names.push_back(std::get<0>(r));
  for (const auto& [name, a] : nlopts) names.push_back(name);
  // best[m][s], used[m][s]
  std::vector<std::vector<double>> best(names.size());
  std::vector<std::vector<size_t>> used(names.size());
  for (double step : steps) {
    nlopt::srand(20261216);
    size_t m = 0;
    for (const auto& [name, strategy, restarts] : rules) {
      const Trace t = RunSession(problem, antenna.f, strategy, budget, scratch,
                                 step, restarts);
      best[m].push_back(Best(t, t.size()));
      used[m++].push_back(t.size());
    }
    for (const auto& [name, a] : nlopts) {
      const Trace t = RunNlopt(antenna, a, budget, zero, nullptr, step);
      best[m].push_back(Best(t, t.size()));
      used[m++].push_back(t.size());
    }
  }
  std::printf(
      "The antenna (built-in region, S0 = Gao et al.'s, lower bounds 0), "
      "first steps of s x each parameter's value, budget %d: best PI "
      "(experiments used)\n\n| method |",
      budget);
  for (double step : steps) std::printf(" s = %g |", step);
  std::printf("\n|---|");
  for (size_t k = 0; k < steps.size(); ++k) std::printf("---|");
  std::printf("\n");
  std::vector<double> column_best(steps.size(),
                                  std::numeric_limits<double>::infinity());
  for (size_t m = 0; m < names.size(); ++m)
    for (size_t k = 0; k < steps.size(); ++k)
      column_best[k] = std::min(column_best[k], best[m][k]);
  for (size_t m = 0; m < names.size(); ++m) {
    std::printf("| %s |", names[m].c_str());
    for (size_t k = 0; k < steps.size(); ++k)
      std::printf(" %s%.6f%s (%zu) |", best[m][k] == column_best[k] ? "**" : "",
                  best[m][k], best[m][k] == column_best[k] ? "**" : "",
                  used[m][k]);
    std::printf("\n");
  }
  for (size_t m = 0; m < 3; ++m) {
    std::printf("| %s above the column's best |", names[m].c_str());
    for (size_t k = 0; k < steps.size(); ++k)
      std::printf(" %.2f %% |", 100.0 * (best[m][k] / column_best[k] - 1.0));
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  ScratchDirectory scratch;
  const bool steps = argc > 1 && std::string(argv[1]) == "antenna-steps";
  const int budget = argc > 1 + steps ? std::atoi(argv[1 + steps]) : 1000;
  if (budget < 1) {
    std::fprintf(stderr,
                 "usage: data_profile [BUDGET [METHOD]] | data_profile "
                 "antenna-steps [BUDGET]\n");
    return 2;
  }
  if (steps) return AntennaSteps(budget, scratch);
  nlopt::srand(20261216);  // PRAXIS draws random numbers: a repeatable table
  struct Method {
    std::string name;
    std::function<Trace(const Problem&)> run;
  };
  std::vector<Method> methods = {
      {"model (kb/)",
       [&](const Problem& p) { return RunRules(p, "model", budget, scratch); }},
      {"parabolic (kb/)",
       [&](const Problem& p) {
         return RunRules(p, "parabolic", budget, scratch);
       }},
      {"gao (kb/)",
       [&](const Problem& p) { return RunRules(p, "gao", budget, scratch); }},
      {"BOBYQA",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_BOBYQA, budget); }},
      {"NEWUOA",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_NEWUOA, budget); }},
      {"Sbplx",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_SBPLX, budget); }},
      {"Nelder-Mead",
       [&](const Problem& p) {
         return RunNlopt(p, nlopt::LN_NELDERMEAD, budget);
       }},
      {"PRAXIS",
       [&](const Problem& p) { return RunNlopt(p, nlopt::LN_PRAXIS, budget); }},
  };
  const bool only = argc > 2;
  if (only) {
    std::erase_if(methods, [&](const Method& m) { return m.name != argv[2]; });
    if (methods.empty()) {
      std::fprintf(stderr, "data_profile: no method named '%s'\n", argv[2]);
      return 2;
    }
  }
  const std::vector<Problem> problems = MoreGarbowHillstrom();
  const std::vector<double> taus = {1e-1, 1e-3, 1e-5};
  const std::vector<int> budgets = {50, 200, 1000};
  // solved[method][tau][budget]
  std::vector<std::vector<std::vector<int>>> solved(
      methods.size(), std::vector<std::vector<int>>(
                          taus.size(), std::vector<int>(budgets.size(), 0)));

  std::printf(
      "Experiments to reach f_L + 1e-3 (f(x0) - f_L), budget %d (\"-\": not "
      "within it)\n\n| problem | f(x0) | f_L (f*) |",
      budget);
  for (const auto& m : methods) std::printf(" %s |", m.name.c_str());
  std::printf("\n|---|---|---|");
  for (size_t i = 0; i < methods.size(); ++i) std::printf("---|");
  std::printf("\n");
  for (const auto& p : problems) {
    std::vector<Trace> traces;
    for (const auto& m : methods) traces.push_back(m.run(p));
    const double f0 = p.f(p.x0);
    double fL = only ? p.f_star : std::numeric_limits<double>::infinity();
    for (const auto& t : traces)
      fL = std::min(fL, Best(t, static_cast<size_t>(budget)));
    std::printf("| %s | %.4g | %.6g (%.6g) |", p.name.c_str(), f0, fL,
                p.f_star);
    for (size_t m = 0; m < methods.size(); ++m) {
      const int k = ToSolve(traces[m], f0, fL, 1e-3);
      if (k < 0)
        std::printf(" - |");
      else
        std::printf(" %d |", k);
      for (size_t a = 0; a < taus.size(); ++a) {
        const int need = ToSolve(traces[m], f0, fL, taus[a]);
        for (size_t b = 0; b < budgets.size(); ++b)
          if (need > 0 && need <= budgets[b]) ++solved[m][a][b];
      }
    }
    std::printf("\n");
  }

  std::printf(
      "\nData profile: problems solved (of %zu) at tolerance tau within k "
      "experiments\n\n| method |",
      problems.size());
  for (double tau : taus)
    for (int k : budgets) std::printf(" tau %.0e, %d |", tau, k);
  std::printf("\n|---|");
  for (size_t i = 0; i < taus.size() * budgets.size(); ++i) std::printf("---|");
  std::printf("\n");
  for (size_t m = 0; m < methods.size(); ++m) {
    std::printf("| %s |", methods[m].name.c_str());
    for (size_t a = 0; a < taus.size(); ++a)
      for (size_t b = 0; b < budgets.size(); ++b)
        std::printf(" %d |", solved[m][a][b]);
    std::printf("\n");
  }

  if (only) return 0;
  // The antenna: the best PI each method finds within the budget.
  const Antenna a;
  const auto& problem = a.problem;
  const Problem& antenna = a.f;
  const Vector zero(antenna.x0.size(), 0.0);
  struct Row {
    std::string name;
    Trace t;
    double seconds = 0.0;
  };
  std::vector<Row> rows;
  auto timed = [&rows](const std::string& name, auto run) {
    const auto t0 = std::chrono::steady_clock::now();
    Trace t = run();
    rows.push_back(
        {name, std::move(t),
         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
             .count()});
  };
  for (const char* s : {"model", "parabolic", "gao"})
    timed(std::string(s) + " (kb/)",
          [&] { return RunSession(problem, antenna.f, s, budget, scratch); });
  timed("model, 4 restarts (kb/)", [&] {
    return RunSession(problem, antenna.f, "model", budget, scratch, 0.1, 4);
  });
  const std::vector<std::pair<std::string, nlopt::algorithm>> nlopts = {
      {"BOBYQA", nlopt::LN_BOBYQA},
      {"NEWUOA (bound)", nlopt::LN_NEWUOA_BOUND},
      {"Sbplx", nlopt::LN_SBPLX},
      {"Nelder-Mead", nlopt::LN_NELDERMEAD},
      {"PRAXIS", nlopt::LN_PRAXIS}};
  for (const auto& [name, algorithm] : nlopts)
    timed(name, [&, a = algorithm] {
      Vector x;
      Trace t = RunNlopt(antenna, a, budget, zero, &x);
      if (std::getenv("ADAPTUNE_PROFILE_TRACE")) {
        std::fprintf(stderr, "%s best at", name.c_str());
        for (double v : x) std::fprintf(stderr, " %.6g", v);
        std::fprintf(stderr, "\n");
      }
      return t;
    });
  double best = std::numeric_limits<double>::infinity();
  for (const auto& r : rows)
    best = std::min(best, Best(r.t, static_cast<size_t>(budget)));
  std::printf(
      "\nThe antenna (built-in region, S0 = Gao et al.'s, lower bounds 0): "
      "best PI %.6f\n\n| method | experiments | best PI | above the best | "
      "experiments to within 1 %% | seconds |\n|---|---|---|---|---|---|\n",
      best);
  for (const auto& r : rows) {
    const double b = Best(r.t, static_cast<size_t>(budget));
    int within = -1;
    for (size_t k = 0; k < r.t.size(); ++k)
      if (r.t[k] <= 1.01 * best) {
        within = static_cast<int>(k + 1);
        break;
      }
    std::printf("| %s | %zu | %.6f | %.2f %% | %s | %.1f |\n", r.name.c_str(),
                r.t.size(), b, 100.0 * (b / best - 1.0),
                within < 0 ? "-" : std::to_string(within).c_str(), r.seconds);
  }
  return 0;
}
