#include "plants/cvode_integrator.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace adaptune::plants {

std::string ToString(CvodeMethod method) {
  return method == CvodeMethod::kBdf ? "bdf" : "adams";
}

bool FromString(const std::string& text, CvodeMethod* method) {
  if (text == "bdf") {
    *method = CvodeMethod::kBdf;
  } else if (text == "adams") {
    *method = CvodeMethod::kAdams;
  } else {
    return false;
  }
  return true;
}

struct CvodeIntegrator::Impl {
  int n = 0;
  Rhs rhs;
  CvodeOptions options;
  SUNContext sunctx = nullptr;
  N_Vector y = nullptr;
  void* mem = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver LS = nullptr;
  SUNNonlinearSolver NLS = nullptr;
  double t = 0.0;
  bool started = false;
  long steps_before = 0, rhs_before = 0,
       etf_before = 0;  // counters of earlier resets
  std::string last_error;
  std::string handler_message;

  ~Impl() {
    if (mem != nullptr) CVodeFree(&mem);
    if (LS != nullptr) SUNLinSolFree(LS);
    if (NLS != nullptr) SUNNonlinSolFree(NLS);
    if (A != nullptr) SUNMatDestroy(A);
    if (y != nullptr) N_VDestroy(y);
    if (sunctx != nullptr) SUNContext_Free(&sunctx);
  }

  static int RhsCallback(sunrealtype t,
                         N_Vector y,
                         N_Vector ydot,
                         void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    try {
      return self->rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
    } catch (...) {
      return -1;  // never let an exception cross into CVODE
    }
  }

  static void ErrorHandler(int /*code*/,
                           const char* /*module*/,
                           const char* function,
                           char* msg,
                           void* user_data) {
    auto* self = static_cast<Impl*>(user_data);
    self->handler_message = std::string(function) + ": " + msg;
  }

  long Counter(int (*get)(void*, long*)) const {
    long value = 0;
    if (mem != nullptr) get(mem, &value);
    return value;
  }
  long CurrentRhs() const {
    long f = 0, lin = 0;
    if (mem != nullptr) {
      CVodeGetNumRhsEvals(mem, &f);
      if (LS != nullptr) CVodeGetNumLinRhsEvals(mem, &lin);
    }
    return f + lin;
  }
};

namespace {
void Check(int flag, const char* what) {
  if (flag < 0)
    throw std::runtime_error(std::string("CVODE set-up failed in ") + what);
}
}  // namespace

CvodeIntegrator::CvodeIntegrator(int num_states,
                                 Rhs rhs,
                                 const CvodeOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (num_states <= 0)
    throw std::invalid_argument("CVODE needs at least one continuous state");
  Impl& s = *impl_;
  s.n = num_states;
  s.rhs = std::move(rhs);
  s.options = options;
  Check(SUNContext_Create(nullptr, &s.sunctx), "SUNContext_Create");
  s.y = N_VNew_Serial(num_states, s.sunctx);
  if (s.y == nullptr) throw std::runtime_error("CVODE: N_VNew_Serial failed");
  N_VConst(0.0, s.y);
  s.mem = CVodeCreate(options.method == CvodeMethod::kBdf ? CV_BDF : CV_ADAMS,
                      s.sunctx);
  if (s.mem == nullptr) throw std::runtime_error("CVODE: CVodeCreate failed");
  Check(CVodeSetErrHandlerFn(s.mem, &Impl::ErrorHandler, &s),
        "CVodeSetErrHandlerFn");
  Check(CVodeInit(s.mem, &Impl::RhsCallback, 0.0, s.y), "CVodeInit");
  Check(CVodeSetUserData(s.mem, &s), "CVodeSetUserData");
  Check(CVodeSStolerances(s.mem, options.rtol, options.atol),
        "CVodeSStolerances");
  Check(CVodeSetMaxNumSteps(s.mem, options.max_num_steps),
        "CVodeSetMaxNumSteps");
  if (options.max_step > 0)
    Check(CVodeSetMaxStep(s.mem, options.max_step), "CVodeSetMaxStep");
  if (options.method == CvodeMethod::kBdf) {
    s.A = SUNDenseMatrix(num_states, num_states, s.sunctx);
    s.LS = SUNLinSol_Dense(s.y, s.A, s.sunctx);
    if (s.A == nullptr || s.LS == nullptr)
      throw std::runtime_error("CVODE: dense solver failed");
    Check(CVodeSetLinearSolver(s.mem, s.LS, s.A), "CVodeSetLinearSolver");
  } else {
    // Adams for non-stiff models: a fixed-point iteration needs no Jacobian.
    s.NLS = SUNNonlinSol_FixedPoint(s.y, 0, s.sunctx);
    if (s.NLS == nullptr)
      throw std::runtime_error("CVODE: fixed-point solver failed");
    Check(CVodeSetNonlinearSolver(s.mem, s.NLS), "CVodeSetNonlinearSolver");
  }
}

CvodeIntegrator::~CvodeIntegrator() = default;
CvodeIntegrator::CvodeIntegrator(CvodeIntegrator&&) noexcept = default;
CvodeIntegrator& CvodeIntegrator::operator=(CvodeIntegrator&&) noexcept =
    default;

void CvodeIntegrator::Reset(double t0, const double* x0) {
  Impl& s = *impl_;
  if (s.started) {
    s.steps_before += s.Counter(&CVodeGetNumSteps);
    s.rhs_before += s.CurrentRhs();
    s.etf_before += s.Counter(&CVodeGetNumErrTestFails);
  }
  std::memcpy(N_VGetArrayPointer(s.y), x0, sizeof(double) * s.n);
  Check(CVodeReInit(s.mem, t0, s.y), "CVodeReInit");
  s.t = t0;
  s.started = true;
}

bool CvodeIntegrator::AdvanceTo(double t_stop, double* x) {
  Impl& s = *impl_;
  if (t_stop <= s.t) {
    std::memcpy(x, N_VGetArrayPointer(s.y), sizeof(double) * s.n);
    return true;
  }
  CVodeSetStopTime(s.mem, t_stop);
  sunrealtype t_reached = s.t;
  s.handler_message.clear();
  const int flag = CVode(s.mem, t_stop, s.y, &t_reached, CV_NORMAL);
  s.t = t_reached;
  std::memcpy(x, N_VGetArrayPointer(s.y), sizeof(double) * s.n);
  if (flag < 0) {
    char* name = CVodeGetReturnFlagName(flag);
    s.last_error =
        std::string(name != nullptr ? name : "CV_UNKNOWN") +
        " at t = " + std::to_string(t_reached) +
        (s.handler_message.empty() ? "" : " (" + s.handler_message + ")");
    std::free(name);
    return false;
  }
  return true;
}

long CvodeIntegrator::steps() const {
  return impl_->steps_before + impl_->Counter(&CVodeGetNumSteps);
}
long CvodeIntegrator::rhs_evaluations() const {
  return impl_->rhs_before + impl_->CurrentRhs();
}
long CvodeIntegrator::error_test_failures() const {
  return impl_->etf_before + impl_->Counter(&CVodeGetNumErrTestFails);
}
const std::string& CvodeIntegrator::last_error() const {
  return impl_->last_error;
}

}  // namespace adaptune::plants
