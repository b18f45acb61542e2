// Lim's minimum-norm model-validating uncertainty from frequency-response
// data the program holds: a nominal LFT model and one experiment's signals
// at each frequency (here the closed-loop example adaptune ships, generated
// from a known Delta; a program fills uncertainty::FrequencyData from its own
// measurements or reads INTERFACE.md's JSON with ParseFrequencyData).
//   bounds
// Prints delta per frequency beside the true uncertainty's norm.

#include <adaptune/adaptune.h>

#include <cstdio>
#include <exception>

int main() {
  try {
    using namespace adaptune;
    std::vector<double> delta_true;  // sigma_max(Delta_true) at each frequency
    const uncertainty::FrequencyData data =
        uncertainty::ExampleData(/*closed_loop=*/true, &delta_true);
    uncertainty::MnmvOptions options;
    options.optimise_phi = true;  // also minimise over the null space of P21
    const engine::MnmvRun run =
        engine::RunMnmv(data, options, "example", /*overbound order=*/2);
    bool below = true;
    for (size_t i = 0; i < run.results.size(); ++i) {
      const auto& b = run.results[i];
      std::printf("omega %8.4f  delta %.4f  (true %.4f)\n", b.omega,
                  b.best().delta, delta_true[i]);
      below = below && b.best().delta <= delta_true[i] * (1 + 1e-9);
    }
    if (run.overbound)
      std::printf("overbound W(s) = %s\n", run.overbound->Text().c_str());
    return below && run.failures.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bounds: %s\n", e.what());
    return 2;
  }
}
