// Region files with plants and controllers of every kind: against exact
// solutions, against an independent simulation, and the bad files each named.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <random>

#include "adaptive/closed_loop.h"
#include "adaptive/dense_product.h"
#include "adaptive/region.h"
#include "config/archive.h"

namespace adaptune::adaptive {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string ErrorOf(const std::string& text) {
  try {
    ParseRegion(text, "plant.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

// A SISO region under a PID on a set-point step of 1, h = 0.05, 15 s.
std::string PidRegion(const std::string& plant) {
  return "name = \"pid\"\n[plant]\n" + plant +
         "\n[controller]\nkind = \"pid\"\nsample_period = 0.05\n"
         "derivative_filter = 0.1\n[parameters]\nkp = 1.5\nki = 0.8\nkd = "
         "0.2\n[reference]\nomega = 1.5\nzeta = 1.0\ny0 = 0.0\ncommand = "
         "1.0\n[simulation]\nhorizon = 15.0\n";
}

TEST(PlantRegion, ATransferFunctionAndItsRealisationGiveTheSameMetrics) {
  // (s + 3) / (s^2 + 3 s + 2) and the observable realisation written by hand.
  const Region tf = ParseRegion(
      PidRegion("kind = \"transfer-function\"\nnum = [1.0, 3.0]\nden = [1.0, "
                "3.0, 2.0]"),
      "tf.toml");
  const Region ss = ParseRegion(
      PidRegion("kind = \"state-space\"\nA = [[-3.0, 1.0], [-2.0, 0.0]]\nB = "
                "[[1.0], [3.0]]\nC = [[1.0, 0.0]]"),
      "ss.toml");
  const auto a = ClosedLoop(tf).Run(tf.parameters);
  const auto b = ClosedLoop(ss).Run(ss.parameters);
  ASSERT_TRUE(a.ok() && b.ok());
  for (auto field : {&Metrics::rms, &Metrics::me, &Metrics::st, &Metrics::pi})
    EXPECT_NEAR((*a.metrics).*field, (*b.metrics).*field,
                1e-10 * std::abs((*b.metrics).*field));
  EXPECT_GT(a.metrics->pi, 0.0);
}

TEST(PlantRegion, ADelayOfDSamplesShiftsTheInputByExactlyD) {
  // A static gain of 1 behind a dead time of 7 samples: y_k = u_{k-7}.
  const Region r = ParseRegion(
      PidRegion("kind = \"transfer-function\"\nnum = [1.0]\nden = [1.0]\n"
                "delay = 0.35"),
      "delay.toml");
  const auto run = ClosedLoop(r).Run(r.parameters, /*record_trace=*/true);
  ASSERT_GT(run.trace.size(), 20u);
  for (size_t k = 0; k < run.trace.size(); ++k) {
    const double expected = k >= 7 ? run.trace[k - 7].u_p : 0.0;
    EXPECT_EQ(run.trace[k].y_p, expected) << "sample " << k;
  }
}

TEST(PlantRegion, TheAntennaAsAModalPlantGivesTheEarlierAntennasPi) {
  // PI of Gao et al.'s starting S on the antenna as computed before plants
  // had kinds (adaptune at 79f4772, `simulate --json`).
  const Region r = DefaultAntennaRegion();
  const auto run = ClosedLoop(r).Run(r.parameters);
  ASSERT_TRUE(run.ok());
  EXPECT_NEAR(run.metrics->pi, 0.503206108414122, 1e-12);
}

TEST(PlantRegion, AFileOfTheEarlierFormLoadsAsTheModalPlant) {
  std::string earlier = RegionToToml(DefaultAntennaRegion());
  // Rewrite the current form into the earlier one: plant = "antenna" and
  // [structure] with [[structure.modes]].
  auto replace_all = [&](const std::string& from, const std::string& to) {
    for (size_t at = earlier.find(from); at != std::string::npos;
         at = earlier.find(from, at + to.size()))
      earlier.replace(at, from.size(), to);
  };
  replace_all("[[plant.modes]]", "[[structure.modes]]");
  replace_all("[plant]\nkind = \"modal\"", "[structure]");
  replace_all("kind = \"mrac\"", "");
  earlier = "plant = \"antenna\"\n" + earlier;
  const Region back = ParseRegion(earlier, "earlier.toml");
  EXPECT_EQ(RegionToToml(back), RegionToToml(DefaultAntennaRegion()));
  EXPECT_THAT(ErrorOf("plant = \"boiler\"\n"),
              AllOf(HasSubstr("plant.toml:1:"), HasSubstr("'plant'"),
                    HasSubstr("[plant] table")));
}

TEST(PlantRegion, BadFilesNameTheFileLineAndKey) {
  // A non-square plant under the MRAC.
  EXPECT_THAT(ErrorOf("[plant]\nkind = \"state-space\"\nA = [[-1.0]]\nB = "
                      "[[1.0, 2.0]]\nC = [[1.0]]\n"),
              AllOf(HasSubstr("controller.kind"), HasSubstr("square"),
                    HasSubstr("2 inputs and 1 outputs")));
  // An improper transfer function.
  EXPECT_THAT(ErrorOf("[plant]\nkind = \"transfer-function\"\nnum = [1.0, "
                      "0.0, 0.0]\nden = [1.0, 1.0]\n"),
              AllOf(HasSubstr("plant.toml:4:"), HasSubstr("plant.den"),
                    HasSubstr("improper")));
  // Mismatched matrix sizes.
  EXPECT_THAT(ErrorOf("[plant]\nkind = \"state-space\"\nA = [[-1.0, 0.0], "
                      "[0.0, -2.0]]\nB = [[1.0]]\nC = [[1.0, 0.0]]\n"),
              AllOf(HasSubstr("plant.toml:4:"), HasSubstr("plant.B"),
                    HasSubstr("must be 2 x 1")));
  // A delay that is not a whole number of samples.
  EXPECT_THAT(ErrorOf("[plant]\nkind = \"transfer-function\"\nnum = [1.0]\n"
                      "den = [1.0, 1.0]\ndelay = 0.015\n"),
              AllOf(HasSubstr("plant.toml:5:"), HasSubstr("plant.delay"),
                    HasSubstr("whole number of controller samples")));
  // A pairing that is not a permutation.
  EXPECT_THAT(
      ErrorOf("[plant]\nkind = \"state-space\"\nA = [[-1.0, 0.0], [0.0, "
              "-2.0]]\nB = [[1.0, 0.0], [0.0, 1.0]]\nC = [[1.0, 0.0], [0.0, "
              "1.0]]\n[controller]\nkind = \"pid\"\npairing = [1, 1]\n"),
      AllOf(HasSubstr("plant.toml:8:"), HasSubstr("controller.pairing"),
            HasSubstr("permutation")));
  // Keys of another kind are unknown keys, listed with the known ones.
  EXPECT_THAT(
      ErrorOf("[plant]\nkind = \"modal\"\nA = [[1.0]]\n"),
      AllOf(HasSubstr("plant.toml:3:"), HasSubstr("unknown key 'plant.A'"),
            HasSubstr("rate_blend")));
  // Gains of a PID under [parameters]: the MRAC's names are unknown there.
  EXPECT_THAT(
      ErrorOf("[plant]\nkind = \"transfer-function\"\nnum = [1.0]\nden = "
              "[1.0, 1.0]\n[controller]\nkind = \"pid\"\n[parameters]\nsigma1 "
              "= 1.0\n"),
      AllOf(HasSubstr("unknown key 'parameters.sigma1'"), HasSubstr("kp")));
}

// The Wood-Berry column (Wood & Berry 1973, time in minutes):
//   y1 = 12.8 e^-s / (16.7 s + 1) u1 - 18.9 e^-3s / (21 s + 1) u2
//   y2 = 6.6 e^-7s / (10.9 s + 1) u1 - 19.4 e^-3s / (14.4 s + 1) u2
// under two decentralised PI loops tuned by the BLT method (Luyben 1986: Kc =
// 0.375, tau_I = 8.29 min; Kc = -0.075, tau_I = 23.6 min), against a
// simulation written here from the first-order lags' exact sampled
// recursions.
constexpr const char* kWoodBerry = R"(name = "wood-berry"
[plant]
kind = "transfer-function"
[[plant.entries]]
row = 1
col = 1
num = [12.8]
den = [16.7, 1.0]
delay = 1.0
[[plant.entries]]
row = 1
col = 2
num = [-18.9]
den = [21.0, 1.0]
delay = 3.0
[[plant.entries]]
row = 2
col = 1
num = [6.6]
den = [10.9, 1.0]
delay = 7.0
[[plant.entries]]
row = 2
col = 2
num = [-19.4]
den = [14.4, 1.0]
delay = 3.0
[controller]
kind = "pid"
sample_period = 0.5
[parameters]
kp_1 = 0.375
ki_1 = 0.04523522316043426
kd_1 = 0.0
kp_2 = -0.075
ki_2 = -0.003177966101694915
kd_2 = 0.0
[reference]
omega = 0.3
zeta = 1.0
y0 = 0.0
command = [{t = 0.0, value = [1.0, 0.0]}, {t = 60.0, value = [1.0, 1.0]}]
[simulation]
horizon = 150.0
)";

TEST(PlantRegion,
     TheWoodBerryColumnUnderBltLoopsMatchesAnIndependentSimulation) {
  const Region r = ParseRegion(kWoodBerry, "wood-berry.toml");
  ASSERT_EQ(r.outputs(), 2);
  const auto run = ClosedLoop(r).Run(r.parameters, /*record_trace=*/true);
  ASSERT_TRUE(run.ok());
  // The same loop, simulated here: each entry y_ij[k+1] = a y_ij[k] + b
  // u_j[k - d], a = exp(-h / tau), b = K (1 - a); the reference models as a
  // matrix exponential of their own; the PI as its equations.
  const double h = 0.5;
  struct Lag {
    double K, tau;
    int j, d;
    double y = 0.0;
  };
  Lag lag[2][2] = {{{12.8, 16.7, 0, 2}, {-18.9, 21.0, 1, 6}},
                   {{6.6, 10.9, 0, 14}, {-19.4, 14.4, 1, 6}}};
  std::deque<double> u_past[2] = {std::deque<double>(32, 0.0),
                                  std::deque<double>(32, 0.0)};
  const double kp[2] = {0.375, -0.075};
  const double ki[2] = {0.375 / 8.29, -0.075 / 23.6};
  double I[2] = {0.0, 0.0};
  // Reference: critically damped, omega 0.3, exact ZOH of [y, y'] with the
  // command held.
  const double w = 0.3;
  auto ref_step = [&](double* y, double* v, double u) {
    // x'' + 2 w x' + w^2 x = w^2 u, critically damped: closed form over h.
    const double e = std::exp(-w * h);
    const double x0 = *y - u, v0 = *v;
    *y = u + (x0 + (v0 + w * x0) * h) * e;
    *v = (v0 - w * (v0 + w * x0) * h) * e;
  };
  double ym[2] = {0.0, 0.0}, vm[2] = {0.0, 0.0};
  for (size_t k = 0; k < run.trace.size(); ++k) {
    const double t = k * h;
    double y[2];
    for (int i = 0; i < 2; ++i) y[i] = lag[i][0].y + lag[i][1].y;
    ASSERT_NEAR(run.trace[k].y_p_all[0], y[0], 1e-10) << t;
    ASSERT_NEAR(run.trace[k].y_p_all[1], y[1], 1e-10) << t;
    ASSERT_NEAR(run.trace[k].y_m_all[0], ym[0], 1e-10) << t;
    double u[2];
    for (int i = 0; i < 2; ++i) {
      const double e = ym[i] - y[i];
      I[i] += ki[i] * h * e;
      u[i] = kp[i] * e + I[i];
    }
    ASSERT_NEAR(run.trace[k].u_p_all[0], u[0], 1e-10) << t;
    ASSERT_NEAR(run.trace[k].u_p_all[1], u[1], 1e-10) << t;
    for (int j = 0; j < 2; ++j) {
      u_past[j].push_front(u[j]);
      u_past[j].pop_back();
    }
    for (auto& row : lag) {
      for (auto& g : row) {
        const double a = std::exp(-h / g.tau);
        // u_past[j][d] is u_j[k - d] (index 0 is u_j[k]).
        g.y = a * g.y + g.K * (1 - a) * u_past[g.j][g.d];
      }
    }
    // The command held over [t, t + h): output 2 steps to 1 at 60 min.
    const double c[2] = {1.0, t + 1e-9 >= 60.0 ? 1.0 : 0.0};
    for (int i = 0; i < 2; ++i) ref_step(&ym[i], &vm[i], c[i]);
  }
}

// Run takes the fused loop (adaptive/fused_loop.h) where it applies; its
// summary and metrics must be the block diagram's, which the tests above
// check against exact solutions and independent simulations: to the last bit
// (relative_tolerance 0), or to rounding for a plant the fused loop steps by
// its dense product.
void ExpectTheDiagramsNumbers(const Region& r,
                              const ControllerParameters& S,
                              double relative_tolerance = 0.0) {
  SCOPED_TRACE(r.name);
  const ClosedLoop loop(r);
  ASSERT_TRUE(loop.fused());
  const auto fused = loop.Run(S);
  const auto diagram = loop.RunOnDiagram(S);
  EXPECT_EQ(fused.summary.termination, diagram.summary.termination);
  EXPECT_EQ(fused.summary.message, diagram.summary.message);
  EXPECT_EQ(fused.summary.method, diagram.summary.method);
  EXPECT_EQ(fused.summary.t_end, diagram.summary.t_end);
  EXPECT_EQ(fused.summary.sample_hits, diagram.summary.sample_hits);
  EXPECT_EQ(fused.summary.steps, diagram.summary.steps);
  ASSERT_EQ(fused.ok(), diagram.ok());
  if (!fused.ok()) return;
  const Metrics &a = *fused.metrics, &b = *diagram.metrics;
  for (auto field : {&Metrics::rms, &Metrics::me, &Metrics::st, &Metrics::pi,
                     &Metrics::band}) {
    if (relative_tolerance == 0.0) {
      EXPECT_EQ(a.*field, b.*field);
    } else {
      EXPECT_NEAR(a.*field, b.*field, relative_tolerance * std::abs(b.*field));
    }
  }
  EXPECT_EQ(a.settled, b.settled);
}

// A stable 7-state plant of 2 inputs and 2 outputs (every
// state coupled, so the fused loop's dense product steps it), with a direct
// term, under `controller`.
std::string DensePlantRegion(const std::string& controller,
                             const std::string& extra) {
  std::string A = "[", B = "[", C = "[";
  for (int i = 0; i < 7; ++i) {
    A += i ? ", [" : "[";
    B += i ? ", [" : "[";
    for (int j = 0; j < 7; ++j) {
      const double v = 0.3 * std::sin(1.7 * i + 2.3 * j + 0.4) -
                       (i == j ? 2.0 + 0.1 * i : 0.0);
      A += (j ? ", " : "") + std::to_string(v);
    }
    // The first two states driven and sensed most (C B near I, as the MRAC
    // needs).
    B += std::to_string(i == 0 ? 1.0 : 0.2 * std::cos(0.9 * i)) + ", " +
         std::to_string(i == 1 ? 1.0 : 0.2 * std::sin(1.3 * i + 0.2));
    A += "]";
    B += "]";
  }
  for (int i = 0; i < 2; ++i) {
    C += i ? ", [" : "[";
    for (int j = 0; j < 7; ++j)
      C += (j ? ", " : "") +
           std::to_string(j == i ? 1.0 : 0.1 * std::cos(0.7 * i * j + j));
    C += "]";
  }
  return "name = \"dense-7\"\n[plant]\nkind = \"state-space\"\nA = " + A +
         "]\nB = " + B + "]\nC = " + C +
         "]\nD = [[0.05, 0.0], [0.0, 0.02]]\nx0 = [0.1, 0, 0, 0, 0, 0, "
         "-0.1]\n" +
         controller +
         "[reference]\nomega = [1.0, 1.5]\nzeta = [0.9, 1.0]\n"
         "command = [{t = 0.0, value = [1.0, -0.5]}, {t = 4.0, value = [0.0, "
         "1.0]}]\n[simulation]\nhorizon = 9.987\n" +
         extra;
}

TEST(FusedLoop, GivesTheDiagramsNumbersForEveryPlantAndController) {
  // The antenna (a modal plant, grouped by mode), at S0 and elsewhere.
  Region antenna = DefaultAntennaRegion();
  ExpectTheDiagramsNumbers(antenna, antenna.parameters);
  ControllerParameters S = antenna.parameters;
  S.Set("sigma1", 0.2);
  S.Set("L", 80.0);
  ExpectTheDiagramsNumbers(antenna, S);
  antenna.performance.measure_from = 2.0;
  ExpectTheDiagramsNumbers(antenna, antenna.parameters);

  // A plant without states (a pure dead time), transfer matrices with dead
  // times (Wood-Berry), a biproper entry with and without one (a direct term
  // a sample or the dead time late).
  const Region dead_time = ParseRegion(
      PidRegion("kind = \"transfer-function\"\nnum = [1.0]\nden = [1.0]\n"
                "delay = 0.35"),
      "delay.toml");
  ExpectTheDiagramsNumbers(dead_time, dead_time.parameters);
  const Region wood_berry = ParseRegion(kWoodBerry, "wood-berry.toml");
  ASSERT_TRUE(ClosedLoop(wood_berry).Run(wood_berry.parameters).ok());
  ExpectTheDiagramsNumbers(wood_berry, wood_berry.parameters);
  for (const char* delay : {"0.0", "0.1"}) {
    const Region r = ParseRegion(
        PidRegion(std::string("kind = \"transfer-function\"\nnum = [2.0, "
                              "1.0]\nden = [1.0, 1.0]\ndelay = ") +
                  delay),
        "biproper.toml");
    ExpectTheDiagramsNumbers(r, r.parameters);  // diverges: kp 1.5 too high
    ControllerParameters gentle = r.parameters;
    gentle.Set("kp", 0.3);
    gentle.Set("kd", 0.0);
    ASSERT_TRUE(ClosedLoop(r).Run(gentle).ok()) << delay;
    ExpectTheDiagramsNumbers(r, gentle);
  }

  // A dense plant with a direct term, a command schedule and a horizon that
  // is not a whole number of samples: under the 2x2 MRAC, and under two PID
  // loops crossed, limited and filtered.
  const Region mrac = ParseRegion(
      DensePlantRegion("[controller]\nkind = \"mrac\"\nsample_period = 0.01\n"
                       "T = [1, 1, 1, 1, 1, 1, 1, 1]\n"
                       "Tbar = [2, 2, 2, 2, 2, 2, 2, 2]\n[parameters]\n"
                       "sigma1 = 0.1\nsigma2 = 0.2\nL = 3.0\nLtilde = 2.0\n",
                       ""),
      "dense-mrac.toml");
  ASSERT_TRUE(ClosedLoop(mrac).Run(mrac.parameters).ok());
  ExpectTheDiagramsNumbers(mrac, mrac.parameters, 1e-12);
  const Region pid =
      ParseRegion(DensePlantRegion(
                      "[controller]\nkind = \"pid\"\nsample_period = 0.01\n"
                      "derivative_filter = 0.05\nu_min = -0.8\nu_max = 0.8\n"
                      "pairing = [2, 1]\n[parameters]\nkp_1 = 1.2\nki_1 = 0.9\n"
                      "kd_1 = 0.05\nkp_2 = -0.7\nki_2 = -0.4\nkd_2 = 0.0\n",
                      "[performance]\nmeasure_from = 0.5\n"),
                  "dense-pid.toml");
  ASSERT_TRUE(ClosedLoop(pid).Run(pid.parameters).ok());
  ExpectTheDiagramsNumbers(pid, pid.parameters, 1e-12);

  // A run that diverges ends at the same sample with the same message.
  ControllerParameters wild = mrac.parameters;
  wild.Set("L", 1e9);
  wild.Set("Ltilde", 1e9);
  wild.Set("sigma1", 0.0);
  wild.Set("sigma2", 0.0);
  const auto diverged = ClosedLoop(mrac).Run(wild);
  ASSERT_FALSE(diverged.ok());
  EXPECT_EQ(diverged.summary.termination, plants::Termination::kDiverged);
  ExpectTheDiagramsNumbers(mrac, wild, 1e-12);
}

TEST(FusedLoop, GivesTheDiagramsNumbersOnTheShippedExamples) {
  // docs/plants.md's examples: a DC motor and two thermal zones under the
  // MRAC, a first-order process with dead time, a fourth-order lag and the
  // Wood-Berry column under PID.
  for (const char* name : {"dc-motor-mrac", "two-zone-mrac", "fopdt-pid",
                           "high-order-lag-pid", "wood-berry-pi"}) {
    const Region r =
        LoadRegionFile(std::string(EXAMPLES_DIR) + "/" + name + ".toml");
    ASSERT_TRUE(ClosedLoop(r).Run(r.parameters).ok()) << name;
    ExpectTheDiagramsNumbers(r, r.parameters);
  }
}

// The fused loop writes its error histories in place into vectors kept on
// the thread (adaptive/closed_loop.cc): a run after one that diverged early
// (its vectors' tails left from the run before), after one of a longer or
// shorter horizon, or after a run on the block diagram still gives the
// diagram's numbers to the bit.
TEST(FusedLoop, ARunAfterADivergedOrLongerOneGivesTheDiagramsNumbers) {
  Region r = DefaultAntennaRegion();
  const ClosedLoop loop(r);
  ControllerParameters wild = r.parameters;
  wild.Set("L", 1.0e9);
  wild.Set("Ltilde", 1.0e9);
  wild.Set("sigma1", 0.0);
  wild.Set("sigma2", 0.0);
  const auto diverged = loop.Run(wild);
  ASSERT_FALSE(diverged.ok());
  ASSERT_LT(diverged.summary.t_end, 1.0);  // stopped long before the horizon
  ExpectTheDiagramsNumbers(r, r.parameters);
  Region longer = r;
  longer.simulation.horizon = 2.0 * r.simulation.horizon;
  ASSERT_TRUE(ClosedLoop(longer).Run(longer.parameters).ok());
  ExpectTheDiagramsNumbers(r, r.parameters);
  Region shorter = r;
  shorter.simulation.horizon = 0.5 * r.simulation.horizon;
  ExpectTheDiagramsNumbers(shorter, shorter.parameters);
  ExpectTheDiagramsNumbers(r, r.parameters);
}

TEST(FusedLoop, GivesTheDiagramsNumbersUnderDisturbancesAndScenarioSignals) {
  // The region's own disturbances: a force on the actuator (step, sinusoid)
  // and noise on the sensed output.
  for (const char* kind : {"step", "sinusoid", "noise"}) {
    Region r = DefaultAntennaRegion();
    r.name = kind;
    r.disturbance = kind;
    // (noise of 0.05 makes the antenna's loop diverge, on both paths alike)
    r.disturbance_model.amplitude = std::string(kind) == "noise" ? 0.002 : 0.05;
    r.disturbance_model.frequency = 2.0;
    r.disturbance_model.start = 3.0;
    r.disturbance_model.seed = 7;
    ASSERT_TRUE(ClosedLoop(r).Run(r.parameters).ok()) << kind;
    ExpectTheDiagramsNumbers(r, r.parameters);
  }
  // A scenario's signals on a plant with a dead time and two inputs (the
  // force reaches the first input's delay register).
  auto signals = std::make_shared<LoopSignals>();
  signals->command = [](double t) { return t < 5.0 ? 1.0 : -0.5; };
  signals->actuator = [](double t) { return t > 2.0 ? 0.1 : 0.0; };
  signals->sensor = [](long k, double) { return 0.01 * std::sin(0.7 * k); };
  const Region wood_berry = ParseRegion(kWoodBerry, "wood-berry.toml");
  const ClosedLoop loop(wood_berry, false, signals);
  ASSERT_TRUE(loop.fused());
  const auto fused = loop.Run(wood_berry.parameters);
  const auto diagram = loop.RunOnDiagram(wood_berry.parameters);
  ASSERT_TRUE(fused.ok() && diagram.ok());
  EXPECT_EQ(fused.metrics->pi, diagram.metrics->pi);
  EXPECT_EQ(fused.metrics->st, diagram.metrics->st);
  // ... and the signals count: without them the PI is another.
  EXPECT_NE(fused.metrics->pi,
            ClosedLoop(wood_berry).Run(wood_berry.parameters).metrics->pi);
}

// The dense product's order of operations, written out one row and one term
// at a time (adaptive/dense_product.h): four columns a pass, the passes added
// from the first, the one to three columns left added last.
std::vector<double> ProductInTheDocumentedOrder(const std::vector<double>& m,
                                                int rows,
                                                int cols,
                                                const std::vector<double>& z) {
  auto at = [&](int i, int j) {
    return m[static_cast<size_t>(j) * static_cast<size_t>(rows) +
             static_cast<size_t>(i)] *
           z[static_cast<size_t>(j)];
  };
  std::vector<double> out(static_cast<size_t>(rows));
  for (int i = 0; i < rows; ++i) {
    double sum = 0.0;
    int j = 0;
    for (; j + 4 <= cols; j += 4) {
      const double pass =
          (at(i, j) + at(i, j + 1)) + (at(i, j + 2) + at(i, j + 3));
      sum = j == 0 ? pass : sum + pass;
    }
    if (cols - j == 1) sum += at(i, j);
    if (cols - j == 2) sum += at(i, j) + at(i, j + 1);
    if (cols - j == 3) sum += (at(i, j) + at(i, j + 1)) + at(i, j + 2);
    out[static_cast<size_t>(i)] = sum;
  }
  return out;
}

TEST(DenseProduct, EveryKernelSumsInTheDocumentedOrderToTheBit) {
  EXPECT_EQ(DenseProductRows(22), 24);
  EXPECT_EQ(DenseProductRows(20), 20);
  EXPECT_EQ(DenseProductRows(5), 8);
  std::mt19937 rng(17);
  // Entries of mixed magnitudes and signs, so that another order of the
  // additions rounds differently (checked below).
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-20, 20);
  auto entry = [&] { return std::ldexp(mantissa(rng), exponent(rng)); };
  bool four_wide_ran = false;
  int rows_where_the_order_matters = 0;
  for (int rows : {4, 8, 12, 16, 20, 24, 28, 36}) {
    for (int cols : {4, 5, 6, 7, 8, 13, 22, 31}) {
      std::vector<double> m(static_cast<size_t>(rows * cols)),
          z(static_cast<size_t>(cols));
      for (double& v : m) v = entry();
      for (double& v : z) v = entry();
      const std::vector<double> expected =
          ProductInTheDocumentedOrder(m, rows, cols, z);
      std::vector<double> two(static_cast<size_t>(rows)), four(two),
          dispatched(two);
      detail::DenseProductTwoWide(m.data(), rows, cols, z.data(), two.data());
      DenseProduct(m.data(), rows, cols, z.data(), dispatched.data());
      const bool ran = detail::DenseProductFourWide(m.data(), rows, cols,
                                                    z.data(), four.data());
      four_wide_ran = four_wide_ran || ran;
      for (int i = 0; i < rows; ++i) {
        const auto k = static_cast<size_t>(i);
        SCOPED_TRACE(::testing::Message()
                     << rows << " x " << cols << ", row " << i);
        EXPECT_EQ(std::memcmp(&two[k], &expected[k], sizeof(double)), 0)
            << two[k] << " against " << expected[k];
        EXPECT_EQ(std::memcmp(&dispatched[k], &expected[k], sizeof(double)), 0);
        if (ran) {
          EXPECT_EQ(std::memcmp(&four[k], &expected[k], sizeof(double)), 0)
              << four[k] << " against " << expected[k];
        }
        // Left to right, one term at a time: another order.
        double naive = 0.0;
        for (int j = 0; j < cols; ++j)
          naive +=
              m[static_cast<size_t>(j * rows + i)] * z[static_cast<size_t>(j)];
        if (naive != expected[k]) ++rows_where_the_order_matters;
      }
    }
  }
  EXPECT_GT(rows_where_the_order_matters, 100);  // the test tells orders apart
  // Shapes the kernels do not take are refused, not read past.
  std::vector<double> small(12), out(4);
  EXPECT_THROW(DenseProduct(small.data(), 4, 3, small.data(), out.data()),
               std::invalid_argument);
  EXPECT_THROW(DenseProduct(small.data(), 2, 4, small.data(), out.data()),
               std::invalid_argument);
  if (!four_wide_ran)
    std::printf("(this processor has no AVX2: the four-wide kernel not run)\n");
}

TEST(FusedLoop, IsNotTakenWhereItDoesNotApply) {
  EXPECT_FALSE(ClosedLoop(DefaultAntennaRegion(), /*open_loop=*/true).fused());
  // A trace and CVODE take the diagram: their runs carry what only it
  // produces (the samples; the integrator's steps).
  const Region r = DefaultAntennaRegion();
  const ClosedLoop loop(r);
  EXPECT_FALSE(loop.Run(r.parameters, /*record_trace=*/true).trace.empty());
  EXPECT_GT(loop.Run(r.parameters, false, plants::SimulationMethod::kCvode)
                .summary.rhs_evaluations,
            0);
}

}  // namespace
}  // namespace adaptune::adaptive
