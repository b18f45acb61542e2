// The adaptune program as a user meets it: exit codes, the JSON document, the
// files it writes.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

struct Result {
  int status = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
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
  fs::path dir_;
};

TEST_F(Cli, SimulateJsonIsOneDocumentWithTheDocumentedFields) {
  const Result r = Run("simulate --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc =
      nlohmann::json::parse(r.out);  // throws if stdout holds anything else
  for (const char* key : {"params", "rms", "me", "st", "pi", "settled"})
    EXPECT_TRUE(doc.contains(key)) << key;
  for (const char* p : {"sigma1", "sigma2", "L", "Ltilde"})
    EXPECT_TRUE(doc["params"].contains(p)) << p;
  EXPECT_DOUBLE_EQ(doc["params"]["sigma2"].get<double>(), 6.0);
  EXPECT_TRUE(doc["settled"].get<bool>());
  const double pi = doc["pi"].get<double>();
  EXPECT_NEAR(pi,
              100 * doc["rms"].get<double>() + 10 * doc["me"].get<double>() +
                  0.1 * doc["st"].get<double>(),
              1e-9);
}

TEST_F(Cli, TheOpenLoopIsChargedTheHorizon) {
  const Result r = Run("simulate --open-loop --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_FALSE(doc["settled"].get<bool>());
  EXPECT_DOUBLE_EQ(doc["st"].get<double>(), 24.5);
}

TEST_F(Cli, ADivergingRunIsAnOutcomeWithNullMetrics) {
  const Result r = Run("simulate --set L=1e7,Ltilde=1e7 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_TRUE(doc["rms"].is_null());
  EXPECT_TRUE(doc["pi"].is_null());
  EXPECT_TRUE(doc["st"].is_null());
  EXPECT_EQ(doc["status"], "diverged");
  EXPECT_DOUBLE_EQ(doc["params"]["L"].get<double>(), 1e7);
}

TEST_F(Cli, SetOverridesParameters) {
  const Result a = Run("simulate --json");
  const Result b = Run("simulate --set sigma1=0.1,L=80 --json");
  ASSERT_EQ(b.status, 0) << b.err;
  const auto da = nlohmann::json::parse(a.out),
             db = nlohmann::json::parse(b.out);
  EXPECT_DOUBLE_EQ(db["params"]["sigma1"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(db["params"]["L"].get<double>(), 80.0);
  EXPECT_NE(da["pi"].get<double>(), db["pi"].get<double>());
}

TEST_F(Cli, ThePrintedRegionReadsBackToTheSameResult) {
  ASSERT_EQ(Run("simulate --print-region").status, 0);
  std::ofstream(dir_ / "region.toml") << Slurp(dir_ / "stdout");
  const Result builtin = Run("simulate --json");
  const Result file = Run("simulate --region region.toml --json");
  ASSERT_EQ(file.status, 0) << file.err;
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(builtin.out)["pi"].get<double>(),
                   nlohmann::json::parse(file.out)["pi"].get<double>());
}

TEST_F(Cli, BadInputExitsWithStatusTwoNamingWhatIsWrong) {
  std::ofstream(dir_ / "bad.toml")
      << "name = \"x\"\n[parameters]\nsigma3 = 1.0\n";
  Result r = Run("simulate --region bad.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bad.toml:3:"));
  EXPECT_THAT(r.err, HasSubstr("parameters.sigma3"));
  EXPECT_TRUE(r.out.empty());

  r = Run("simulate --set sigma3=1");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("sigma3"));
  r = Run("simulate --set L=fast");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("'L'"));
  r = Run("simulate --region missing.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("missing.toml"));
  r = Run("simulate --method euler");
  EXPECT_EQ(r.status, 2);
  r = Run("");
  EXPECT_EQ(r.status, 2);
}

TEST_F(Cli, AnOutputIntoAMissingFolderIsBadUsageAndWritesNothing) {
  const Result r = Run("simulate --trace nowhere/trace.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("--trace"));
  EXPECT_FALSE(fs::exists(dir_ / "nowhere"));
}

TEST_F(Cli, TraceAndPlotFilesAreWritten) {
  const Result r = Run("simulate --trace trace.csv --plot response.svg");
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream csv(dir_ / "trace.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t,y_p,y_m,e_y,u_p,deflection,KI_e_y", 0), 0u)
      << header;
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 2451);  // 24.5 s at 10 ms, both ends
  const std::string svg = Slurp(dir_ / "response.svg");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_THAT(svg, HasSubstr("</svg>"));
  EXPECT_THAT(svg, HasSubstr("polyline"));
}

TEST_F(Cli, TheDatabaseOptionIsAcceptedBeforeOrAfterTheSubcommand) {
  EXPECT_EQ(Run("--db k.sqlite simulate --json").status, 0);
  EXPECT_EQ(Run("simulate --db k.sqlite --json").status, 0);
  EXPECT_FALSE(fs::exists(dir_ / "k.sqlite"));  // simulate writes nothing to the database
}

TEST_F(Cli, HelpExitsZero) {
  EXPECT_EQ(Run("--help").status, 0);
  const Result r = Run("simulate --help");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.out, HasSubstr("--print-region"));
}

}  // namespace
