// A control loop that runs outside adaptune, for the tests of `supervise
// --process`: it simulates the built-in scenario window by window (with
// adaptune's simulator, as a rig's own simulator would), reports each window
// on standard output, reads the parameters it is told and applies them, and
// closes its output at the end. --pi-file F: write the mean window PI there.
// --fault KIND misbehaves after two windows: exit | half | notjson | nan |
// missing | older | timeout.

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "adaptive/scenario.h"

int main(int argc, char** argv) {
  std::string fault, pi_file;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--fault") == 0) fault = argv[i + 1];
    if (std::strcmp(argv[i], "--pi-file") == 0) pi_file = argv[i + 1];
  }
  using namespace adaptune::adaptive;
  using Json = nlohmann::json;
  const Scenario scenario = BuiltinScenario();
  ScenarioRun run(scenario, scenario.parameters);
  auto apply = [&run](const std::string& line) {
    const Json answer = Json::parse(line);
    for (const auto& [name, value] : answer.at("params").items())
      run.SetParameter(name, value.get<double>());
  };
  std::string line;
  if (!std::getline(std::cin, line)) return 4;
  apply(line);
  std::vector<WindowReport> windows;
  while (!run.done()) {
    WindowReport w = run.NextWindow();
    const int next = w.index + 1;
    Json report = {{"t", w.t1},
                   {"rms", w.metrics->rms},
                   {"me", w.metrics->me},
                   {"st", w.metrics->st},
                   {"signature",
                    {{"reference_omega", w.observed.reference_omega},
                     {"reference_zeta", w.observed.reference_zeta},
                     {"effort_rms", w.observed.effort_rms},
                     {"effort_frequency", w.observed.effort_frequency},
                     {"effort_line_share", w.observed.effort_line_share}}}};
    if (next < scenario.num_windows()) {
      const auto& segment = scenario.segments[scenario.SegmentOfWindow(next)];
      if (segment.announced) report["region"] = segment.region;
    }
    if (w.index == 2 && !fault.empty()) {
      if (fault == "exit") return 3;
      if (fault == "half") {
        std::cout << report.dump().substr(0, 20) << std::flush;
        return 0;
      }
      if (fault == "notjson") std::cout << "window 3 done\n" << std::flush;
      if (fault == "nan")
        std::cout << "{\"t\": 18.0, \"rms\": NaN}\n" << std::flush;
      if (fault == "missing") report.erase("st");
      if (fault == "older") report["t"] = 1.0;
      if (fault == "timeout") sleep(30);
      if (fault == "missing" || fault == "older")
        std::cout << report.dump() << "\n" << std::flush;
      // Wait to be stopped: adaptune ends the supervision.
      if (!std::getline(std::cin, line)) return 0;
      return 5;
    }
    std::cout << report.dump() << "\n" << std::flush;
    windows.push_back(w);
    if (!std::getline(std::cin, line)) return 4;
    apply(line);
  }
  if (!pi_file.empty()) {
    std::ofstream(pi_file)
        << Json(*MeanPi(windows, 0, scenario.num_windows())).dump() << "\n";
  }
  return 0;  // closing the output ends the supervision
}
