// Scenarios: the strict TOML format, the regions they define, the long run,
// and the disturbances, checked against exact solutions.

#include "adaptive/scenario.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "plants/linear_plants.h"
#include "plants/primitives.h"

namespace adaptune::adaptive {
namespace {

using ::testing::HasSubstr;

std::string Minimal(const std::string& segments) {
  return "name = \"s\"\nduration = 12.0\ninterval = 6.0\n" + segments;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseScenario(text, "test.toml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Scenario, TheBuiltInScenarioReadsBackFromItsOwnText) {
  const Scenario s = BuiltinScenario();
  const Scenario back = ParseScenario(ScenarioToToml(s), "printed");
  EXPECT_EQ(ScenarioToToml(back), ScenarioToToml(s));
  ASSERT_EQ(back.segments.size(), 6u);
  EXPECT_FALSE(back.segments[2].announced);
  EXPECT_FALSE(back.segments[4].learned);
  EXPECT_EQ(back.num_windows(), 48);
}

TEST(Scenario, BadInputNamesTheKeyAndTheLine) {
  EXPECT_THAT(ErrorOf(Minimal("[[segments]]\nstart = 1.0\nregion = \"a\"\n")),
              HasSubstr("first segment starts at 0"));
  EXPECT_THAT(ErrorOf(Minimal("[[segments]]\nstart = 0.0\nregion = \"a\"\n"
                              "[[segments]]\nstart = 5.0\nregion = \"b\"\n")),
              HasSubstr("multiple of the interval"));
  EXPECT_THAT(ErrorOf(Minimal("[[segments]]\nstart = 0.0\nregion = \"a\"\n"
                              "colour = 3\n")),
              HasSubstr("test.toml:7"));
  EXPECT_THAT(ErrorOf(Minimal("[[segments]]\nstart = 0.0\nregion = \"a\"\n"
                              "disturbance = \"sinusoid\"\n")),
              HasSubstr("frequency > 0"));
  EXPECT_THAT(ErrorOf(Minimal("[[segments]]\nstart = 0.0\nregion = \"a\"\n"
                              "[[segments.modes]]\nmode = 9\n")),
              HasSubstr("mode 9 does not exist"));
  // One name, two sets of conditions.
  EXPECT_THAT(ErrorOf(Minimal("[[segments]]\nstart = 0.0\nregion = \"a\"\n"
                              "[[segments]]\nstart = 6.0\nregion = \"a\"\n"
                              "[segments.reference]\nomega = 3.0\n")),
              HasSubstr("other conditions"));
  EXPECT_THAT(ErrorOf("name = \"s\"\nduration = 13.0\ninterval = 6.0\n"
                      "[[segments]]\nstart = 0.0\nregion = \"a\"\n"),
              HasSubstr("whole number of intervals"));
  EXPECT_THAT(ErrorOf(Minimal("")), HasSubstr("at least one [[segments]]"));
}

// A region's experiment (two slews from rest, the second measured) is the
// long run's second window under the same conditions: two different set-ups
// of the diagram (the region's own signals, the scenario's) give the same
// numbers.
TEST(Scenario, ARegionsExperimentIsTheSecondWindowOfTheLongRun) {
  Scenario s = BuiltinScenario();
  s.segments.resize(1);
  s.segments[0].disturbance = "sinusoid";
  s.segments[0].disturbance_model.amplitude = 0.05;
  s.segments[0].disturbance_model.frequency = 1.3;
  s.segments[0].region = "one";
  s.duration = 12.0;
  const Region region = ScenarioRegion(s, 0);
  const auto experiment = ClosedLoop(region).Run(region.parameters);
  ASSERT_TRUE(experiment.ok());
  ScenarioRun run(s, s.parameters);
  run.NextWindow();
  const auto second = run.NextWindow();
  ASSERT_TRUE(second.metrics);
  EXPECT_NEAR(second.metrics->rms, experiment.metrics->rms,
              1e-12 * experiment.metrics->rms);
  EXPECT_NEAR(second.metrics->me, experiment.metrics->me, 1e-12);
  EXPECT_NEAR(second.metrics->st, experiment.metrics->st, 1e-9);
  EXPECT_TRUE(run.done());
}

// A DC motor under the MRAC as a scenario's base region (its own file), the
// second segment with its own [segments.plant] (written by the test).
constexpr const char* kMotor =
    "name = \"motor\"\n[plant]\nkind = \"state-space\"\n"
    "A = [[0.0, 1.0], [0.0, -10.01]]\nB = [[0.0], [1.0]]\nC = [[1.0, 0.1]]\n"
    "[controller]\nkind = \"mrac\"\nsample_period = 0.01\n"
    "T = [200.0, 200.0, 200.0, 200.0]\nTbar = [200.0, 200.0, 200.0, 200.0]\n"
    "[reference]\nomega = 2.0\nzeta = 1.0\ncommand = 1.0\n"
    "[simulation]\nhorizon = 8.0\n";

class SegmentPlant : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/segment_plant_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::create_directories(dir_);
    std::ofstream(dir_ + "/motor.toml") << kMotor;
  }
  // Two windows of 4 s, the second in a segment whose [segments.plant] is
  // `plant` (nothing: no such table).
  Scenario Read(const std::string& plant) const {
    return ParseScenario(
        "name = \"m\"\nbase_region = \"motor.toml\"\nduration = 8.0\n"
        "interval = 4.0\namplitude = 0.5\n[[segments]]\nstart = 0.0\n"
        "region = \"nominal\"\n[[segments]]\nstart = 4.0\n"
        "region = \"changed\"\n" +
            (plant.empty() ? "" : "[segments.plant]\n" + plant),
        "m.toml", dir_);
  }
  std::string ErrorOf(const std::string& plant) const {
    try {
      Read(plant);
    } catch (const config::ConfigError& e) {
      return e.what();
    }
    return "";
  }
  std::string dir_;
};

TEST_F(SegmentPlant, ItsKeysAreReadOverTheBasePlant) {
  const Scenario s = Read("B = [[0.0], [0.5]]\n");
  ASSERT_TRUE(s.segments[1].plant);
  EXPECT_FALSE(s.segments[0].plant);
  const Region changed = ScenarioRegion(s, 1);
  EXPECT_EQ(changed.plant.B, (std::vector<std::vector<double>>{{0.0}, {0.5}}));
  // The keys it does not give are the base's.
  EXPECT_EQ(changed.plant.A, s.base.plant.A);
  EXPECT_EQ(changed.plant.C, s.base.plant.C);
  EXPECT_THAT(changed.description, HasSubstr("plant B changed"));
  EXPECT_EQ(ScenarioRegion(s, 0).plant.B, s.base.plant.B);
  // The printed scenario reads back to the same segments.
  const Scenario back = ParseScenario(ScenarioToToml(s), "printed", dir_);
  EXPECT_EQ(ScenarioToToml(back), ScenarioToToml(s));
  EXPECT_EQ(ScenarioRegion(back, 1).plant.B, changed.plant.B);
}

TEST_F(SegmentPlant, AnotherStructureIsRefusedNamingTheSegmentAndKey) {
  EXPECT_THAT(ErrorOf("A = [[0.0, 1.0, 0.0], [0.0, -10.0]]\n"),
              HasSubstr("m.toml:13"));
  EXPECT_THAT(ErrorOf("A = [[0.0, 1.0, 0.0], [0.0, -10.0]]\n"),
              HasSubstr("segments[2].plant.A"));
  EXPECT_THAT(ErrorOf("kind = \"transfer-function\"\nnum = [1.0]\n"
                      "den = [1.0, 10.0, 0.0]\n"),
              HasSubstr("segments[2].plant: the long run cannot carry its "
                        "state over to this plant: kind transfer-function"));
  EXPECT_THAT(ErrorOf("D = [[0.2]]\n"), HasSubstr("a direct term (D)"));
  EXPECT_THAT(ErrorOf("colour = 1\n"), HasSubstr("segments[2].plant.colour"));
}

// Given again with the same numbers, the plant is a second loop that takes
// the run over at 4 s: every sample of the run is the same to the bit as the
// run that keeps one loop (the state, gains and signals carried over whole).
TEST_F(SegmentPlant, TheSamePlantGivenAgainChangesNothing) {
  const Scenario one = Read("");
  const Scenario two = Read("x0 = [0.3, 0.0]\n");  // not the run's state
  ScenarioRun a(one, one.parameters, true), b(two, two.parameters, true);
  while (!a.done()) {
    const auto wa = a.NextWindow(), wb = b.NextWindow();
    ASSERT_TRUE(wa.metrics && wb.metrics);
    EXPECT_EQ(wa.metrics->pi, wb.metrics->pi);
  }
  ASSERT_EQ(a.trace().size(), b.trace().size());
  for (size_t k = 0; k < a.trace().size(); ++k) {
    EXPECT_EQ(a.trace()[k].y_p, b.trace()[k].y_p) << "t = " << a.trace()[k].t;
    EXPECT_EQ(a.trace()[k].u_p, b.trace()[k].u_p);
  }
}

// The long run through the change against the loop written out in the test:
// the motor's and the reference model's exact ZOH, the SISO law of eqs. 1-4
// in its backward-difference form (adaptive/mrac.h), Ad and Bd the new
// plant's from the first interval after 4 s.
TEST_F(SegmentPlant, TheLongRunSwitchesToTheNewPlantAtTheSegmentsStart) {
  const Scenario s = Read(
      "A = [[0.0, 1.0], [0.0, -5.005]]\n"
      "B = [[0.0], [0.5]]\n");
  const Region r = ScenarioRegion(s, 0);
  const double h = r.controller.sample_period;
  auto discretised = [h](const std::vector<std::vector<double>>& A,
                         const std::vector<std::vector<double>>& B) {
    plants::LinearModel m;
    m.A = Eigen::Matrix2d{{A[0][0], A[0][1]}, {A[1][0], A[1][1]}};
    m.B = Eigen::Vector2d{B[0][0], B[1][0]};
    m.C = Eigen::RowVector2d{1.0, 0.1};
    m.D = Eigen::MatrixXd::Zero(1, 1);
    return plants::DiscretizeZeroOrderHold(m, h);
  };
  const auto before = discretised(r.plant.A, r.plant.B);
  const auto after =
      discretised(ScenarioRegion(s, 1).plant.A, ScenarioRegion(s, 1).plant.B);
  const double w = 2.0, z = 1.0;
  plants::LinearModel rm;
  rm.A = Eigen::Matrix2d{{0.0, 1.0}, {-w * w, -2.0 * z * w}};
  rm.B = Eigen::Vector2d{0.0, w * w};
  rm.C = Eigen::RowVector2d{1.0, 0.0};
  rm.D = Eigen::MatrixXd::Zero(1, 1);
  const auto ref = plants::DiscretizeZeroOrderHold(rm, h);
  const auto& S = s.parameters;
  const double ci = 1.0 / (1.0 + h * S.Get("sigma1"));
  const double cp = 1.0 / (1.0 + h * S.Get("sigma2"));
  const double L = S.Get("L"), Lt = S.Get("Ltilde");

  ScenarioRun run(s, S, true);
  while (!run.done()) ASSERT_TRUE(run.NextWindow().metrics);
  Eigen::Vector2d x = Eigen::Vector2d::Zero(), xm = x;
  Eigen::Vector4d KI = Eigen::Vector4d::Zero(), KP = KI;
  const auto& trace = run.trace();
  ASSERT_EQ(trace.size(), 801u);
  double largest = 0.0;
  for (long k = 0; k <= 800; ++k) {
    const double t = k * h, um = r.reference.CommandAt(t);
    const double yp = x[0] + 0.1 * x[1], ym = xm[0], e = ym - yp;
    const Eigen::Vector4d rt(e, xm[0], xm[1], um);
    KI = (KI + h * L * e * rt * 200.0) * ci;
    KP = (KP + h * Lt * e * rt * 200.0) * cp;
    const double u = (KI + KP).dot(rt);
    const auto& sample = trace[static_cast<size_t>(k)];
    ASSERT_NEAR(sample.t, t, 1e-9);
    EXPECT_NEAR(sample.y_p, yp, 1e-10) << "t = " << t;
    EXPECT_NEAR(sample.u_p, u, 1e-8 * (1.0 + std::abs(u))) << "t = " << t;
    largest = std::max(largest, std::abs(u));
    const auto& p = t < 4.0 - 1e-9 ? before : after;
    x = p.Ad * x + p.Bd * u;
    xm = ref.Ad * xm + ref.Bd * um;
  }
  EXPECT_GT(largest, 0.1);  // the loop is driven, not at rest
  // Against the run that keeps the old plant, the second window differs.
  const Scenario same = Read("");
  ScenarioRun old(same, S, true);
  while (!old.done()) old.NextWindow();
  EXPECT_GT(std::abs(old.trace()[600].y_p - trace[600].y_p), 1e-4);
}

// A dead time that changes: the first-order lag 1 / (s + 1) under PI, its
// dead time 0.3 s (3 samples) then 0.5 s (5), against the loop written out
// in the test (adaptive/pid.h's discrete PI, kd = 0 and no limits, so u = kp
// e + I; the plant's input w_k = u_{k-d}, 0 before t = 0), the new dead time
// from the first interval after 4 s.
TEST_F(SegmentPlant, ADeadTimeMayChangeAndTheDelayLineCarriesOver) {
  std::ofstream(dir_ + "/lag.toml")
      << "name = \"lag\"\n[plant]\nkind = \"transfer-function\"\n"
         "num = [1.0]\nden = [1.0, 1.0]\ndelay = 0.3\n[controller]\n"
         "kind = \"pid\"\nsample_period = 0.1\n[parameters]\nkp = 0.8\n"
         "ki = 0.5\nkd = 0.0\n[reference]\nomega = 1.0\nzeta = 1.0\n"
         "command = 1.0\n[simulation]\nhorizon = 8.0\n";
  const Scenario s = ParseScenario(
      "name = \"d\"\nbase_region = \"lag.toml\"\nduration = 8.0\n"
      "interval = 4.0\namplitude = 1.0\n[[segments]]\nstart = 0.0\n"
      "region = \"short\"\n[[segments]]\nstart = 4.0\nregion = \"long\"\n"
      "[segments.plant]\ndelay = 0.5\n",
      "d.toml", dir_);
  const Region r = ScenarioRegion(s, 0);
  const double h = r.controller.sample_period;
  const auto model = plants::RealiseTransferFunction({1.0}, {1.0, 1.0});
  const auto p = plants::DiscretizeZeroOrderHold(model, h);
  plants::LinearModel rm;
  rm.A = Eigen::Matrix2d{{0.0, 1.0}, {-1.0, -2.0}};
  rm.B = Eigen::Vector2d{0.0, 1.0};
  rm.C = Eigen::RowVector2d{1.0, 0.0};
  rm.D = Eigen::MatrixXd::Zero(1, 1);
  const auto ref = plants::DiscretizeZeroOrderHold(rm, h);
  const double kp = 0.8, ki = 0.5;

  ScenarioRun run(s, s.parameters, true);
  while (!run.done()) ASSERT_TRUE(run.NextWindow().metrics);
  const auto& trace = run.trace();
  ASSERT_EQ(trace.size(), 81u);
  double x = 0.0, I = 0.0;
  Eigen::Vector2d xm = Eigen::Vector2d::Zero();
  std::vector<double> u;
  for (long k = 0; k <= 80; ++k) {
    const double t = k * h, um = r.reference.CommandAt(t);
    const double yp = model.C(0, 0) * x, e = xm[0] - yp;
    I += ki * h * e;
    u.push_back(kp * e + I);
    const auto& sample = trace[static_cast<size_t>(k)];
    ASSERT_NEAR(sample.t, t, 1e-9);
    EXPECT_NEAR(sample.y_p, yp, 1e-12) << "t = " << t;
    EXPECT_NEAR(sample.u_p, u.back(), 1e-12) << "t = " << t;
    const long d = t < 4.0 - 1e-9 ? 3 : 5;
    const double w = k >= d ? u[static_cast<size_t>(k - d)] : 0.0;
    x = p.Ad(0, 0) * x + p.Bd(0, 0) * w;
    xm = ref.Ad * xm + ref.Bd * um;
  }
}

// A segment's reference model per output: the two-zone MRAC (two outputs)
// with one omega per output; a count that is neither one nor the outputs' is
// refused naming the key.
TEST(Scenario, ASegmentsReferenceMayGiveOnePerOutput) {
  const std::string dir = EXAMPLES_DIR;
  auto text = [](const std::string& omega) {
    return "name = \"z\"\nbase_region = \"two-zone-mrac.toml\"\n"
           "duration = 12.0\ninterval = 6.0\n[[segments]]\nstart = 0.0\n"
           "region = \"a\"\n[[segments]]\nstart = 6.0\nregion = \"b\"\n"
           "[segments.reference]\nomega = " +
           omega + "\n";
  };
  const Scenario s = ParseScenario(text("[1.5, 3.0]"), "z.toml", dir);
  const Region b = ScenarioRegion(s, 1);
  EXPECT_EQ(b.reference.omega, (std::vector<double>{1.5, 3.0}));
  EXPECT_EQ(ScenarioRegion(s, 0).reference.omega, s.base.reference.omega);
  EXPECT_THAT(b.description, HasSubstr("reference omega [1.5, 3] rad/s"));
  const Scenario back = ParseScenario(ScenarioToToml(s), "printed", dir);
  EXPECT_EQ(ScenarioRegion(back, 1).reference.omega, b.reference.omega);
  ScenarioRun run(s, s.parameters);
  while (!run.done()) ASSERT_TRUE(run.NextWindow().metrics);
  // The number form still means every output, 0 the base's.
  EXPECT_EQ(ScenarioRegion(ParseScenario(text("2.0"), "z.toml", dir), 1)
                .reference.omega,
            (std::vector<double>{2.0}));
  EXPECT_EQ(ScenarioRegion(ParseScenario(text("0.0"), "z.toml", dir), 1)
                .reference.omega,
            s.base.reference.omega);
  auto error = [&](const std::string& omega) {
    try {
      ParseScenario(text(omega), "z.toml", dir);
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_THAT(error("[1.0, 2.0, 3.0]"), HasSubstr("omega"));
  EXPECT_THAT(error("[1.0, 0.0]"), HasSubstr("z.toml:12"));
  EXPECT_THAT(error("-1.0"), HasSubstr("must be >= 0"));
}

// A step force on one mode, open loop, from rest: the exact response of
// q'' + 2 zeta w q' + w^2 q = F is F / w^2 (1 - e^(-zeta w t) (cos wd t +
// zeta w / wd sin wd t)). A step is held exactly by the zero-order hold.
TEST(Disturbance, AStepForceGivesTheExactModalResponse) {
  Region r = DefaultAntennaRegion();
  r.plant.modal.modes = {{2.0, 0.1, 1.0, 0.0, 0.0}};
  r.plant.modal.rate_blend = 0.0;
  r.reference.y0 = {0.0};
  r.disturbance = "step";
  r.disturbance_model.amplitude = 0.3;
  r.simulation.horizon = 5.0;
  const auto run = ClosedLoop(r, /*open_loop=*/true).Run(r.parameters, true);
  ASSERT_TRUE(run.ok());
  const double w = 2.0, z = 0.1, F = 0.3, wd = w * std::sqrt(1 - z * z);
  double worst = 0.0;
  for (const auto& s : run.trace) {
    const double exact =
        F / (w * w) *
        (1 - std::exp(-z * w * s.t) *
                 (std::cos(wd * s.t) + z * w / wd * std::sin(wd * s.t)));
    worst = std::max(worst, std::abs(s.deflection - exact));
  }
  EXPECT_LT(worst, 1e-10);
}

// Sensor noise enters the measured output only: y_p - y is the noise, sample
// by sample.
TEST(Disturbance, SensorNoiseIsAddedToTheMeasuredOutputOnly) {
  Region r = DefaultAntennaRegion();
  r.plant.modal.rate_blend = 0.0;  // y = deflection
  r.disturbance = "noise";
  r.disturbance_model.amplitude = 1e-3;
  r.disturbance_model.seed = 11;
  r.simulation.horizon = 2.0;
  const auto run = ClosedLoop(r, true).Run(r.parameters, true);
  ASSERT_TRUE(run.ok());
  const Disturbance d = DisturbanceOf(r);
  for (size_t k = 0; k < run.trace.size(); ++k) {
    const auto& s = run.trace[k];
    ASSERT_NEAR(s.y_p - s.deflection, d.Sensor(static_cast<long>(k), s.t),
                1e-15)
        << "sample " << k;
  }
}

TEST(Disturbance, TheNoiseIsStandardNormal) {
  double sum = 0.0, squares = 0.0, fourth = 0.0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    const double x = GaussianAt(3, k);
    sum += x;
    squares += x * x;
    fourth += x * x * x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(squares / n, 1.0, 0.01);
  EXPECT_NEAR(fourth / n, 3.0, 0.05);  // the normal distribution's kurtosis
  EXPECT_NE(GaussianAt(3, 5), GaussianAt(4, 5));
  EXPECT_EQ(GaussianAt(3, 5), GaussianAt(3, 5));
}

TEST(Signature, APureSinusoidIsOneLineAtItsFrequency) {
  std::vector<double> t, u;
  for (int k = 0; k < 300; ++k) {
    t.push_back(0.01 * k);
    u.push_back(0.2 + 0.05 * std::sin(7.0 * 0.01 * k));
  }
  const Signature s = EffortSignature(t, u);
  EXPECT_NEAR(s.effort_rms, 0.05 / std::sqrt(2.0), 0.003);
  EXPECT_NEAR(s.effort_frequency, 7.0, 7.0 * 0.05);  // the grid's spacing
  EXPECT_GT(s.effort_line_share, 0.9);
}

// The spectrum's sums written directly (a cos and a sin per sample and
// frequency), as EffortSignature computed them before its rotating phasor.
Signature DirectSignature(const std::vector<double>& t,
                          const std::vector<double>& u) {
  Signature s;
  const size_t n = u.size();
  double mean = 0.0, power = 0.0;
  for (double x : u) mean += x;
  mean /= static_cast<double>(n);
  for (double x : u) power += (x - mean) * (x - mean);
  power /= static_cast<double>(n);
  s.effort_rms = std::sqrt(power);
  double best = 0.0;
  for (int i = 0; i < 120; ++i) {
    const double omega = 0.2 * std::pow(250.0, i / 119.0);
    double re = 0.0, im = 0.0;
    for (size_t k = 0; k < n; ++k) {
      re += (u[k] - mean) * std::cos(omega * t[k]);
      im -= (u[k] - mean) * std::sin(omega * t[k]);
    }
    const double amplitude = 2.0 * std::hypot(re, im) / static_cast<double>(n);
    if (amplitude > best) {
      best = amplitude;
      s.effort_frequency = omega;
    }
  }
  s.effort_line_share = std::min(1.0, 0.5 * best * best / power);
  return s;
}

TEST(Signature, EqualsTheDirectSumsOfItsSpectrum) {
  // A window of a supervised scenario's length (600 samples at 10 ms, from
  // t = 42 s) and a long one, each a mix of lines and noise; and a sampling
  // that is not uniform, which takes the direct sums.
  for (int n : {600, 5000}) {
    std::vector<double> t, u;
    for (int k = 0; k < n; ++k) {
      t.push_back(42.0 + 0.01 * k);
      u.push_back(0.3 * std::sin(3.1 * t.back()) +
                  0.1 * std::cos(17.0 * t.back() + 0.4) +
                  0.02 * GaussianAt(5, k));
    }
    const Signature a = EffortSignature(t, u), b = DirectSignature(t, u);
    EXPECT_EQ(a.effort_frequency, b.effort_frequency) << n;
    EXPECT_NEAR(a.effort_line_share, b.effort_line_share,
                1e-13 * b.effort_line_share)
        << n;
    EXPECT_EQ(a.effort_rms, b.effort_rms);
    t[n / 2] += 0.003;
    const Signature c = EffortSignature(t, u), d = DirectSignature(t, u);
    EXPECT_EQ(c.effort_line_share, d.effort_line_share);
  }
}

}  // namespace
}  // namespace adaptune::adaptive
