#pragma once
// Iterative learning control in the repetition domain (Beigi, Li & Longman).
// A task of p steps with m inputs and q outputs is repeated from the same
// initial state; repetition k applies u^k (p x m, held over each step of length
// h) and measures y^k (p x q at t = h, 2h, ..., ph). Lifted, with e^k = y^k -
// y_D stacked step by step (eq. 3):
//   e^{k+1} = e^k + P (u^{k+1} - u^k)                (P: qp x mp, unknown)
// Learners (all counted in repetitions):
// - secant: the generalized secant method (eqs. 16-21): v^k = -pinv(P^k) e^k,
//   u^{k+1} = u^k + v^k, P^{k+1} = P^k + (e^{k+1} - e^k - P^k v^k) z^T /
//   (z^T v^k), z^k the part of v^k orthogonal to the previous n - 1 steps
//   (Gram-Schmidt). Barnes' test (eq. 37) rejects a step with |z^T v| / (|z|
//   |v|) <= rho and takes instead a small step along z (size small_step x (1 +
//   |u^k|)), which the paper found stable where Barnes' full-size step is not.
//   adaptune adds two rules (docs/ilc.md): the window's conditioning test,
//   which replaces a step that would leave the model known only to more than
//   condition_limit times round-off by a step along z, and the complete
//   model's step: once P^k satisfies mp secant pairs, a step failing a test is
//   applied (it is exact for a linear plant) without an update;
// - p-type: u^{k+1}(t) = u^k(t) - gain e^k(t + 1) (Arimoto);
// - inverse: v^k = -pinv(P^0) e^k with the fixed initial model;
// - direct-search: cyclic coordinate search with a parabolic line search
//   (section 3.2), bfgs-fd: BFGS with a forward-difference gradient,
//   powell: Powell's direction set, and rosenbrock: Rosenbrock's rotating
//   coordinates (section 3.3), all minimising the SSE directly, every
//   evaluation one repetition;
// - era: for time-invariant plants, the Markov parameters from one impulse
//   repetition per input, realised by ERA / Ho-Kalman into A, B, C, which
//   complete P; then the model-inverse law with that P.
// The plant is behind a `Repetition` function: built-in plants, a foreign
// simulator or a rig (external process) are alike to the learner.

#include <Eigen/Dense>
#include <functional>
#include <string>
#include <vector>

namespace adaptune::ilc {

/// One repetition: the input history (p x m) in, the output history (p x q)
/// out. Throws std::runtime_error when the experiment fails.
using Repetition = std::function<Eigen::MatrixXd(const Eigen::MatrixXd& u)>;

struct IlcOptions {
  std::string method = "secant";  // secant | p-type | inverse | direct-search |
                                  // bfgs-fd | powell | rosenbrock | era
  int max_repetitions = 20;       // repetitions after the initial one
  double tolerance = 1e-20;       // converged: SSE^k <= tolerance x SSE^0
  double rho = 1e-4;              // Barnes' threshold (0: no rejection test)
  double small_step = 1e-6;       // replacement step, relative to 1 + |u|
  /// The window's conditioning test (0: off): a step that would make the
  /// window of normalised steps worse conditioned than this (|R^-1|_F of its
  /// QR factor) is replaced by a step along z^k of the same size. The model
  /// along the newest directions is known only to about this many times the
  /// measurement's round-off, so the limit keeps the mp + 1 bound in double
  /// precision (docs/ilc.md).
  double condition_limit = 1e4;
  /// The secant learner's P^0 identified from the first repetition: the
  /// first step is taken with the P0 given, then P^1 is the lower
  /// block-triangular Toeplitz model that the step and its error change fit
  /// exactly (a time-invariant plant's lifted model, by deconvolution; m = 1).
  bool identify_p0 = false;
  double gain = 1.0;  // p-type learning gain
  /// Gram-Schmidt twice for z^k (default). One pass loses orthogonality as
  /// the steps shrink near convergence; without Barnes' test the learner can
  /// then stall (the paper's Fig. 2).
  bool reorthogonalise = true;
  double probe = 1e-3;  // era: impulse size per input, relative to 1 + |u0|
  /// How the secant learner solves v = -pinv(P^k) e^k: "rank-one" keeps P^-1
  /// by Sherman-Morrison updates (square invertible P; O((mp)^2) per
  /// repetition), "direct" factorises P^k every repetition (O((mp)^3)).
  std::string update = "rank-one";
  bool IsValid(std::string* why) const;
};

/// How the secant learner chose the step into a repetition.
enum class StepKind {
  kInitial,       // repetition 0: the initial input
  kLearned,       // the learner's step (every step of the other methods)
  kBarnes,        // replaced: Barnes' test failed; a small step along z^k
  kConditioning,  // replaced: the window would be ill conditioned; a step
                  // along z^k sized by the model
  kNoUpdate,  // a test failed but the model already satisfies mp independent
              // secant pairs: the step is applied and P is not updated
};
std::string ToString(StepKind kind);
/// The step was replaced by one along z^k (Barnes' or the conditioning test).
bool Replaced(StepKind kind);

struct IlcResult {
  std::vector<double> sse;      // repetition 0 (the initial input), 1, ...
  std::vector<StepKind> steps;  // per repetition: how its step was chosen
  int converged_at = -1;        // first repetition with SSE <= tol SSE^0
  Eigen::MatrixXd u;            // the last input applied (p x m)
  Eigen::MatrixXd P;            // the learned (or fixed) lifted model
  std::string message;          // why it stopped
  bool failed = false;          // a repetition failed (message says why)
  /// The last repetition's SSE is above the initial input's: the learning
  /// made the tracking worse (the message says by how much). `adaptune ilc`
  /// exits 1, as for a failed repetition.
  bool diverged = false;
};

/// The default initial model of the secant learner for q outputs and m
/// inputs over p steps: scale x I_p (x) E, E the q x m matrix with ones on its
/// diagonal, so that input j at step t moves output j at step t + 1 (the
/// scaled identity when m = q). A wide model (m > q) lets inputs beyond the
/// q-th start with no effect, so the first steps are the minimum-norm ones
/// along the first q inputs, which the secant updates then correct.
Eigen::MatrixXd IdentityModel(int steps, int outputs, int inputs, double scale);

/// Runs the learner from u^0 with the initial model P0 (qp x mp).
IlcResult RunIlc(const Repetition& repeat,
                 const Eigen::MatrixXd& y_desired,
                 const Eigen::MatrixXd& u0,
                 const Eigen::MatrixXd& P0,
                 const IlcOptions& options);

/// The lower block-triangular Toeplitz model (qp x p) of a time-invariant
/// single-input plant that maps the lifted step v (p) to the lifted change of
/// output de (qp) exactly: Markov parameters by forward substitution,
/// H(t) = (de(t) - sum_(i < t) H(i) v(t - i)) / v(0). Throws
/// std::invalid_argument when v(0) is zero (the step does not excite the first
/// Markov parameter).
Eigen::MatrixXd IdentifyToeplitz(const Eigen::VectorXd& v,
                                 const Eigen::VectorXd& de,
                                 int outputs);

/// Repetition 0 run by a self-tuning regulator, as Beigi et al.'s simulations
/// began (section 5.3; the regulator of their reference 7 is not given, so
/// adaptune's is the textbook one): a single-input, single-output plant taken
/// as the second-order ARX model
///   y(t + 1) = a1 y(t) + a2 y(t - 1) + b1 u(t) + b2 u(t - 1),
/// its parameters estimated on line by recursive least squares (forgetting
/// factor 1, initial estimate a = b2 = 0, b1 = `b1_guess`, covariance
/// `covariance` x I), and u(t) chosen each step so that the estimated model's
/// next output is the desired one (one-step-ahead control). The repetition is
/// causal: u(t) uses the outputs up to t h alone (measured by running the
/// plant on the inputs chosen so far). Returns the input applied and the final
/// model's lifted lower-triangular Toeplitz P (its Markov parameters), the
/// initial model of the learners that follow.
struct SelfTuningStart {
  Eigen::MatrixXd u;      // p x 1, the input the regulator applied
  Eigen::MatrixXd P;      // p x p, the identified model lifted
  Eigen::Vector4d theta;  // a1, a2, b1, b2 after the repetition
};
SelfTuningStart SelfTuningRepetition(const Repetition& repeat,
                                     const Eigen::MatrixXd& y_desired,
                                     double b1_guess,
                                     double covariance = 1e6);

/// Stacks a p x c history step by step into a pc vector, and back.
Eigen::VectorXd Lift(const Eigen::MatrixXd& history);
Eigen::MatrixXd Unlift(const Eigen::VectorXd& lifted, int columns);

/// A built-in plant of Beigi et al. (linear-msd, nonlinear-msd, pendulum) as
/// a Repetition: from rest, the input held over steps of h = horizon / p,
/// alpha sampled at h, 2h, ..., ph (plants/mechanical.h; CVODE for the
/// nonlinear ones, the exact discretisation for the linear one).
Repetition PlantRepetition(const std::string& plant, int steps, double horizon);

/// The built-in desired trajectory: alpha_D(t) = 1 - cos(pi t / horizon), a
/// smooth swing from 0 to 2 rad with zero rate at both ends, at t = h .. ph.
Eigen::MatrixXd DefaultTrajectory(int steps, double horizon);

/// The exact lifted model of the linear mass-spring-dashpot (m = c = k = 1)
/// held over steps of h: lower triangular, entry (i, j) the response at step
/// i + 1 to a unit input over step j. The other plants' crude initial model.
Eigen::MatrixXd LinearMsdModel(int steps, double horizon);

/// A desired trajectory from CSV (INTERFACE.md): a header row, then one row
/// per step t = h, 2h, ..., p h: the time, then the q desired outputs. p, h and
/// q come from the file; a malformed file throws std::invalid_argument naming
/// file:line.
struct Trajectory {
  double h = 0.0;
  Eigen::MatrixXd y;  // p x q
};
Trajectory LoadTrajectoryCsv(const std::string& path);
Trajectory ParseTrajectoryCsv(const std::string& text,
                              const std::string& source);

}  // namespace adaptune::ilc
