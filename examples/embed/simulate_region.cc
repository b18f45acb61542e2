// One closed-loop experiment of a region, as `adaptune simulate` runs it:
// the built-in antenna region, or a region file, at its starting S and with
// one parameter changed.
//   simulate_region [REGION.toml]
// Prints RMS, ME, ST and PI of both runs.

#include <adaptune/adaptune.h>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  try {
    using namespace adaptune;
    const adaptive::Region region = argc > 1 ? adaptive::LoadRegionFile(argv[1])
                                             : adaptive::DefaultAntennaRegion();
    adaptive::ValidateRegion(region);
    const adaptive::ClosedLoop loop(region);  // built once, run many times
    adaptive::ControllerParameters S = region.parameters;
    for (int run = 0; run < 2; ++run) {
      const adaptive::RunResult r = loop.Run(S);
      if (!r.metrics) {
        std::printf("run %d: %s\n", run, r.summary.message.c_str());
        return 1;
      }
      std::printf("run %d: RMS %.6g  ME %.6g  ST %.4g s  PI %.6g\n", run,
                  r.metrics->rms, r.metrics->me, r.metrics->st, r.metrics->pi);
      const std::string first = region.TunedNames().front();
      S.Set(first,
            1.2 * S.Get(first));  // the second run: the first tuned gain + 20 %
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "simulate_region: %s\n", e.what());
    return 2;
  }
}
