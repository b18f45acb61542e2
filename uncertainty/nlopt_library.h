#pragma once
// NLopt's C library, loaded when an optimiser is first made (dlopen), so a
// program that never bounds an uncertainty does not load it at every start
// (issue 19, item 7: the program is started once per experiment by some
// users). Only what adaptune calls.

#include <nlopt.h>

#include <vector>

namespace adaptune::uncertainty {

// One NLopt optimiser (nlopt_opt), destroyed with the object. Throws
// std::runtime_error naming the Debian package when libnlopt.so.0 cannot be
// loaded, or when NLopt refuses a setting. The objective and constraints must
// not throw (NLopt is C code): each catches what it calls.
class NloptOptimizer {
 public:
  NloptOptimizer(nlopt_algorithm algorithm, unsigned dimension);
  ~NloptOptimizer();
  NloptOptimizer(const NloptOptimizer&) = delete;
  NloptOptimizer& operator=(const NloptOptimizer&) = delete;

  void SetMinObjective(nlopt_func f, void* data);
  void AddInequalityConstraint(nlopt_func f, void* data, double tolerance);
  void SetBounds(const std::vector<double>& lower,
                 const std::vector<double>& upper);
  void SetInitialStep(double step);
  void SetMaxEvaluations(int n);
  void SetRelativeXTolerance(double tolerance);
  // Minimises from x, leaving in x and value the best point NLopt reached
  // (also when it stops on round-off); returns NLopt's result code.
  nlopt_result Optimize(std::vector<double>& x, double& value);

 private:
  nlopt_opt opt_;
};

}  // namespace adaptune::uncertainty
