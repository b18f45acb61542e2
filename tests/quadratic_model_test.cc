// The model strategy's numerical step (engine/quadratic_model.h) against
// exact solutions: quadratics it must reproduce, trust-region problems solved
// independently by search over the disc, bounds it must respect.

#include "engine/quadratic_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <vector>

namespace {

using adaptune::engine::ModelStep;
using adaptune::engine::QuadraticModelStep;
using adaptune::engine::TrustRegionStep;
using Vector = std::vector<double>;

constexpr double kInf = std::numeric_limits<double>::infinity();

// The data argument: each point's values, then f there.
Vector Data(const std::vector<Vector>& points,
            const std::function<double(const Vector&)>& f) {
  Vector out;
  for (const auto& p : points) {
    out.insert(out.end(), p.begin(), p.end());
    out.push_back(f(p));
  }
  return out;
}

// f = 3 + (x - 1)^2 + 2 (y + 0.5)^2 + (x - 1)(y + 0.5): minimum 3 at
// (1, -0.5).
double Bowl(const Vector& v) {
  const double a = v[0] - 1.0, b = v[1] + 0.5;
  return 3.0 + a * a + 2.0 * b * b + a * b;
}

TEST(QuadraticModel, SixPointsOfAQuadraticGiveItsMinimumExactly) {
  const Vector center = {0.8, -0.3};
  const std::vector<Vector> points = {center,      {1.0, -0.3}, {0.8, -0.1},
                                      {0.6, -0.3}, {0.8, -0.5}, {1.0, -0.1}};
  // Radius 1 in units of scale 1: the minimum, 0.28 away, lies inside.
  const ModelStep s =
      QuadraticModelStep(center, 1.0, {1.0, 1.0}, {-kInf, -kInf}, {kInf, kInf},
                         Data(points, Bowl));
  EXPECT_EQ(s.points, 6);
  EXPECT_NEAR(s.point[0], 1.0, 1e-12);
  EXPECT_NEAR(s.point[1], -0.5, 1e-12);
  EXPECT_NEAR(s.predicted, Bowl(center) - 3.0, 1e-12);
  EXPECT_NEAR(s.length, std::hypot(0.2, -0.2), 1e-12);
}

// The model takes the nearest distinct experiments; a session repeats points
// (cached answers), and many repeats of the nearest one, more than the model
// takes, change nothing in the model: the same step to the bit as without
// them (coverage aside, which counts every experiment near the center).
TEST(QuadraticModel, RepeatsOfTheNearestPointChangeNothingInTheModel) {
  const Vector center = {0.8, -0.3};
  std::vector<Vector> points;
  for (int i = 0; i < 40; ++i)
    points.push_back(
        {0.8 + 0.3 * std::sin(1.7 * i), -0.3 + 0.25 * std::cos(2.3 * i)});
  const Vector nearest = {0.81, -0.29};
  points.push_back(nearest);
  const Vector without = Data(points, Bowl);
  for (int i = 0; i < 60; ++i) points.push_back(nearest);
  const Vector with = Data(points, Bowl);
  const ModelStep a = QuadraticModelStep(center, 0.2, {1.0, 1.0},
                                         {-kInf, -kInf}, {kInf, kInf}, without);
  const ModelStep b = QuadraticModelStep(center, 0.2, {1.0, 1.0},
                                         {-kInf, -kInf}, {kInf, kInf}, with);
  EXPECT_EQ(a.points, 7);  // (n+1)(n+2)/2 + n/2 of them
  EXPECT_EQ(b.points, a.points);
  EXPECT_EQ(b.near, a.near);
  EXPECT_EQ(b.point, a.point);
  EXPECT_EQ(b.predicted, a.predicted);
  EXPECT_EQ(b.length, a.length);
  // and the quadratic itself: its minimum (1, -0.5) lies 0.28 from the
  // center, outside the radius 0.2, so the step goes to the edge.
  EXPECT_NEAR(a.length, 1.0, 1e-12);
}

TEST(QuadraticModel, TheLeastFrobeniusInterpolantOfASeparableQuadraticIsIt) {
  // Five points (the design: the center and a step each way per parameter)
  // fix c, g and the diagonal; the least-norm Hessian has no cross term,
  // which is exact for a separable f.
  auto f = [](const Vector& v) {
    return std::pow(v[0] - 2.0, 2) + 4.0 * std::pow(v[1] - 1.0, 2);
  };
  const Vector center = {1.5, 1.2};
  const std::vector<Vector> points = {
      center, {1.6, 1.2}, {1.4, 1.2}, {1.5, 1.3}, {1.5, 1.1}};
  const ModelStep s = QuadraticModelStep(
      center, 10.0, {1.0, 1.0}, {-kInf, -kInf}, {kInf, kInf}, Data(points, f));
  EXPECT_EQ(s.points, 5);
  EXPECT_NEAR(s.point[0], 2.0, 1e-10);
  EXPECT_NEAR(s.point[1], 1.0, 1e-10);
  EXPECT_NEAR(s.predicted, f(center), 1e-10);
}

TEST(QuadraticModel, MorePointsThanCoefficientsFitAQuadraticExactly) {
  // Least squares through consistent data is the quadratic itself.
  const Vector center = {0.8, -0.3};
  std::vector<Vector> points = {center};
  for (int i = 0; i < 12; ++i)
    points.push_back({0.8 + 0.3 * std::cos(i), -0.3 + 0.2 * std::sin(2.0 * i)});
  const ModelStep s =
      QuadraticModelStep(center, 1.0, {1.0, 1.0}, {-kInf, -kInf}, {kInf, kInf},
                         Data(points, Bowl));
  EXPECT_EQ(s.points, 7);  // (n+1)(n+2)/2 + n/2 nearest
  EXPECT_NEAR(s.point[0], 1.0, 1e-10);
  EXPECT_NEAR(s.point[1], -0.5, 1e-10);
}

TEST(QuadraticModel, AMinimumOutsideTheRadiusIsApproachedOnItsEdge) {
  const Vector center = {0.8, -0.3};
  const std::vector<Vector> points = {center,      {1.0, -0.3}, {0.8, -0.1},
                                      {0.6, -0.3}, {0.8, -0.5}, {1.0, -0.1}};
  // Radius 0.1 x scale 0.5: the step is 0.05 long, and on the model (here
  // f itself) no point of that circle is lower (checked on 20000 of them).
  const ModelStep s =
      QuadraticModelStep(center, 0.1, {0.5, 0.5}, {-kInf, -kInf}, {kInf, kInf},
                         Data(points, Bowl));
  EXPECT_NEAR(std::hypot(s.point[0] - 0.8, s.point[1] + 0.3), 0.05, 1e-10);
  EXPECT_NEAR(s.length, 1.0, 1e-10);
  double lowest = kInf;
  for (int i = 0; i < 20000; ++i) {
    const double t = 2.0 * M_PI * i / 20000.0;
    lowest = std::min(
        lowest, Bowl({0.8 + 0.05 * std::cos(t), -0.3 + 0.05 * std::sin(t)}));
  }
  EXPECT_LE(Bowl(s.point), lowest + 1e-9);
  EXPECT_NEAR(s.predicted, Bowl(center) - Bowl(s.point), 1e-12);
}

TEST(QuadraticModel, ABoundHoldsTheStepAndTheRestIsSolvedOnIt) {
  // Upper bound x <= 0.9: the step stops there, and y takes its best value
  // for x = 0.9: d/dy = 4 (y + 0.5) + (x - 1) = 0, y = -0.475.
  const Vector center = {0.8, -0.3};
  const std::vector<Vector> points = {center,      {0.9, -0.3}, {0.8, -0.1},
                                      {0.6, -0.3}, {0.8, -0.5}, {0.9, -0.1}};
  const ModelStep s = QuadraticModelStep(
      center, 1.0, {1.0, 1.0}, {-kInf, -kInf}, {0.9, kInf}, Data(points, Bowl));
  EXPECT_DOUBLE_EQ(s.point[0], 0.9);
  EXPECT_NEAR(s.point[1], -0.475, 1e-10);
}

TEST(QuadraticModel, CoverageSaysWhichDirectionTheExperimentsMiss) {
  // Experiments only along x: nothing tells the model about y.
  auto f = [](const Vector& v) { return v[0] * v[0] + v[1]; };
  const ModelStep line = QuadraticModelStep(
      {0.0, 0.0}, 1.0, {1.0, 1.0}, {-kInf, -kInf}, {kInf, kInf},
      Data({{0.0, 0.0}, {0.5, 0.0}, {-0.5, 0.0}, {1.0, 0.0}}, f));
  EXPECT_NEAR(line.coverage, 0.0, 1e-12);
  EXPECT_NEAR(std::abs(line.thinnest[1]), 1.0, 1e-12);
  // One step each way along each axis, one radius long: every direction is
  // covered by sqrt(2) (the least singular value of [I; -I]).
  const ModelStep cross = QuadraticModelStep(
      {0.0, 0.0}, 1.0, {1.0, 1.0}, {-kInf, -kInf}, {kInf, kInf},
      Data({{0.0, 0.0}, {1.0, 0.0}, {-1.0, 0.0}, {0.0, 1.0}, {0.0, -1.0}}, f));
  EXPECT_NEAR(cross.coverage, std::sqrt(2.0), 1e-12);
  EXPECT_EQ(cross.near, 5);
}

TEST(QuadraticModel, BadArgumentsAreRefusedWithTheReason) {
  EXPECT_THROW(
      QuadraticModelStep({0.0}, 0.0, {1.0}, {-kInf}, {kInf}, {0.0, 1.0}),
      std::invalid_argument);
  EXPECT_THROW(
      QuadraticModelStep({0.0}, 1.0, {1.0}, {-kInf}, {kInf}, {0.0, 1.0, 2.0}),
      std::invalid_argument);
  EXPECT_THROW(
      QuadraticModelStep({0.0}, 1.0, {0.0}, {-kInf}, {kInf}, {0.0, 1.0}),
      std::invalid_argument);
}

// The trust-region subproblem against a search over the disc.
double Q(const Vector& g, const std::vector<Vector>& h, const Vector& s) {
  return g[0] * s[0] + g[1] * s[1] +
         0.5 * (h[0][0] * s[0] * s[0] + 2 * h[0][1] * s[0] * s[1] +
                h[1][1] * s[1] * s[1]);
}

double LowestOnTheDisc(const Vector& g,
                       const std::vector<Vector>& h,
                       double radius) {
  double lowest = 0.0;
  for (int r = 1; r <= 400; ++r)
    for (int i = 0; i < 1000; ++i) {
      const double t = 2.0 * M_PI * i / 1000.0, rr = radius * r / 400.0;
      lowest = std::min(lowest, Q(g, h, {rr * std::cos(t), rr * std::sin(t)}));
    }
  return lowest;
}

TEST(TrustRegion, MatchesASearchOverTheDiscInEveryCase) {
  struct Case {
    const char* what;
    Vector g;
    std::vector<Vector> h;
    double radius;
  };
  const std::vector<Case> cases = {
      {"convex, inside", {1.0, -1.0}, {{4.0, 1.0}, {1.0, 3.0}}, 2.0},
      {"convex, on the edge", {1.0, -1.0}, {{4.0, 1.0}, {1.0, 3.0}}, 0.1},
      {"indefinite", {0.3, 0.2}, {{1.0, 0.0}, {0.0, -2.0}}, 1.0},
      {"concave", {0.0, 1.0}, {{-1.0, 0.5}, {0.5, -3.0}}, 0.7},
      {"linear", {3.0, 4.0}, {{0.0, 0.0}, {0.0, 0.0}}, 1.5},
      {"hard case", {1.0, 0.0}, {{1.0, 0.0}, {0.0, -2.0}}, 1.0},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.what);
    const Vector s = TrustRegionStep(c.g, c.h, c.radius);
    EXPECT_LE(std::hypot(s[0], s[1]), c.radius * (1 + 1e-12));
    EXPECT_LE(Q(c.g, c.h, s), LowestOnTheDisc(c.g, c.h, c.radius) + 1e-6);
  }
  // The convex case inside: the Newton step -H^-1 g exactly.
  const Vector newton =
      TrustRegionStep({1.0, -1.0}, {{4.0, 1.0}, {1.0, 3.0}}, 2.0);
  EXPECT_NEAR(newton[0], -4.0 / 11.0, 1e-14);
  EXPECT_NEAR(newton[1], 5.0 / 11.0, 1e-14);
  // The hard case: g has no part along the negative curvature; the step goes
  // along it to the edge: s = (-1/3, +-sqrt(1 - 1/9)).
  const Vector hard =
      TrustRegionStep({1.0, 0.0}, {{1.0, 0.0}, {0.0, -2.0}}, 1.0);
  EXPECT_NEAR(hard[0], -1.0 / 3.0, 1e-12);
  EXPECT_NEAR(std::abs(hard[1]), std::sqrt(8.0 / 9.0), 1e-12);
}

}  // namespace
