// The secant learning-control method (Beigi, Li & Longman) teaching a task to
// a plant the program runs itself: one repetition is a call from the whole
// input history (p x m) to the whole output history (p x q). Here two inputs
// drive one output, x(k+1) = 0.5 x(k) + u1(k) + 0.3 u2(k), y = x, and the
// learner starts from the scaled identity model knowing nothing else.
//   ilc_callable
// Prints the SSE of each repetition; exit 0 when the error reached zero.

#include <adaptune/adaptune.h>

#include <cstdio>
#include <exception>

int main() {
  try {
    using namespace adaptune;
    const int p = 6, m = 2, q = 1;
    const ilc::Repetition plant = [](const Eigen::MatrixXd& u) {
      Eigen::MatrixXd y(u.rows(), 1);
      double x = 0.0;
      for (Eigen::Index k = 0; k < u.rows(); ++k) {
        x = 0.5 * x + u(k, 0) + 0.3 * u(k, 1);
        y(k, 0) = x;  // y(k + 1)
      }
      return y;
    };
    const Eigen::MatrixXd y_desired = Eigen::VectorXd::LinSpaced(p, 0.2, 1.0);
    ilc::IlcOptions options;  // secant, Barnes' test, 20 repetitions
    const ilc::IlcResult r =
        ilc::RunIlc(plant, y_desired, Eigen::MatrixXd::Zero(p, m),
                    ilc::IdentityModel(p, q, m, 0.05), options);
    for (size_t k = 0; k < r.sse.size(); ++k)
      std::printf("repetition %2zu  SSE %.3e  %s\n", k, r.sse[k],
                  ilc::ToString(r.steps[k]).c_str());
    std::printf("%s\n", r.message.c_str());
    return r.converged_at >= 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ilc_callable: %s\n", e.what());
    return 2;
  }
}
