#pragma once
// A region's closed loop compiled into one pass per sample: the same loop as
// the block diagram ClosedLoop builds (adaptive/closed_loop.h), for the runs
// that need nothing but the metrics (a learning session's experiments), on the
// exact zero-order-hold path, without the diagram's per-block bookkeeping.
//
// Per sample k: the sensed output y_p = C x (+ D times the inputs of its
// delayed direct term, or a modal plant's own formula), the reference output
// y_m, the command u_m, the error history, the controller (the MRAC's or PID's
// own Step, shared with its block), the input delay registers, then one exact
// ZOH step of the plant (plants/exact_plan.h) and the divergence check of
// every state, continuous and discrete, as the simulator makes it. The
// reference model and its command do not depend on S: their whole run is
// stepped once, when the loop is built, and each run reads it. The numbers are
// the diagram's to the last bit, the same operations in the same order, except
// for a plant of one group of more than four states: its state and output come
// from one product a sample, [x; y] <- [Bd Ad; C Bd C Ad] [u; x], equal to the
// diagram's to rounding (tests/plants_region_test.cc).
//
// It applies to every closed loop, with the region's or a scenario's signals
// (the command, the force added to the first input, the noise added to the
// first sensed output, each sampled at the controller's hits as the diagram's
// blocks sample them); a trace, the open loop and CVODE take the diagram.

#include <memory>
#include <vector>

#include "adaptive/metrics.h"
#include "adaptive/region.h"
#include "plants/diagram.h"
#include "plants/exact_plan.h"
#include "plants/simulator.h"

namespace adaptune::plants {
class FlexibleStructure;
}

namespace adaptune::adaptive {

class DirectMrac;
class Pid;
struct LoopSignals;

/// Which input feeds each channel of a linear block, and how many samples
/// late: channel e carries u[columns[e]] from `delays[e]` samples before.
struct InputChannels {
  std::vector<int> columns, delays;
};

class FusedLoop {
 public:
  /// From the closed loop's diagram (its blocks "plant", "reference" and
  /// "controller"), the plant's input channels, and, when the plant has a
  /// direct term, D over `direct` channels (each a sample late or more).
  FusedLoop(const Region& region,
            const plants::Diagram& diagram,
            const InputChannels& plant_inputs,
            const Eigen::MatrixXd& D,
            const InputChannels& direct,
            const plants::SimulatorOptions& options,
            std::shared_ptr<const LoopSignals> signals);

  /// One run with the parameters S from t = 0: the summary, and each output's
  /// error history from the region's measure_from on (each vector resized to
  /// the samples recorded and written in place: a run that stops early leaves
  /// the entries after its end as they were).
  plants::SimulatorSummary Run(const ControllerParameters& S,
                               std::vector<ErrorHistory>* history) const;

 private:
  /// Sample k's time on the simulator's grid: k h, the horizon at the last.
  double TimeAt(long k) const {
    return k < intervals_ ? static_cast<double>(k) * h_ : t_final_;
  }
  double Delayed(const double* registers,
                 const double* u,
                 long k,
                 int column,
                 int delay) const;

  const plants::Block* controller_;
  const DirectMrac* mrac_ = nullptr;
  const Pid* pid_ = nullptr;
  std::vector<double> params0_;  // the controller's default parameters
  int n_ = 0, q_ = 0, m_ = 0;    // plant states, outputs, inputs
  Eigen::MatrixXd C_;            // q x n
  const plants::FlexibleStructure* modal_ = nullptr;  // its own sensed output
  std::vector<double> plant_params_;                  // a modal plant's
  std::vector<double> x0_;                            // the plant's states
  InputChannels plant_inputs_, direct_;
  Eigen::MatrixXd D_;            // q x direct channels
  std::vector<int> registered_;  // inputs that some delay holds
  int ring_ = 1;                 // samples of u kept: the longest delay + 1
  int discrete_size_ = 0;        // the controller's discrete state
  plants::ExactPlan plan_;       // a plant in groups
  bool dense_ = false;  // one group of more than four states: the product below
  int dense_rows_ = 0;  // rows of zeros first, to DenseProductRows(n + q)
  std::vector<double> dense_full_,
      dense_last_;  // column-major, dense_rows_ x (n + channels)
  std::shared_ptr<const LoopSignals> signals_;  // null: none
  // The reference model's run, the same under every S: per sample, its state
  // x_m (reference_states_, 2 q) and the command u_m (q); per interval, the
  // sum of the new state's magnitudes (its part of the divergence check).
  int reference_states_ = 0;
  std::vector<double> reference_run_, reference_magnitude_;
  double h_ = 0.0, t_final_ = 0.0, last_h_ = 0.0, measure_from_ = 0.0;
  double limit_ = 0.0;
  long intervals_ = 0;
};

}  // namespace adaptune::adaptive
