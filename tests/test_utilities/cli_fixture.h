#pragma once
// Runs the adaptune binary as a user does, in a fresh folder per test: exit
// status, standard output and standard error.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace adaptune::test {

namespace fs = std::filesystem;

struct Result {
  int status = -1;
  std::string out, err;
};

inline std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("adaptune_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result Run(const std::string& args) {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr";
    const std::string cmd = "cd '" + dir_.string() + "' && '" +
                            ADAPTUNE_BINARY + "' " + args + " >'" +
                            out.string() + "' 2>'" + err.string() + "'";
    const int raw = std::system(cmd.c_str());
    Result r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }
  /// Runs a shell script in the test's folder, with $ADAPTUNE set to the
  /// binary; its standard output and error are captured as Run's are.
  Result Shell(const std::string& script) {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr",
                   file = dir_ / "script.sh";
    std::ofstream(file) << script << "\n";
    const std::string cmd = "cd '" + dir_.string() + "' && ADAPTUNE='" +
                            ADAPTUNE_BINARY + "' sh '" + file.string() +
                            "' >'" + out.string() + "' 2>'" + err.string() +
                            "'";
    const int raw = std::system(cmd.c_str());
    Result r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }
  fs::path dir_;
};

}  // namespace adaptune::test
