// A learning session whose experiments are a C++ callable of the program's
// own: the Hooke-Jeeves rules of kb/ ask for parameter sets, the callable runs
// each (here a discrete PI loop on a first-order lag with one sample of dead
// time, simulated in place), and the session is journaled into the knowledge
// base and ends in a frame (S_opt and the sensitivity table).
//   learn_with_callable KNOWLEDGE_BASE
// Prints the start's PI, S_opt and its PI; exit 0 when learning improved it.

#include <adaptune/adaptune.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>

namespace {

// The program's experiment: 200 samples of a unit step through y(k+1) =
// 0.9 y(k) + 0.1 u(k - 1) under u = kp e + ki sum e h, h = 0.1 s.
adaptune::engine::ExperimentOutcome RunLoop(double kp, double ki) {
  const double h = 0.1;
  double y = 0.0, integral = 0.0, u_late = 0.0, sum_e2 = 0.0, me = 0.0,
         st = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double e = 1.0 - y;
    sum_e2 += e * e;
    me = std::max(me, std::abs(e));
    if (std::abs(e) > 0.02) st = (k + 1) * h;  // 2 % settling
    integral += h * e;
    const double u = kp * e + ki * integral;
    y = 0.9 * y + 0.1 * u_late;
    u_late = u;
  }
  // Any finite metrics >= 0 (or a failure with its reason) answer the rules.
  return adaptune::engine::MetricsOutcome(
      std::sqrt(sum_e2 / 200.0), me, st,
      adaptune::adaptive::PerformanceWeights{});
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: learn_with_callable KNOWLEDGE_BASE\n");
    return 2;
  }
  setenv("ADAPTUNE_KB", ADAPTUNE_RULES, /*overwrite=*/0);
  try {
    using namespace adaptune;
    // What is tuned: two gains with their starts and bounds, the PI weights.
    engine::EvaluatorRegion rig;
    rig.name = "embedded-first-order-pi";
    rig.command = engine::kProgramCallableCommand;  // no process: a callable
    rig.parameters = {{"kp", 1.0, {0.0, 20.0}}, {"ki", 0.5, {0.0, 10.0}}};
    const engine::LearningProblem problem = engine::EvaluatorProblem(rig);

    auto kb = database::KnowledgeBase::Open(argv[1]);
    engine::LearnOptions
        options;  // defaults: the gao strategy, 500 experiments
    const engine::LearnResult r = engine::RunLearningSession(
        &kb, problem,
        [](const engine::Experiment& e) {
          return RunLoop(e.values[0], e.values[1]);
        },
        options);
    const auto& s = r.summary;
    std::printf("session %lld: %s\n", static_cast<long long>(r.session_id),
                s.BriefReport().c_str());
    std::printf("start kp = 1, ki = 0.5: PI %.4f\n", s.initial.pi);
    std::printf("S_opt kp = %.4f, ki = %.4f: PI %.4f (frame %lld)\n",
                s.best_values[0], s.best_values[1], s.best.pi,
                static_cast<long long>(r.frame_id));
    return s.best.pi < s.initial.pi ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "learn_with_callable: %s\n", e.what());
    return 2;
  }
}
