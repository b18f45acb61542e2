// The online supervisor from a C++ program: read the frames of a knowledge
// base (made by `adaptune learn --scenario builtin`), run the built-in mission
// once with the supervisor steering the MRAC and once with S fixed, and print
// both PIs. Exit 0 when supervision helped, 1 when not, 2 on bad input.
//   supervised_loop KNOWLEDGE_BASE

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "adaptive/scenario.h"
#include "database/knowledge_base.h"
#include "engine/supervisor.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: supervised_loop KNOWLEDGE_BASE\n");
    return 2;
  }
  setenv("ADAPTUNE_KB", ADAPTUNE_RULES, /*overwrite=*/0);
  try {
    using namespace adaptune;
    database::OpenOptions read_only;
    read_only.read_only = true;
    const auto kb = database::KnowledgeBase::Open(argv[1], read_only);
    std::vector<std::string> notes;
    auto known = engine::LoadKnownRegions(kb, &notes);
    const adaptive::Scenario scenario = adaptive::BuiltinScenario();
    const auto run =
        engine::RunSupervisedScenario(scenario, std::move(known), {});
    for (const auto& note : run.notes) std::printf("note: %s\n", note.c_str());
    const int n = scenario.num_windows();
    const auto supervised = adaptive::MeanPi(run.supervised, 0, n);
    const auto fixed = adaptive::MeanPi(run.fixed, 0, n);
    if (!supervised || !fixed) {
      std::fprintf(stderr, "a run did not finish\n");
      return 1;
    }
    std::printf("PI supervised %.4f, fixed S %.4f, %zu region decisions\n",
                *supervised, *fixed, run.decisions.size());
    return *supervised < *fixed ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "supervised_loop: %s\n", e.what());
    return 2;
  }
}
