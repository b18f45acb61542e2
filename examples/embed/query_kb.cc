// Reading a knowledge base, never writing it: each region with its current
// Hooke-Jeeves frame (S_opt and PI), and the sessions' states.
//   query_kb KNOWLEDGE_BASE

#include <adaptune/adaptune.h>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: query_kb KNOWLEDGE_BASE\n");
    return 2;
  }
  try {
    using namespace adaptune;
    database::OpenOptions read;
    read.read_only = true;  // never creates, never writes
    const auto kb = database::KnowledgeBase::Open(argv[1], read);
    for (const auto& region : kb.ListRegions()) {
      std::printf("%s", region.name.c_str());
      if (const auto f =
              kb.CurrentFrame(region.name, std::string("hooke-jeeves"))) {
        std::printf("  frame %lld:", static_cast<long long>(f->id));
        for (const auto& [name, value] : f->optimal_params)
          std::printf(" %s = %.4g", name.c_str(), value);
        for (const auto& [name, value] : f->optimal_metrics)
          if (name == "pi" && value) std::printf("  PI %.4g", *value);
      }
      std::printf("\n");
    }
    int finished = 0;
    const auto sessions = kb.ListSessions();
    for (const auto& s : sessions)
      finished += s.status == database::SessionStatus::kFinished;
    std::printf("%zu sessions, %d finished\n", sessions.size(), finished);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "query_kb: %s\n", e.what());
    return 2;
  }
}
