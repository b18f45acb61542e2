// The closed loop's core: one experiment per simulation path, and the cost
// per controller sample on the exact path (the fused loop, and the block
// diagram it replaced for such runs) beside independent references measured
// in the same run.
//   build/bench/simulate_bench --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
// Counters: rhs = CVODE right-hand-side evaluations per run, steps =
// integrator steps per run, per_sample = time per controller sample; the
// ...Ratio benchmarks' x_eigen and x_kernel = a dense plant's sample over one
// 20 x 20 product, timed in turn in each iteration.

#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "adaptive/closed_loop.h"
#include "adaptive/dense_product.h"
#include "adaptive/reference_model.h"
#include "plants/flexible_structure.h"
#include "plants/primitives.h"

namespace {

using adaptune::adaptive::ClosedLoop;
using adaptune::adaptive::DefaultAntennaRegion;
using adaptune::adaptive::Region;
using adaptune::plants::SimulationMethod;

// Counter "per_sample": seconds per controller sample (printed with an SI
// prefix, 81n = 81 ns).
void PerSample(benchmark::State& state, long samples) {
  state.counters["per_sample"] = benchmark::Counter(
      static_cast<double>(samples) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// `diagram`: through the block diagram (ClosedLoop::RunOnDiagram), the path
// every run took before the fused loop (adaptive/fused_loop.h).
void RunRegion(benchmark::State& state,
               const Region& region,
               SimulationMethod method,
               bool diagram = false) {
  ClosedLoop loop(region);
  long rhs = 0, steps = 0, samples = 0;
  for (auto _ : state) {
    auto r = diagram ? loop.RunOnDiagram(region.parameters, false, method)
                     : loop.Run(region.parameters, false, method);
    benchmark::DoNotOptimize(r.metrics);
    if (!r.ok()) state.SkipWithError("the run did not finish");
    rhs = r.summary.rhs_evaluations;
    steps = r.summary.steps;
    samples = r.summary.sample_hits;
  }
  state.counters["rhs"] = static_cast<double>(rhs);
  state.counters["steps"] = static_cast<double>(steps);
  PerSample(state, samples);
}

Region Antenna(const char* integrator) {
  auto region = DefaultAntennaRegion();
  region.simulation.integrator = integrator;
  return region;
}

void BM_ClosedLoopExactZoh(benchmark::State& state) {
  RunRegion(state, Antenna("bdf"), SimulationMethod::kExactZoh);
}
void BM_ClosedLoopExactZohDiagram(benchmark::State& state) {
  RunRegion(state, Antenna("bdf"), SimulationMethod::kExactZoh, true);
}
void BM_ClosedLoopCvodeBdf(benchmark::State& state) {
  RunRegion(state, Antenna("bdf"), SimulationMethod::kCvode);
}
void BM_ClosedLoopCvodeAdams(benchmark::State& state) {
  RunRegion(state, Antenna("adams"), SimulationMethod::kCvode);
}

// The antenna's loop written independently with fixed-size matrices: the
// 12-state plant and the reference model stepped by their exact ZOH, the SISO
// law of Gao et al. eqs. 1-4 in its backward-difference form, the error
// history kept for the metrics. The floor for adaptune's general loop; its PI
// must equal adaptune's (checked below).
void BM_IndependentAntennaLoop(benchmark::State& state) {
  const Region region = DefaultAntennaRegion();
  const double h = region.controller.sample_period;
  adaptune::plants::FlexibleStructure plant("plant", region.plant.modal);
  adaptune::plants::LinearModel pm, rm;
  plant.GetLinearModel(plant.default_parameters(), &pm);
  const double omega = region.reference.omega[0],
               zeta = region.reference.zeta[0];
  adaptune::adaptive::ReferenceModel reference("reference", omega, zeta,
                                               region.reference.y0[0],
                                               region.reference.ydot0[0]);
  reference.GetLinearModel(reference.default_parameters(), &rm);
  const auto pd = adaptune::plants::DiscretizeZeroOrderHold(pm, h);
  const auto rd = adaptune::plants::DiscretizeZeroOrderHold(rm, h);
  const Eigen::Matrix<double, 12, 12> Ad = pd.Ad;
  const Eigen::Matrix<double, 12, 1> Bd = pd.Bd;
  const Eigen::Matrix<double, 1, 12> C = pm.C.row(0);
  const Eigen::Matrix2d Ar = rd.Ad;
  const Eigen::Vector2d Br = rd.Bd;
  Eigen::Matrix<double, 12, 1> x0 = plant.default_continuous_state();
  const Eigen::Vector2d xm0 = reference.default_continuous_state();
  Eigen::Vector4d T, Tbar;
  for (int j = 0; j < 4; ++j) {
    T[j] = region.controller.T[static_cast<size_t>(j)];
    Tbar[j] = region.controller.Tbar[static_cast<size_t>(j)];
  }
  const auto& S = region.parameters;
  const double ci = 1.0 / (1.0 + h * S.Get("sigma1"));
  const double cp = 1.0 / (1.0 + h * S.Get("sigma2"));
  const double L = S.Get("L"), Lt = S.Get("Ltilde");
  const double um =
      adaptune::adaptive::ReferenceSettings::Of(region.reference.command, 0);
  const long intervals = std::lround(region.simulation.horizon / h);
  adaptune::adaptive::Metrics metrics;
  for (auto _ : state) {
    Eigen::Matrix<double, 12, 1> x = x0;
    Eigen::Vector2d xm = xm0;
    Eigen::Vector4d KI = Eigen::Vector4d::Zero(), KP = KI;
    std::vector<adaptune::adaptive::ErrorHistory> history(1);
    auto& hist = history[0];
    for (auto* v : {&hist.t, &hist.e, &hist.y_m, &hist.y_p})
      v->reserve(static_cast<size_t>(intervals) + 1);
    for (long k = 0;; ++k) {
      const double yp = C * x, ym = xm[0], e = ym - yp;
      const Eigen::Vector4d r(e, xm[0], xm[1], um);
      KI = (KI + h * L * e * r.cwiseProduct(T)) * ci;
      KP = (KP + h * Lt * e * r.cwiseProduct(Tbar)) * cp;
      const double u = (KI + KP).dot(r);
      if (k * h >= region.performance.measure_from - 1e-9) {
        hist.t.push_back(k * h);
        hist.e.push_back(e);
        hist.y_m.push_back(ym);
        hist.y_p.push_back(yp);
      }
      if (k == intervals) break;
      x = Ad * x + Bd * u;
      xm = Ar * xm + Br * um;
    }
    hist.y_final = um;
    metrics = adaptune::adaptive::ComputeMetrics(
        history, region.performance.settling, region.performance.weights);
    benchmark::DoNotOptimize(metrics);
  }
  const auto own = ClosedLoop(region).Run(region.parameters, false);
  if (!own.metrics ||
      std::abs(own.metrics->pi - metrics.pi) > 1e-9 * own.metrics->pi)
    state.SkipWithError("the independent loop's PI differs from adaptune's");
  PerSample(state, intervals + 1);
}

// A dense 20-state plant with 2 inputs and 2 outputs (stable: a random matrix
// shifted left of its spectral radius), written as a region file.
std::string DenseRegion(const std::string& controller) {
  const int n = 20;
  std::mt19937 rng(20261216);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  auto matrix = [&](int rows, int cols, double scale, double shift) {
    std::ostringstream out;
    out.precision(17);
    out << "[";
    for (int i = 0; i < rows; ++i) {
      out << (i ? ", [" : "[");
      for (int j = 0; j < cols; ++j)
        out << (j ? ", " : "") << scale * uniform(rng) + (i == j ? shift : 0.0);
      out << "]";
    }
    out << "]";
    return out.str();
  };
  std::ostringstream toml;
  toml << "name = \"dense-20\"\n[plant]\nkind = \"state-space\"\n"
       << "A = " << matrix(n, n, 1.0 / std::sqrt(n), -3.0) << "\n"
       << "B = " << matrix(n, 2, 1.0, 0.0) << "\n"
       << "C = " << matrix(2, n, 0.3, 0.0) << "\n"
       << controller << "[reference]\nomega = [1.0, 1.0]\nzeta = [1.0, 1.0]\n"
       << "command = [1.0, -1.0]\n[simulation]\nhorizon = 24.5\n";
  return toml.str();
}

void RunDense(benchmark::State& state,
              const std::string& controller,
              bool diagram = false) {
  const Region region = adaptune::adaptive::ParseRegion(
      DenseRegion("[controller]\nsample_period = 0.01\n" + controller),
      "dense-20");
  RunRegion(state, region, SimulationMethod::kExactZoh, diagram);
}

const char* kDenseMrac =
    "kind = \"mrac\"\nT = [1, 1, 1, 1, 1, 1, 1, 1]\n"
    "Tbar = [1, 1, 1, 1, 1, 1, 1, 1]\n[parameters]\nsigma1 = 0.1\n"
    "sigma2 = 0.1\nL = 1.0\nLtilde = 1.0\n";
const char* kDensePid =
    "kind = \"pid\"\nderivative_filter = 0.05\n[parameters]\n"
    "kp_1 = 0.5\nki_1 = 0.2\nkd_1 = 0.01\nkp_2 = 0.5\nki_2 = 0.2\n"
    "kd_2 = 0.01\n";

void BM_Dense20Mrac(benchmark::State& state) { RunDense(state, kDenseMrac); }
void BM_Dense20Pid(benchmark::State& state) { RunDense(state, kDensePid); }
void BM_Dense20MracDiagram(benchmark::State& state) {
  RunDense(state, kDenseMrac, true);
}
void BM_Dense20PidDiagram(benchmark::State& state) {
  RunDense(state, kDensePid, true);
}

// The 20 x 20 product of the two benchmarks below: random entries, column
// major, and the vector it multiplies.
struct Product20 {
  Product20() {
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = uniform(rng);
    for (Eigen::Index i = 0; i < x.size(); ++i) x[i] = uniform(rng);
  }
  // `count` products, each depending on the one before, by Eigen (dynamic
  // size) or by adaptune's own kernel (adaptive/dense_product.h: AVX2 where
  // the processor has it, the one the dense plants' fused loop runs).
  void ByEigen(long count) {
    for (long k = 0; k < count; ++k) {
      y.noalias() = A * x;
      benchmark::DoNotOptimize(y.data());
      benchmark::ClobberMemory();
      x[0] = y[0] * 1e-3;
    }
  }
  void ByKernel(long count) {
    for (long k = 0; k < count; ++k) {
      adaptune::adaptive::DenseProduct(A.data(), 20, 20, x.data(), y.data());
      benchmark::DoNotOptimize(y.data());
      benchmark::ClobberMemory();
      x[0] = y[0] * 1e-3;
    }
  }
  Eigen::MatrixXd A = Eigen::MatrixXd(20, 20);
  Eigen::VectorXd x = Eigen::VectorXd(20), y = Eigen::VectorXd(20);
};

// One dense 20 x 20 matrix-vector product (Eigen, dynamic size), the unit the
// dense plants' per-sample cost is compared with.
void BM_DenseMatVec20(benchmark::State& state) {
  Product20 product;
  for (auto _ : state) product.ByEigen(1);
  PerSample(state, 1);
}

// The same product by adaptune's own kernel.
void BM_DenseKernel20(benchmark::State& state) {
  Product20 product;
  for (auto _ : state) product.ByKernel(1);
  PerSample(state, 1);
}

// The dense plant's per-sample cost over the product's, both timed in each
// iteration: one run of the loop, then as many products as it has samples by
// Eigen, then by the kernel. The machine's speed drifts (a factor of 1.5
// between runs of the separate benchmarks above); within one iteration it
// barely does, so the ratio does not take that drift in. Counters: the
// medians over the iterations of the ratio to Eigen's product (x_eigen) and
// to the kernel's (x_kernel), and the loop's own per_sample.
void RunDenseRatio(benchmark::State& state, const std::string& controller) {
  using Clock = std::chrono::steady_clock;
  const Region region = adaptune::adaptive::ParseRegion(
      DenseRegion("[controller]\nsample_period = 0.01\n" + controller),
      "dense-20");
  ClosedLoop loop(region);
  Product20 product;
  std::vector<double> to_eigen, to_kernel, per_sample;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto r = loop.Run(region.parameters, false, SimulationMethod::kExactZoh);
    const auto t1 = Clock::now();
    benchmark::DoNotOptimize(r.metrics);
    if (!r.ok()) state.SkipWithError("the run did not finish");
    const long samples = r.summary.sample_hits;
    product.ByEigen(samples);
    const auto t2 = Clock::now();
    product.ByKernel(samples);
    const auto t3 = Clock::now();
    const double run = std::chrono::duration<double>(t1 - t0).count();
    to_eigen.push_back(run / std::chrono::duration<double>(t2 - t1).count());
    to_kernel.push_back(run / std::chrono::duration<double>(t3 - t2).count());
    per_sample.push_back(run / static_cast<double>(samples));
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n == 0 ? 0.0 : n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  state.counters["x_eigen"] = median(to_eigen);
  state.counters["x_kernel"] = median(to_kernel);
  state.counters["per_sample"] = median(per_sample);
}

void BM_Dense20MracRatio(benchmark::State& state) {
  RunDenseRatio(state, kDenseMrac);
}
void BM_Dense20PidRatio(benchmark::State& state) {
  RunDenseRatio(state, kDensePid);
}

BENCHMARK(BM_ClosedLoopExactZoh)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ClosedLoopExactZohDiagram)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_IndependentAntennaLoop)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Dense20Mrac)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Dense20MracDiagram)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Dense20Pid)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Dense20PidDiagram)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DenseMatVec20)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_DenseKernel20)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_Dense20MracRatio)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Dense20PidRatio)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ClosedLoopCvodeBdf)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ClosedLoopCvodeAdams)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
