#pragma once
// A move-only owner of one CVODE integrator (SUNContext, N_Vector, CVODE
// memory, dense linear solver). This header keeps SUNDIALS out of sight: only
// cvode_integrator.cc includes CVODE headers.

#include <functional>
#include <memory>
#include <string>

namespace adaptune::plants {

enum class CvodeMethod { kBdf, kAdams };
std::string ToString(CvodeMethod method);
bool FromString(const std::string& text, CvodeMethod* method);

struct CvodeOptions {
  CvodeMethod method = CvodeMethod::kBdf;
  double rtol = 1e-8;
  double atol = 1e-10;
  double max_step = 0.0;       // 0: no limit
  long max_num_steps = 20000;  // per call to AdvanceTo
};

class CvodeIntegrator {
 public:
  /// Right-hand side: returns 0 on success, > 0 for a recoverable failure
  /// (CVODE retries with a smaller step), < 0 for a fatal one. It must not
  /// throw.
  using Rhs = std::function<int(double t, const double* x, double* xdot)>;

  CvodeIntegrator(int num_states, Rhs rhs, const CvodeOptions& options);
  ~CvodeIntegrator();
  CvodeIntegrator(CvodeIntegrator&&) noexcept;
  CvodeIntegrator& operator=(CvodeIntegrator&&) noexcept;

  /// Restarts the integration at (t0, x0): call after every discontinuity of
  /// the inputs.
  void Reset(double t0, const double* x0);
  /// Integrates to t_stop exactly, leaving the state in x. Returns false on a
  /// CVODE failure, with the failure's name and text in last_error().
  bool AdvanceTo(double t_stop, double* x);

  long steps() const;            // over all resets
  long rhs_evaluations() const;  // over all resets, including those for
                                 // difference-quotient Jacobians
  long error_test_failures() const;
  const std::string& last_error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace adaptune::plants
