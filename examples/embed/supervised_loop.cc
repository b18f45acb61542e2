// The online supervisor inside a C++ program's own control loop: the program
// simulates the built-in mission window by window (standing in for a rig),
// and after every window asks the supervisor what to do next
// (engine::OnlineSupervisor::Step). The supervision is journaled as a
// session of the knowledge base (made by `adaptune learn --scenario
// builtin`). The mission is run again with S fixed; both PIs are printed.
// Exit 0 when supervision helped, 1 when not, 2 on bad input.
//   supervised_loop KNOWLEDGE_BASE

#include <adaptune/adaptive/scenario.h>
#include <adaptune/database/knowledge_base.h>
#include <adaptune/engine/live_supervision.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: supervised_loop KNOWLEDGE_BASE\n");
    return 2;
  }
  setenv("ADAPTUNE_KB", ADAPTUNE_RULES, /*overwrite=*/0);
  try {
    using namespace adaptune;
    auto kb = database::KnowledgeBase::Open(argv[1]);
    const adaptive::Scenario mission = adaptive::BuiltinScenario();

    engine::LiveSupervisionOptions options;
    options.start = adaptive::ScenarioRegion(mission, 0);
    for (int s = 0; s < static_cast<int>(mission.segments.size()); ++s)
      options.regions.push_back(adaptive::ScenarioRegion(mission, s));
    options.supervisor.envelope = mission.envelope;
    engine::OnlineSupervisor supervisor(&kb, options);

    // The program's own loop, one window at a time.
    adaptive::ScenarioRun loop(mission, mission.parameters);
    auto use = [&loop](const adaptive::ControllerParameters& S) {
      for (const auto& name : S.names()) loop.SetParameter(name, S.Get(name));
    };
    use(supervisor.start().params);
    std::vector<adaptive::WindowReport> supervised;
    while (!loop.done()) {
      const adaptive::WindowReport w = loop.NextWindow();
      if (!w.metrics) break;  // diverged
      engine::WindowInput in;
      in.t = w.t1;
      in.rms = w.metrics->rms;
      in.me = w.metrics->me;
      in.st = w.metrics->st;
      in.signature = w.observed;
      const int next = w.index + 1;
      if (next < mission.num_windows()) {
        const auto& segment = mission.segments[mission.SegmentOfWindow(next)];
        if (segment.announced) in.region = segment.region;
      }
      const engine::Decision d = supervisor.Step(in);
      for (const auto& c : d.changes)
        std::printf("t = %5.1f s  %s: %s %.4g -> %.4g\n", w.t1, c.rule.c_str(),
                    c.parameter.c_str(), c.from, c.to);
      use(d.params);
      supervised.push_back(w);
    }
    supervisor.End(true, "mission flown");

    adaptive::ScenarioRun fixed_loop(mission, mission.parameters);
    std::vector<adaptive::WindowReport> fixed;
    while (!fixed_loop.done()) fixed.push_back(fixed_loop.NextWindow());
    const int n = mission.num_windows();
    const auto pi_supervised = adaptive::MeanPi(supervised, 0, n);
    const auto pi_fixed = adaptive::MeanPi(fixed, 0, n);
    if (!pi_supervised || !pi_fixed) {
      std::fprintf(stderr, "a run did not finish\n");
      return 1;
    }
    std::printf("PI supervised %.4f, fixed S %.4f (session %lld)\n",
                *pi_supervised, *pi_fixed,
                static_cast<long long>(supervisor.session()));
    return *pi_supervised < *pi_fixed ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "supervised_loop: %s\n", e.what());
    return 2;
  }
}
