// Lim's minimum norm model-validating uncertainty: the LFT algebra against the
// direct closed-loop formula, bounds on data generated from a known Delta, the
// assumptions' failures, the null-space freedom, the frequency-response file.

#include "uncertainty/dft.h"
#include "uncertainty/mnmv.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <fstream>
#include <random>
#include <sstream>

#include "config/archive.h"
#include "uncertainty/frequency_data.h"
#include "uncertainty/overbound.h"
#include "uncertainty/time_history.h"

namespace adaptune::uncertainty {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

struct Random {
  std::mt19937 gen{12345};
  std::normal_distribution<double> normal{0.0, 1.0};
  Complex c() { return {normal(gen), normal(gen)}; }
  Matrix m(int r, int k, double scale = 1.0) {
    Matrix out(r, k);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < k; ++j) out(i, j) = scale * c();
    return out;
  }
  Vector v(int n) { return m(n, 1).col(0); }
};

Matrix BlockDiagonal(Random* rnd,
                     const std::vector<BlockSize>& blocks,
                     double scale) {
  int m = 0, n = 0;
  for (const auto& b : blocks) {
    m += b.m;
    n += b.n;
  }
  Matrix D = Matrix::Zero(m, n);
  int i = 0, j = 0;
  for (const auto& b : blocks) {
    D.block(i, j, b.m, b.n) = rnd->m(b.m, b.n, scale);
    i += b.m;
    j += b.n;
  }
  return D;
}

AugmentedPlant RandomPlant(Random* rnd, int n_eta, int n_xi, int n_y, int n_u) {
  return {rnd->m(n_eta, n_xi, 0.3), rnd->m(n_eta, n_u), rnd->m(n_y, n_xi),
          rnd->m(n_y, n_u)};
}

// Lemma 1 against eq. 8: the LFT form of the closed loop is the closed loop of
// F_u(P, Delta) and K, computed directly.
TEST(Lft, LemmaOneIsTheClosedLoopOfThePerturbedPlant) {
  Random rnd;
  for (int trial = 0; trial < 50; ++trial) {
    const AugmentedPlant P = RandomPlant(&rnd, 3, 2, 2, 3);
    const Matrix K = rnd.m(3, 2, 0.3), Delta = rnd.m(2, 3, 0.3);
    const LemmaOne R = ClosedLoopR(P, K);
    const AugmentedPlant Rp{R.R11, R.R12, R.R21, R.R22};
    const Matrix via_lemma = UpperLft(Rp, Delta);
    const Matrix direct = PerturbedT(P, K, Delta);
    EXPECT_LT((via_lemma - direct).norm(), 1e-10 * direct.norm());
    EXPECT_LT((UpperLft(P, Matrix::Zero(2, 3)) - P.P22).norm(), 1e-15);
    EXPECT_LT(
        (NominalT(P.P22, K) - PerturbedT(P, K, Matrix::Zero(2, 3))).norm(),
        1e-12);
  }
}

FrequencyPoint DataFrom(const AugmentedPlant& P,
                        const std::optional<Matrix>& K,
                        const Matrix& Delta,
                        const Vector& r) {
  FrequencyPoint p;
  p.P = P;
  p.r = r;
  if (K) {
    p.K = K;
    Vector rn(P.n_u() + P.n_y());
    rn << r, Vector::Zero(P.n_y());
    const Vector yu = PerturbedT(P, *K, Delta) * rn;
    p.y = yu.head(P.n_y());
    p.u = yu.tail(P.n_u());
  } else {
    p.y = UpperLft(P, Delta) * r;
  }
  return p;
}

// The acceptance check: data generated from a known Delta_true with n_xi =
// n_y; the bound never exceeds sigma_max(Delta_true) and the constructed Delta
// reproduces the data to round-off.
TEST(Mnmv, TheBoundNeverExceedsTheTrueUncertaintyAndTheResidualIsRoundOff) {
  Random rnd;
  const std::vector<BlockSize> blocks = {{1, 1}, {2, 1}, {1, 2}};  // n_xi = 4
  for (bool closed : {false, true}) {
    for (int trial = 0; trial < 100; ++trial) {
      const AugmentedPlant P = RandomPlant(&rnd, 4, 4, 4, 2);
      const Matrix Delta = BlockDiagonal(&rnd, blocks, 0.2);
      const std::optional<Matrix> K =
          closed ? std::optional<Matrix>(rnd.m(2, 4, 0.2)) : std::nullopt;
      const auto result = SolveMnmv(DataFrom(P, K, Delta, rnd.v(2)), blocks);
      EXPECT_LE(result.at_zero.delta, SigmaMax(Delta) * (1 + 1e-9));
      EXPECT_LT(result.at_zero.residual, 1e-10);
      // Each block: no larger than the true block.
      int i = 0, j = 0;
      for (size_t b = 0; b < blocks.size(); ++b) {
        const double truth =
            SigmaMax(Delta.block(i, j, blocks[b].m, blocks[b].n));
        EXPECT_LE(result.at_zero.blocks[b], truth * (1 + 1e-9));
        i += blocks[b].m;
        j += blocks[b].n;
      }
      EXPECT_NEAR(SigmaMax(result.at_zero.Delta), result.at_zero.delta,
                  1e-12 * (1 + result.at_zero.delta));
    }
  }
}

TEST(Mnmv, OpenLoopIsTheClosedLoopWithKZero) {
  Random rnd;
  const std::vector<BlockSize> blocks = {{1, 1}, {1, 1}};
  const AugmentedPlant P = RandomPlant(&rnd, 2, 2, 2, 2);
  const Matrix Delta = BlockDiagonal(&rnd, blocks, 0.3);
  const FrequencyPoint open = DataFrom(P, std::nullopt, Delta, rnd.v(2));
  FrequencyPoint closed = open;
  closed.K = Matrix::Zero(2, 2);
  closed.u = open.r;
  const auto a = SolveMnmv(open, blocks), b = SolveMnmv(closed, blocks);
  EXPECT_NEAR(a.at_zero.delta, b.at_zero.delta, 1e-12);
  // With one scalar block per output and n_xi = n_y the data fix Delta: the
  // bound is the true one.
  EXPECT_NEAR(a.at_zero.blocks[0], std::abs(Delta(0, 0)), 1e-9);
  EXPECT_NEAR(a.at_zero.blocks[1], std::abs(Delta(1, 1)), 1e-9);
}

int AssumptionOf(const FrequencyPoint& p,
                 const std::vector<BlockSize>& blocks,
                 std::string* message) {
  try {
    SolveMnmv(p, blocks);
  } catch (const AssumptionError& e) {
    *message = e.what();
    return e.assumption();
  }
  return 0;
}

TEST(Mnmv, EachFailedAssumptionIsNamedWithItsFrequency) {
  Random rnd;
  std::string why;
  // 1: two outputs, one uncertainty output.
  FrequencyPoint p = DataFrom(RandomPlant(&rnd, 1, 1, 2, 1), std::nullopt,
                              Matrix::Constant(1, 1, 0.1), rnd.v(1));
  p.omega = 2.5;
  EXPECT_EQ(AssumptionOf(p, {{1, 1}}, &why), 1);
  EXPECT_THAT(why, HasSubstr("omega = 2.5 rad/s"));
  EXPECT_THAT(why, HasSubstr("n_xi = 1 < n_y = 2"));
  // 2: P21 of rank 1 with two outputs.
  AugmentedPlant P = RandomPlant(&rnd, 2, 2, 2, 1);
  P.P21.row(1) = 2.0 * P.P21.row(0);
  p = DataFrom(P, std::nullopt, Matrix::Identity(2, 2) * 0.1, rnd.v(1));
  EXPECT_EQ(AssumptionOf(p, {{1, 1}, {1, 1}}, &why), 2);
  EXPECT_THAT(why, HasSubstr("P21 has rank 1"));
  // 5: block 1 sees no input (its row of P12 and of P11 are zero) but must
  // produce an output to explain the data.
  P = RandomPlant(&rnd, 2, 2, 2, 1);
  P.P11.setZero();
  P.P12(0, 0) = 0.0;
  p.P = P;
  p.r = rnd.v(1);
  p.y = P.P22 * p.r + rnd.v(2);  // a residual both blocks must explain
  EXPECT_EQ(AssumptionOf(p, {{1, 1}, {1, 1}}, &why), 5);
  // 4: no signal reaches the uncertainty (P12 = 0), so only Delta = 1 / P11
  // explains the residual, and then I - P11 Delta is singular.
  FrequencyPoint q;
  q.P = {Matrix::Constant(1, 1, 0.5), Matrix::Zero(1, 1),
         Matrix::Constant(1, 1, 1.0), Matrix::Constant(1, 1, 2.0)};
  q.r = Vector::Constant(1, 1.0);
  q.y = Vector::Constant(1, 2.3);
  EXPECT_EQ(AssumptionOf(q, {{1, 1}}, &why), 4);
  EXPECT_THAT(why, HasSubstr("I - R11 Delta is singular"));
  // Shapes that do not fit are bad input, named.
  q.y = Vector::Constant(2, 1.0);
  EXPECT_THROW(SolveMnmv(q, {{1, 1}}), std::invalid_argument);
}

// The null-space freedom: never worse than phi = 0, still reproducing the
// data, and as good as a brute-force search over phi.
TEST(Mnmv, OptimisingPhiIsNeverWorseAndMatchesABruteForceSearch) {
  std::vector<double> truth;
  const FrequencyData data = ExampleData(true, &truth);
  MnmvOptions o;
  o.optimise_phi = true;
  int lower = 0;
  for (size_t i = 0; i < data.points.size(); ++i) {
    const auto r = SolveMnmv(data.points[i], data.blocks, o);
    ASSERT_TRUE(r.optimised);
    EXPECT_LE(r.optimised->delta, r.at_zero.delta);
    EXPECT_LT(r.optimised->residual, 1e-10);
    EXPECT_LE(r.optimised->delta, truth[i] * (1 + 1e-6)) << "omega " << r.omega;
    lower += r.optimised->delta < 0.99 * r.at_zero.delta ? 1 : 0;
  }
  EXPECT_GT(lower, 0);
  // Brute force at one frequency: phi = c N (one complex c, as n_xi - n_y =
  // 1) over a 241 x 241 grid around the optimiser's answer.
  const auto& p = data.points[10];
  const auto best = SolveMnmv(p, data.blocks, o);
  const Bound zero = BoundAtNullCoefficients(p, data.blocks, {0.0, 0.0});
  EXPECT_NEAR(zero.delta, best.at_zero.delta, 1e-14);
  const double span = 3.0 * std::max(best.at_zero.Delta.norm(), 1.0) *
                      std::max(p.y.norm(), 1.0);
  double grid_best = 1e300;
  for (int a = -120; a <= 120; ++a) {
    for (int b = -120; b <= 120; ++b) {
      const double re = span * a / 120.0, im = span * b / 120.0;
      try {
        grid_best = std::min(
            grid_best, BoundAtNullCoefficients(p, data.blocks, {re, im}).delta);
      } catch (const AssumptionError&) {
      }
    }
  }
  EXPECT_LE(best.optimised->delta, grid_best * (1 + 1e-3));
}

TEST(FrequencyData, ExamplesRoundTripThroughTheFileFormat) {
  for (bool closed : {false, true}) {
    const FrequencyData data = ExampleData(closed, nullptr);
    const std::string text = FrequencyDataToJson(data);
    const FrequencyData back = ParseFrequencyData(text, "example.json");
    ASSERT_EQ(back.points.size(), data.points.size());
    EXPECT_EQ(FrequencyDataToJson(back), text);
    EXPECT_EQ(back.points[0].K.has_value(), closed);
  }
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseFrequencyData(text, "f.json");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(FrequencyData, BadFilesNameTheJsonPath) {
  const std::string m = R"({"re": [[1]], "im": [[0]]})";
  const std::string v = R"({"re": [1], "im": [0]})";
  const std::string f = R"({"omega": 1, "P11": )" + m + R"(, "P12": )" + m +
                        R"(, "P21": )" + m + R"(, "P22": )" + m + R"(, "r": )" +
                        v + R"(, "y": )" + v;
  EXPECT_THAT(ErrorOf("{"), HasSubstr("not JSON"));
  // A number too large for a double (found by the fuzzer: it was an uncaught
  // exception of the JSON library).
  EXPECT_THAT(ErrorOf("[1" + std::string(400, '1') + "]"),
              HasSubstr("not JSON"));
  EXPECT_THAT(ErrorOf(R"({"blocks": [[1, 1]], "frequencies": [)" + f + "}]}"),
              Not(HasSubstr("f.json")));
  EXPECT_THAT(ErrorOf(R"({"blocks": [[1, 0]], "frequencies": [)" + f + "}]}"),
              HasSubstr("blocks[0]"));
  EXPECT_THAT(ErrorOf(R"({"blocks": [[1, 1]], "frequencies": [)" + f +
                      R"(, "Q": 1}]})"),
              HasSubstr("frequencies[0].Q: unknown key"));
  EXPECT_THAT(ErrorOf(R"({"blocks": [[1, 1]], "frequencies": [)" + f +
                      R"(, "K": )" + m + "}]}"),
              HasSubstr("needs \"u\""));
  std::string bad = f;
  bad.replace(bad.find(m), m.size(), R"({"re": [[1, 2]], "im": [[0]]})");
  EXPECT_THAT(ErrorOf(R"({"blocks": [[1, 1]], "frequencies": [)" + bad + "}]}"),
              HasSubstr("frequencies[0].P11.re[0]"));
  EXPECT_THAT(ErrorOf(R"({"blocks": [[1, 1]], "frequencies": [)" + f +
                      R"(, "omega": -1}]})"),
              HasSubstr("omega"));
}

TEST(Overbound, TheWeightBoundsEveryPointAndFitsClosely) {
  std::vector<double> truth;
  const FrequencyData data = ExampleData(false, &truth);
  MnmvOptions o;
  o.optimise_phi = true;
  std::vector<double> omega, delta;
  for (const auto& p : data.points) {
    omega.push_back(p.omega);
    delta.push_back(SolveMnmv(p, data.blocks, o).best().delta);
  }
  double top = 0.0;
  for (double d : delta) top = std::max(top, d);
  const Overbound constant = FitOverbound(omega, delta, 0);
  EXPECT_DOUBLE_EQ(constant.gain, top);
  for (int order : {1, 2}) {
    const Overbound w = FitOverbound(omega, delta, order);
    ASSERT_EQ(w.zeros.size(), static_cast<size_t>(order));
    for (size_t i = 0; i < omega.size(); ++i) {
      EXPECT_GE(w.Magnitude(omega[i]), delta[i] * (1 - 1e-12)) << omega[i];
    }
    EXPECT_GE(w.mean_excess_db, 0.0);
    EXPECT_LE(w.mean_excess_db, constant.mean_excess_db + 1e-9);
    for (double z : w.zeros) EXPECT_GT(z, 0.0);  // minimum phase
    for (double p : w.poles) EXPECT_GT(p, 0.0);  // stable
  }
  EXPECT_LT(FitOverbound(omega, delta, 2).mean_excess_db, 2.0);
  EXPECT_THROW(FitOverbound(omega, {1.0}, 1), std::invalid_argument);
  EXPECT_THROW(FitOverbound(omega, std::vector<double>(omega.size(), 0.0), 1),
               std::invalid_argument);
}

// The example files the README runs are the generator's output.
TEST(FrequencyData, TheShippedExamplesAreTheGeneratorsOutput) {
  for (bool closed : {false, true}) {
    const std::string path =
        std::string(EXAMPLES_DIR) +
        (closed ? "/mnmv-closed-loop.json" : "/mnmv-open-loop.json");
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(text.str(), FrequencyDataToJson(ExampleData(closed, nullptr)))
        << path;
  }
}

// The time-domain way in: the DFT of one period of a multisine in periodic
// steady state, at the excited bins, gives data the constructed Delta
// reproduces to round-off, and the optimised bound stays below the true
// (constant) Delta's norm.
TEST(TimeHistory, TheExampleRecordIsBoundedAtItsTwelveExcitedLines) {
  double truth = 0.0;
  const TimeHistory h = ExampleTimeHistory(&truth);
  EXPECT_NEAR(truth, 0.2, 1e-12);
  const PlantModel model = ExamplePlantModel();
  const FrequencyData data =
      FrequencyDataFromTimeHistory(model, h, 1e-6, "example");
  ASSERT_EQ(data.points.size(), 12u);  // lines 1..12 of a 10 s period
  EXPECT_NEAR(data.points[0].omega, 2 * M_PI / 10.0, 1e-12);
  MnmvOptions o;
  o.optimise_phi = true;
  for (const auto& p : data.points) {
    const auto r = SolveMnmv(p, data.blocks, o);
    EXPECT_LT(r.best().residual, 1e-10);
    EXPECT_LE(r.optimised->delta, truth * (1 + 1e-6)) << p.omega;
  }
  // The record and the model read back from their files unchanged.
  const TimeHistory back =
      ParseTimeHistoryCsv(TimeHistoryToCsv(h), "r.csv", 2, 2);
  EXPECT_EQ(TimeHistoryToCsv(back), TimeHistoryToCsv(h));
  EXPECT_EQ(
      PlantModelToToml(ParsePlantModel(PlantModelToToml(model), "p.toml")),
      PlantModelToToml(model));
  // The shipped files are the generator's output.
  for (const auto& [file, text] :
       {std::pair{"/mnmv-plant.toml", PlantModelToToml(model)},
        std::pair{"/mnmv-run.csv", TimeHistoryToCsv(h)}}) {
    std::ifstream in(std::string(EXAMPLES_DIR) + file);
    std::stringstream shipped;
    shipped << in.rdbuf();
    EXPECT_EQ(shipped.str(), text) << file;
  }
}

std::string CsvError(const std::string& text) {
  try {
    ParseTimeHistoryCsv(text, "run.csv", 1, 1);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(TimeHistory, BadRecordsNameTheFileLineAndColumn) {
  const std::string ok = "t,r1,y1\n0,1,2\n0.1,1,2\n0.2,1,2\n0.3,1,2\n";
  EXPECT_EQ(CsvError(ok), "");
  EXPECT_THAT(CsvError("t,r1,y1,z\n0,1,2,3\n"),
              HasSubstr("run.csv:1: unknown column 'z'"));
  EXPECT_THAT(CsvError("t,r1\n0,1\n"), HasSubstr("missing column 'y1'"));
  EXPECT_THAT(CsvError("t,r1,y1\n0,1,2\n0.1,x,2\n0.2,1,2\n0.3,1,2\n"),
              HasSubstr("run.csv:3: column 'r1': not a finite number: 'x'"));
  EXPECT_THAT(CsvError("t,r1,y1\n0,1,2\n0.1,1,2\n0.25,1,2\n0.3,1,2\n"),
              HasSubstr("run.csv:4: the time steps are not even"));
  EXPECT_THAT(CsvError("t,r1,y1\n0,1,2\n0.1,1\n"),
              HasSubstr("run.csv:3: expected 3 cells"));
  // A model whose matrices do not fit its partition.
  std::string model = PlantModelToToml(ExamplePlantModel());
  model.replace(model.find("B = [0.05"), 9, "B = [0.05, 7.0");
  try {
    ParsePlantModel(model, "p.toml");
    ADD_FAILURE() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("p.toml"));
    EXPECT_THAT(e.what(), HasSubstr("needs 20 numbers (4 x 5, row-major)"));
  }
}

TEST(Dft, MatchesTheDefinitionForAnyLength) {
  // Small primes (kissfft), a large prime and twice one (Bluestein), powers
  // of two, and the edge lengths.
  std::mt19937 random(20261216);
  std::normal_distribution<double> normal;
  for (size_t n : {1u, 2u, 3u, 7u, 64u, 100u, 1009u, 2026u, 4096u}) {
    std::vector<double> x(n);
    for (double& v : x) v = normal(random);
    const auto fast = Dft(x), slow = NaiveDft(x);
    ASSERT_EQ(fast.size(), n);
    double scale = 0.0, error = 0.0;
    for (size_t k = 0; k < n; ++k) {
      scale = std::max(scale, std::abs(slow[k]));
      error = std::max(error, std::abs(fast[k] - slow[k]));
    }
    EXPECT_LE(error, 1e-10 * scale) << "N = " << n;
  }
}

TEST(Dft, APureToneIsOneLine) {
  const size_t n = 1013;  // prime: the chirp-z path
  std::vector<double> x(n);
  for (size_t t = 0; t < n; ++t)
    x[t] = std::cos(2.0 * std::numbers::pi * 17.0 * static_cast<double>(t) /
                    static_cast<double>(n));
  const auto X = Dft(x);
  for (size_t k = 0; k < n; ++k) {
    const double want = (k == 17 || k == n - 17) ? n / 2.0 : 0.0;
    EXPECT_NEAR(std::abs(X[k]), want, 1e-9 * static_cast<double>(n)) << k;
  }
}

}  // namespace
}  // namespace adaptune::uncertainty
