#include "uncertainty/nlopt_library.h"

#include <dlfcn.h>

#include <stdexcept>
#include <string>
#include <type_traits>

namespace adaptune::uncertainty {
namespace {

struct Nlopt {
  decltype(&::nlopt_create) create;
  decltype(&::nlopt_destroy) destroy;
  decltype(&::nlopt_set_min_objective) set_min_objective;
  decltype(&::nlopt_add_inequality_constraint) add_inequality_constraint;
  decltype(&::nlopt_set_lower_bounds) set_lower_bounds;
  decltype(&::nlopt_set_upper_bounds) set_upper_bounds;
  decltype(&::nlopt_set_initial_step1) set_initial_step1;
  decltype(&::nlopt_set_maxeval) set_maxeval;
  decltype(&::nlopt_set_xtol_rel) set_xtol_rel;
  decltype(&::nlopt_optimize) optimize;
};

const Nlopt& Library() {
  static const Nlopt lib = [] {
    void* handle = dlopen("libnlopt.so.0", RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* why = dlerror();
      throw std::runtime_error(
          std::string("NLopt's library cannot be loaded (Debian package "
                      "libnlopt0): ") +
          (why != nullptr ? why : "libnlopt.so.0 not found"));
    }
    Nlopt lib{};
    auto Load = [handle](auto* slot, const char* name) {
      void* symbol = dlsym(handle, name);
      if (symbol == nullptr)
        throw std::runtime_error(std::string("libnlopt.so.0 lacks ") + name);
      *slot = reinterpret_cast<std::remove_pointer_t<decltype(slot)>>(symbol);
    };
    Load(&lib.create, "nlopt_create");
    Load(&lib.destroy, "nlopt_destroy");
    Load(&lib.set_min_objective, "nlopt_set_min_objective");
    Load(&lib.add_inequality_constraint, "nlopt_add_inequality_constraint");
    Load(&lib.set_lower_bounds, "nlopt_set_lower_bounds");
    Load(&lib.set_upper_bounds, "nlopt_set_upper_bounds");
    Load(&lib.set_initial_step1, "nlopt_set_initial_step1");
    Load(&lib.set_maxeval, "nlopt_set_maxeval");
    Load(&lib.set_xtol_rel, "nlopt_set_xtol_rel");
    Load(&lib.optimize, "nlopt_optimize");
    return lib;
  }();
  return lib;
}

void Check(nlopt_result result, const char* what) {
  if (result < 0)
    throw std::runtime_error(std::string("NLopt refused ") + what +
                             " (result " + std::to_string(result) + ")");
}

}  // namespace

NloptOptimizer::NloptOptimizer(nlopt_algorithm algorithm, unsigned dimension)
    : opt_(Library().create(algorithm, dimension)) {
  if (opt_ == nullptr)
    throw std::runtime_error("NLopt could not make an optimiser");
}

NloptOptimizer::~NloptOptimizer() { Library().destroy(opt_); }

void NloptOptimizer::SetMinObjective(nlopt_func f, void* data) {
  Check(Library().set_min_objective(opt_, f, data), "the objective");
}

void NloptOptimizer::AddInequalityConstraint(nlopt_func f,
                                             void* data,
                                             double tolerance) {
  Check(Library().add_inequality_constraint(opt_, f, data, tolerance),
        "a constraint");
}

void NloptOptimizer::SetBounds(const std::vector<double>& lower,
                               const std::vector<double>& upper) {
  Check(Library().set_lower_bounds(opt_, lower.data()), "the lower bounds");
  Check(Library().set_upper_bounds(opt_, upper.data()), "the upper bounds");
}

void NloptOptimizer::SetInitialStep(double step) {
  Check(Library().set_initial_step1(opt_, step), "the initial step");
}

void NloptOptimizer::SetMaxEvaluations(int n) {
  Check(Library().set_maxeval(opt_, n), "the evaluation limit");
}

void NloptOptimizer::SetRelativeXTolerance(double tolerance) {
  Check(Library().set_xtol_rel(opt_, tolerance), "the tolerance");
}

nlopt_result NloptOptimizer::Optimize(std::vector<double>& x, double& value) {
  return Library().optimize(opt_, x.data(), &value);
}

}  // namespace adaptune::uncertainty
