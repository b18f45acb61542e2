// A stand-in rig for `adaptune ilc --process` tests: a linear 2-input,
// 2-output plant (a finite impulse response with coupled Markov parameters)
// behind the JSON-lines protocol. `ilc_rig MODE[:N]` answers N repetitions
// well, then misbehaves as MODE says: exit, half, nonjson, nan, shape, sleep,
// error; `flood` writes 1 MB to standard error before every answer; `ok`
// always answers.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

int main(int argc, char** argv) {
  std::string mode = argc > 1 ? argv[1] : "ok";
  int good = 0;
  if (const auto colon = mode.find(':'); colon != std::string::npos) {
    good = std::stoi(mode.substr(colon + 1));
    mode = mode.substr(0, colon);
  }
  std::string line;
  for (int n = 0; std::getline(std::cin, line); ++n) {
    const bool misbehave = mode != "ok" && mode != "flood" && n >= good;
    if (misbehave && mode == "exit") return 3;
    const auto request = nlohmann::json::parse(line);
    const auto& u = request["u"];
    const int p = static_cast<int>(u.size());
    nlohmann::json y = nlohmann::json::array();
    for (int t = 0; t < p; ++t) {
      double y1 = 0.0, y2 = 0.0;
      for (int j = 0; j <= t; ++j) {
        const double h = 0.05 * std::pow(0.9, t - j);
        const double u1 = u[j][0].get<double>(), u2 = u[j][1].get<double>();
        y1 += h * (u1 + 0.3 * u2);
        y2 += h * (-0.2 * u1 + 0.8 * u2);
      }
      y.push_back({y1, y2});
    }
    if (mode == "flood") std::cerr << std::string(1 << 20, 'x') << "\n";
    if (misbehave && mode == "half") {
      std::cout << "{\"y\": [[0.1" << std::flush;
      return 0;
    }
    if (misbehave && mode == "nonjson") {
      std::cout << "y = 3" << std::endl;
      continue;
    }
    if (misbehave && mode == "nan") y[0][0] = "NaN";
    if (misbehave && mode == "shape") y.erase(y.size() - 1);
    if (misbehave && mode == "sleep")
      std::this_thread::sleep_for(std::chrono::seconds(20));
    if (misbehave && mode == "error") {
      std::cout << "{\"error\": \"the rig's brake engaged\"}" << std::endl;
      continue;
    }
    std::cout << nlohmann::json{{"y", y}}.dump() << std::endl;
  }
  return 0;
}
