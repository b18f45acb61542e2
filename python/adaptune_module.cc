// adaptune._core: the compiled half of the Python module (docs/python.md). The
// learners, simulations and knowledge base are adaptune's own C++; this file
// only converts between Python and them. The GIL is released while C++ works
// and taken only to call back into Python (an evaluator callable, an ILC
// process, a check for Ctrl-C between experiments). The Pythonic layer
// (argument forms, numpy arrays, docstrings) is python/adaptune/__init__.py.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "adaptive/closed_loop.h"
#include "adaptive/region.h"
#include "adaptive/scenario.h"
#include "config/archive.h"
#include "database/knowledge_base.h"
#include "engine/clips.h"
#include "engine/evaluator_region.h"
#include "engine/hooke_jeeves.h"
#include "engine/interrupt.h"
#include "engine/learn_session.h"
#include "engine/live_supervision.h"
#include "engine/mnmv_session.h"
#include "engine/process_evaluator.h"
#include "ilc/ilc.h"
#include "uncertainty/frequency_data.h"

namespace py = pybind11;

namespace adaptune::python {
namespace {

// ---------------------------------------------------------------- errors

// Bad input of the user's, as the command line's exit 2.
class BadInput : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "ValueError: the message" of the Python exception being handled.
std::string ExceptionText(const py::error_already_set& e) {
  std::string type = "exception";
  try {
    type = py::str(e.type().attr("__name__"));
  } catch (const py::error_already_set&) {
  }
  std::string text;
  try {
    text = py::str(e.value());
  } catch (const py::error_already_set&) {
  }
  return text.empty() ? type : type + ": " + text;
}

// True for KeyboardInterrupt, SystemExit and the like: not a failed
// experiment but a request to stop.
bool IsStopRequest(const py::error_already_set& e) {
  return !e.matches(PyExc_Exception);
}

std::string TypeName(py::handle value) {
  return py::str(value.get_type().attr("__name__")).cast<std::string>();
}

// `value` as a T; a ValueError naming `what` when it is not one.
template <class T>
T Cast(py::handle value, const std::string& what) {
  try {
    return value.cast<T>();
  } catch (const py::cast_error&) {
    throw BadInput(what + " is a " + TypeName(value) + ", not " +
                   (std::is_same_v<T, std::string> ? "a string"
                    : std::is_same_v<T, bool>      ? "a bool"
                    : std::is_same_v<T, int>       ? "an integer"
                                                   : "a number"));
  }
}

// ---------------------------------------------------------------- regions

// A region as the Python layer hands it over: a file, or TOML text (written
// by the user or from a dict) named by `source` in errors; the Python layer
// has read its keys and says whether it has an [evaluator] table.
struct RegionInput {
  bool is_path = false;
  std::string value;   // the path or the text
  std::string source;  // how errors name it
  bool evaluator = false;
};

adaptive::Region PlantRegion(const RegionInput& in) {
  if (in.value.empty() && !in.is_path) return adaptive::DefaultAntennaRegion();
  return in.is_path ? adaptive::LoadRegionFile(in.value)
                    : adaptive::ParseRegion(in.value, in.source);
}

engine::EvaluatorRegion EvaluatorRegionOf(const RegionInput& in) {
  return in.is_path ? engine::LoadEvaluatorRegion(in.value)
                    : engine::ParseEvaluatorRegion(in.value, in.source);
}

// Where a region's evaluator command runs: the file's folder, else here.
std::string DirectoryOf(const RegionInput& in) {
  const auto here = std::filesystem::current_path();
  if (!in.is_path) return here.string();
  return std::filesystem::absolute(in.value)
      .parent_path()
      .lexically_normal()
      .string();
}

py::dict ParamsDict(const adaptive::ControllerParameters& S) {
  py::dict d;
  for (const auto& name : S.names()) d[py::str(name)] = S.Get(name);
  return d;
}

py::object Optional(const std::optional<double>& v) {
  return v ? py::object(py::float_(*v)) : py::object(py::none());
}

// A value of `params` for a tuned parameter: a finite number within its
// declared bounds (no experiment outside them is ever run).
double CheckedValue(const std::string& name,
                    py::handle value,
                    const config::ParameterLimits& limits) {
  double v = 0.0;
  try {
    v = value.cast<double>();
  } catch (const py::cast_error&) {
    throw BadInput("params: '" + name + "' is not a number");
  }
  if (!std::isfinite(v))
    throw BadInput("params: '" + name + "' is not a finite number");
  if (const std::string why = config::OutOfBounds(name, v, limits);
      !why.empty())
    throw BadInput("params: " + why);
  return v;
}

// ---------------------------------------------------------------- simulate

py::dict Simulate(const RegionInput& in,
                  const py::dict& params,
                  const std::string& method,
                  double horizon,
                  bool open_loop,
                  bool histories) {
  if (in.evaluator)
    throw BadInput(in.source +
                   ": an [evaluator] region is measured by its process, not "
                   "simulated (adaptune.learn runs it)");
  adaptive::Region region = PlantRegion(in);
  for (auto [k, v] : params) {
    const std::string name = py::str(k);
    if (!region.parameters.Has(name)) {
      std::string names;
      for (const auto& n : region.parameters.names()) {
        if (!names.empty()) names += ", ";
        names += n;
      }
      throw BadInput("params: unknown parameter '" + name +
                     "' (the region's parameters: " + names + ")");
    }
    region.parameters.Set(
        name, CheckedValue(name, v, region.parameters.Limits(name)));
  }
  if (!method.empty()) region.simulation.method = method;
  if (horizon > 0.0) region.simulation.horizon = horizon;
  adaptive::ValidateRegion(region);
  adaptive::RunResult r;
  {
    py::gil_scoped_release release;
    adaptive::ClosedLoop loop(region, open_loop);
    r = loop.Run(region.parameters, histories);
  }
  const auto& m = r.metrics;
  auto field = [&m](double adaptive::Metrics::*f) {
    return m ? py::object(py::float_((*m).*f)) : py::object(py::none());
  };
  py::dict d;
  d["region"] = region.name;
  d["open_loop"] = open_loop;
  d["params"] = ParamsDict(r.params);
  d["rms"] = field(&adaptive::Metrics::rms);
  d["me"] = field(&adaptive::Metrics::me);
  d["st"] = field(&adaptive::Metrics::st);
  d["pi"] = field(&adaptive::Metrics::pi);
  d["settled"] = m ? m->settled : false;
  d["band"] = field(&adaptive::Metrics::band);
  d["horizon"] = region.simulation.horizon;
  d["status"] = plants::ToString(r.summary.termination);
  d["message"] = r.summary.message;
  d["method"] = plants::ToString(r.summary.method);
  if (histories) {
    const py::ssize_t n = static_cast<py::ssize_t>(r.trace.size());
    const py::ssize_t q = n ? r.trace.front().y_p_all.size() : 1;
    const py::ssize_t mu = n ? r.trace.front().u_p_all.size() : 1;
    const py::ssize_t nk = n ? r.trace.front().K.size() : 0;
    py::array_t<double> t(n), y({n, q}), ym({n, q}), u({n, mu}), K({n, nk});
    auto tt = t.mutable_unchecked<1>();
    auto yy = y.mutable_unchecked<2>(), mm = ym.mutable_unchecked<2>();
    auto uu = u.mutable_unchecked<2>(), kk = K.mutable_unchecked<2>();
    for (py::ssize_t i = 0; i < n; ++i) {
      const auto& s = r.trace[static_cast<size_t>(i)];
      tt(i) = s.t;
      for (py::ssize_t j = 0; j < q; ++j) {
        yy(i, j) = s.y_p_all[j];
        mm(i, j) = s.y_m_all[j];
      }
      for (py::ssize_t j = 0; j < mu; ++j) uu(i, j) = s.u_p_all[j];
      for (py::ssize_t j = 0; j < nk && j < s.K.size(); ++j) kk(i, j) = s.K[j];
    }
    d["t"] = t;
    d["y"] = y;
    d["y_m"] = ym;
    d["u"] = u;
    d["gains"] = K;
  }
  return d;
}

// ---------------------------------------------------------------- learn

// The evaluator callable as adaptune's experimenter: f(params) -> {"rms",
// "me", "st"}. Whatever goes wrong inside is a failed experiment with the
// reason; KeyboardInterrupt (and any other request to stop) ends the session
// interrupted.
class PythonEvaluator {
 public:
  PythonEvaluator(py::function f,
                  const std::vector<std::string>& names,
                  adaptive::PerformanceWeights weights)
      : f_(std::move(f)), weights_(weights) {
    for (const auto& n : names) keys_.emplace_back(n);
  }

  engine::ExperimentOutcome Evaluate(const std::vector<double>& values) {
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      py::dict params;
      for (size_t i = 0; i < keys_.size() && i < values.size(); ++i)
        params[keys_[i]] = py::float_(values[i]);
      return OutcomeOfReply(f_(params));
    } catch (py::error_already_set& e) {
      if (IsStopRequest(e)) throw engine::Interrupted(SIGINT);
      return Failed("exception", ExceptionText(e));
    }
  }

 private:
  static engine::ExperimentOutcome Failed(const std::string& status,
                                          const std::string& message) {
    engine::ExperimentOutcome o;
    o.status = status;
    o.message = message;
    return o;
  }

  engine::ExperimentOutcome OutcomeOfReply(const py::object& reply) const {
    if (!PyDict_Check(reply.ptr()))
      return Failed("bad_reply", "the evaluator returned a " + TypeName(reply) +
                                     ", not a dict with rms, me and st");
    if (PyObject* error = PyDict_GetItemString(reply.ptr(), "error"))
      return Failed("error", py::str(error).cast<std::string>());
    double values[3];
    const char* keys[] = {"rms", "me", "st"};
    for (int i = 0; i < 3; ++i) {
      PyObject* v = PyDict_GetItemString(reply.ptr(), keys[i]);
      if (v == nullptr)
        return Failed("bad_reply",
                      std::string("the answer lacks \"") + keys[i] + "\"");
      values[i] = PyFloat_AsDouble(v);
      if (values[i] == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        return Failed("bad_reply",
                      std::string("\"") + keys[i] + "\" is not a number");
      }
    }
    return engine::MetricsOutcome(values[0], values[1], values[2], weights_);
  }

  py::function f_;
  std::vector<py::str> keys_;
  adaptive::PerformanceWeights weights_;
};

// A look for Ctrl-C (a signal Python has received but not yet acted on), from
// C++ working with the GIL released: true when work is to stop.
bool StopRequested() {
  py::gil_scoped_acquire gil;
  if (PyErr_CheckSignals() == 0) return false;
  PyErr_Clear();
  return true;
}

// The built-in plant's experiments, with a look for Ctrl-C before each.
engine::Experimenter Interruptible(engine::Experimenter inner) {
  return [inner = std::move(inner)](const engine::Experiment& e) {
    if (StopRequested()) throw engine::Interrupted(SIGINT);
    return inner(e);
  };
}

void ApplySearch(const py::dict& search, engine::HookeJeevesOptions* o) {
  for (auto [k, v] : search) {
    const std::string key = py::str(k);
    const std::string what = "learn: " + key;
    if (key == "strategy") {
      o->strategy = Cast<std::string>(v, what);
    } else if (key == "max_evals") {
      o->max_evaluations = Cast<int>(v, what);
    } else if (key == "initial_step") {
      o->initial_step = Cast<double>(v, what);
    } else if (key == "pi_tolerance") {
      o->pi_tolerance = Cast<double>(v, what);
    } else if (key == "step_tolerance") {
      o->step_tolerance = Cast<double>(v, what);
    } else if (key == "restarts") {
      o->restarts = Cast<int>(v, what);
    } else if (key == "rules") {
      o->rules_file = Cast<std::string>(v, what);
    } else {
      throw BadInput("learn: unknown search option '" + key + "'");
    }
  }
  std::string why;
  if (!o->IsValid(&why)) throw BadInput("learn: " + why);
}

py::dict OutcomeDict(const engine::Experiment& e,
                     const engine::ExperimentOutcome& o,
                     const std::vector<std::string>& names) {
  py::dict params;
  for (size_t i = 0; i < names.size() && i < e.values.size(); ++i)
    params[py::str(names[i])] = e.values[i];
  py::dict d;
  d["id"] = e.id;
  d["purpose"] = e.purpose;
  d["params"] = params;
  d["status"] = o.ok ? std::string("ok") : o.status;
  d["message"] = o.message;
  auto v = [&o](double x) {
    return o.ok ? py::object(py::float_(x)) : py::object(py::none());
  };
  d["rms"] = v(o.rms);
  d["me"] = v(o.me);
  d["st"] = v(o.st);
  d["pi"] = v(o.pi);
  d["cached_from"] =
      o.cached ? py::object(py::int_(o.cached_from)) : py::object(py::none());
  return d;
}

// Returns (the learn JSON document as text, the trials, the parameter names);
// or raises. An interrupted session comes back as {"interrupted": ID}.
py::tuple Learn(const std::optional<RegionInput>& in,
                py::object evaluator,
                const std::string& db,
                const py::dict& search,
                int64_t resume,
                py::object progress) {
  engine::LearningProblem problem;
  engine::LearnOptions options;
  std::optional<adaptive::Region> antenna;
  std::optional<engine::EvaluatorRegion> rig;
  std::optional<database::KnowledgeBase> kb;
  const bool callable = !evaluator.is_none();
  if (resume != 0) {
    for (auto [k, v] : search) {
      if (py::str(k).cast<std::string>() != "max_evals")
        throw BadInput("learn(resume=" + std::to_string(resume) +
                       "): a session keeps its search options; only "
                       "max_evals may change (" +
                       py::str(k).cast<std::string>() + " was given)");
    }
    kb.emplace(database::KnowledgeBase::Open(db, {.existing = true}));
    const auto stored = engine::LoadStoredSession(*kb, resume);
    problem = stored.problem;
    options.search = stored.search;
    antenna = stored.antenna;
    rig = stored.evaluator;
    const bool python_session =
        rig && rig->command == engine::kPythonCallableCommand;
    if (python_session && !callable)
      throw BadInput("learn(resume=" + std::to_string(resume) +
                     "): the session was learned with an evaluator callable; "
                     "give it again (evaluator=f)");
    if (callable && !python_session)
      throw BadInput("learn(resume=" + std::to_string(resume) +
                     "): the session runs " +
                     (rig ? "the process '" + rig->command + "'"
                          : std::string("the built-in plant")) +
                     ", not a callable (leave evaluator out)");
    options.resume_session = resume;
    if (search.contains("max_evals"))
      options.budget = Cast<int>(search["max_evals"], "learn: max_evals");
  } else {
    config::SearchSettings file_search;
    if (callable || (in && in->evaluator)) {
      rig = EvaluatorRegionOf(*in);
      if (callable) rig->command = engine::kPythonCallableCommand;
      problem = engine::EvaluatorProblem(
          *rig, callable ? std::string() : DirectoryOf(*in));
      file_search = rig->search;
    } else {
      antenna = in ? PlantRegion(*in) : adaptive::DefaultAntennaRegion();
      adaptive::ValidateRegion(*antenna);
      problem = engine::RegionProblem(*antenna);
      file_search = antenna->search;
    }
    options.search.Apply(file_search);
    ApplySearch(search, &options.search);
  }
  // A bad rule file is found before the knowledge base is created or written.
  engine::CheckRules(options.search);
  if (!kb) kb.emplace(database::KnowledgeBase::Open(db));

  std::vector<std::string> names;
  for (const auto& p : problem.parameters) names.push_back(p.name);
  std::unique_ptr<PythonEvaluator> python;
  std::unique_ptr<engine::ProcessEvaluator> process;
  engine::Experimenter experimenter;
  if (callable) {
    python = std::make_unique<PythonEvaluator>(evaluator.cast<py::function>(),
                                               names, rig->weights);
    experimenter = [&python](const engine::Experiment& e) {
      return python->Evaluate(e.values);
    };
  } else if (rig) {
    process = std::make_unique<engine::ProcessEvaluator>(
        rig->command, rig->timeout_s, rig->weights, names, problem.directory,
        static_cast<size_t>(rig->max_reply_mib * (1 << 20)));
    experimenter = Interruptible([&process](const engine::Experiment& e) {
      return process->Evaluate(e.values);
    });
  } else {
    experimenter = Interruptible(engine::RegionExperimenter(*antenna));
  }
  // progress(trial) after every request, replayed ones too; whatever it
  // raises stops the session (interrupted, resumable) and is raised again.
  std::optional<py::error_already_set> progress_error;
  if (!progress.is_none()) {
    options.progress = [&](const engine::Experiment& e,
                           const engine::ExperimentOutcome& o, bool replayed) {
      py::gil_scoped_acquire gil;
      try {
        py::dict trial = OutcomeDict(e, o, names);
        trial["replayed"] = replayed;
        progress(trial);
      } catch (py::error_already_set& error) {
        progress_error.emplace(std::move(error));
        throw engine::Interrupted(SIGINT);
      }
    };
  }
  engine::LearnResult r;
  int64_t interrupted = -1;
  {
    py::gil_scoped_release release;
    try {
      r = engine::RunLearningSession(&*kb, problem, experimenter, options);
    } catch (const engine::Interrupted& e) {
      interrupted = e.session_id();
    }
    process.reset();
  }
  python.reset();
  if (progress_error) {
    py::object value = progress_error->value();
    if (py::hasattr(value, "add_note"))
      value.attr("add_note")(
          "adaptune: this exception in progress interrupted "
          "learning session " +
          std::to_string(interrupted) +
          "; continue it with adaptune.learn(resume=" +
          std::to_string(interrupted) + ", ...)");
    throw *progress_error;
  }
  if (interrupted >= 0)
    return py::make_tuple(py::none(), interrupted, py::none());
  py::list trials;
  for (const auto& [e, o] : r.summary.history)
    trials.append(OutcomeDict(e, o, names));
  return py::make_tuple(engine::LearnResultJson(problem, r), trials, names);
}

// ---------------------------------------------------------------- ilc

// The ILC process callable as a repetition: u (p x m) -> y (p x q). A Python
// exception, a result that is not p x q finite numbers: the repetition fails
// with the reason and the learner ends with its last good input.
class PythonRepetition {
 public:
  PythonRepetition(py::function f, int steps, int outputs, bool* stop)
      : f_(std::move(f)), steps_(steps), outputs_(outputs), stop_(stop) {}

  Eigen::MatrixXd operator()(const Eigen::MatrixXd& u) const {
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      py::array_t<double> in({u.rows(), u.cols()});
      auto w = in.mutable_unchecked<2>();
      for (Eigen::Index i = 0; i < u.rows(); ++i)
        for (Eigen::Index j = 0; j < u.cols(); ++j) w(i, j) = u(i, j);
      return Output(f_(in));
    } catch (py::error_already_set& e) {
      if (IsStopRequest(e)) {
        *stop_ = true;
        throw std::runtime_error("interrupted (" + ExceptionText(e) + ")");
      }
      throw std::runtime_error("the process raised " + ExceptionText(e));
    }
  }

 private:
  Eigen::MatrixXd Output(const py::object& result) const {
    auto y =
        py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(
            result);
    if (!y) {
      PyErr_Clear();
      throw std::runtime_error("the process returned a " + TypeName(result) +
                               ", not an array of numbers");
    }
    const bool column = y.ndim() == 1 && outputs_ == 1;
    if (!(y.ndim() == 2 || column) || y.shape(0) != steps_ ||
        (!column && y.shape(1) != outputs_)) {
      std::string shape;
      for (py::ssize_t i = 0; i < y.ndim(); ++i) {
        if (i > 0) shape += ", ";
        shape += std::to_string(y.shape(i));
      }
      throw std::runtime_error(
          "the process returned an array of shape (" + shape + "), expected (" +
          std::to_string(steps_) + ", " + std::to_string(outputs_) + ")");
    }
    Eigen::MatrixXd Y(steps_, outputs_);
    const double* data = y.data();
    for (int i = 0; i < steps_; ++i) {
      for (int j = 0; j < outputs_; ++j) {
        const double v = data[i * outputs_ + j];
        if (!std::isfinite(v))
          throw std::runtime_error(
              "the process returned a non-finite y at "
              "row " +
              std::to_string(i) + ", column " + std::to_string(j));
        Y(i, j) = v;
      }
    }
    return Y;
  }

  py::function f_;
  int steps_, outputs_;
  bool* stop_;
};

void ApplyIlcOptions(const py::dict& d, ilc::IlcOptions* o) {
  using O = ilc::IlcOptions;
  static const std::pair<const char*, double O::*> kNumbers[] = {
      {"tolerance", &O::tolerance},
      {"rho", &O::rho},
      {"small_step", &O::small_step},
      {"condition_limit", &O::condition_limit},
      {"gain", &O::gain},
      {"probe", &O::probe}};
  for (auto [k, v] : d) {
    const std::string key = py::str(k);
    const std::string what = "ilc: option '" + key + "'";
    bool known = true;
    if (key == "method") {
      o->method = Cast<std::string>(v, what);
    } else if (key == "update") {
      o->update = Cast<std::string>(v, what);
    } else if (key == "max_repetitions") {
      o->max_repetitions = Cast<int>(v, what);
    } else if (key == "reorthogonalise") {
      o->reorthogonalise = Cast<bool>(v, what);
    } else {
      known = false;
      for (const auto& [name, field] : kNumbers) {
        if (key == name) {
          o->*field = Cast<double>(v, what);
          known = true;
        }
      }
    }
    if (!known) throw BadInput("ilc: unknown option '" + key + "'");
  }
  std::string why;
  if (!o->IsValid(&why)) throw BadInput("ilc: " + why);
}

std::vector<std::string> IlcStepNames(const ilc::IlcResult& r) {
  std::vector<std::string> out;
  for (auto k : r.steps) out.push_back(ilc::ToString(k));
  return out;
}

// process: a callable, or the name of a built-in plant (then `horizon` is the
// task's duration). p0: "auto" (model for a built-in plant, else identity),
// "identity" (scaled by p0_scale), "model" (linear-msd),
// "identified", "self-tuning" (repetition 0 by a self-tuning regulator, its b1
// starting at p0_scale; built-in plants), or a (q p) x (m p) array.
py::dict Ilc(py::object process,
             const Eigen::MatrixXd& yd,
             int inputs,
             double horizon,
             py::object p0,
             std::optional<double> p0_scale,
             std::optional<Eigen::MatrixXd> u0,
             double rls_covariance,
             const py::dict& options) {
  ilc::IlcOptions o;
  ApplyIlcOptions(options, &o);
  const int p = static_cast<int>(yd.rows()), q = static_cast<int>(yd.cols());
  if (p < 1 || q < 1) throw BadInput("ilc: the trajectory is empty");
  if (!yd.allFinite())
    throw BadInput("ilc: the trajectory has a non-finite value");
  const bool builtin = py::isinstance<py::str>(process);
  const int m = builtin ? 1 : inputs;
  if (m < 1) throw BadInput("ilc: inputs must be at least 1");
  if (builtin && q != 1)
    throw BadInput(
        "ilc: the built-in plants have one output; the trajectory "
        "has " +
        std::to_string(q));
  Eigen::MatrixXd P0;
  std::string p0_text =
      py::isinstance<py::str>(p0) ? p0.cast<std::string>() : "";
  // As the command line's default: the linear model for a built-in plant.
  // p0_scale given (not None) asks for the scaled identity.
  if (p0_text == "auto") p0_text = builtin && !p0_scale ? "model" : "identity";
  const double scale = p0_scale.value_or(0.05);
  if (p0_text == "identity" || p0_text == "identified") {
    P0 = ilc::IdentityModel(p, q, m, scale);
    o.identify_p0 = p0_text == "identified";
    if (o.identify_p0 && (m != 1 || o.method != "secant"))
      throw BadInput(
          "ilc: p0='identified' is for the secant method with one input");
  } else if (p0_text == "self-tuning") {
    // Repetition 0 by the self-tuning regulator (below, once the plant is
    // made): sample by sample, so a built-in plant only, and no u0 of one's
    // own.
    if (!builtin)
      throw BadInput(
          "ilc: p0='self-tuning' runs repetition 0 sample by sample, for the "
          "built-in plants");
    if (u0 || q != 1)
      throw BadInput(
          "ilc: p0='self-tuning' chooses u0 itself (one output, no u0)");
  } else if (p0_text == "model") {
    if (!builtin)
      throw BadInput(
          "ilc: p0='model' is the linear-msd model, for the built-in plants");
    P0 = ilc::LinearMsdModel(p, horizon);
  } else if (!p0_text.empty()) {
    throw BadInput(
        "ilc: p0 is 'auto', 'identity', 'model', 'identified', "
        "'self-tuning' or an array, "
        "not '" +
        p0_text + "'");
  } else {
    P0 = p0.cast<Eigen::MatrixXd>();
    if (P0.rows() != q * p || P0.cols() != m * p)
      throw BadInput("ilc: p0 is " + std::to_string(P0.rows()) + " x " +
                     std::to_string(P0.cols()) + ", expected (q p) x (m p) = " +
                     std::to_string(q * p) + " x " + std::to_string(m * p));
  }
  Eigen::MatrixXd start = u0 ? *u0 : Eigen::MatrixXd::Zero(p, m);
  if (start.rows() != p || start.cols() != m)
    throw BadInput("ilc: u0 must be " + std::to_string(p) + " x " +
                   std::to_string(m));
  bool stop = false;
  ilc::Repetition repeat;
  if (builtin) {
    const std::string plant = process.cast<std::string>();
    if (plant != "linear-msd" && plant != "nonlinear-msd" &&
        plant != "pendulum")
      throw BadInput(
          "ilc: the built-in plants are linear-msd, nonlinear-msd "
          "and pendulum, not '" +
          plant + "'");
    auto inner = ilc::PlantRepetition(plant, p, horizon);
    repeat = [inner, &stop](const Eigen::MatrixXd& u) {
      if (StopRequested()) {
        stop = true;
        throw std::runtime_error("interrupted");
      }
      return inner(u);
    };
  } else {
    repeat = PythonRepetition(process.cast<py::function>(), p, q, &stop);
  }
  ilc::IlcResult r;
  try {
    py::gil_scoped_release release;
    if (p0_text == "self-tuning") {
      const auto st =
          ilc::SelfTuningRepetition(repeat, yd, scale, rls_covariance);
      start = st.u;
      P0 = st.P;
    }
    r = ilc::RunIlc(repeat, yd, start, P0, o);
  } catch (const std::runtime_error&) {
    if (!stop) throw;  // the first repetition failed: nothing learned
  }
  if (stop) {
    py::dict d;
    d["interrupted"] = true;
    return d;
  }
  std::vector<bool> rejected;
  for (auto k : r.steps) rejected.push_back(ilc::Replaced(k));
  py::dict d;
  d["method"] = o.method;
  d["steps"] = p;
  d["inputs"] = m;
  d["outputs"] = q;
  d["sse"] =
      py::array_t<double>(static_cast<py::ssize_t>(r.sse.size()), r.sse.data());
  d["rejected"] = rejected;
  d["step"] = IlcStepNames(r);
  d["converged_at"] = r.converged_at >= 0 ? py::object(py::int_(r.converged_at))
                                          : py::object(py::none());
  d["u"] = r.u;
  d["P"] = r.P;
  d["message"] = r.message;
  d["failed"] = r.failed;
  d["diverged"] = r.diverged;
  return d;
}

// ---------------------------------------------------------------- mnmv

// The bounds of the frequency data `text` (the JSON of INTERFACE.md): the
// `mnmv --json` document as text; stored as a frame of `region` when given.
std::string Mnmv(const std::string& text,
                 const std::string& source,
                 bool optimise_phi,
                 int order,
                 const std::string& db,
                 const std::string& region) {
  const auto data = uncertainty::ParseFrequencyData(text, source);
  std::optional<database::KnowledgeBase> kb;
  if (!region.empty()) {  // a region of a knowledge base that exists
    kb.emplace(database::KnowledgeBase::Open(db, {.existing = true}));
    if (!kb->FindRegion(region))
      throw database::DatabaseError(database::ErrorKind::kBadInput,
                                    "region: '" + region + "' is not in " + db);
  }
  uncertainty::MnmvOptions options;
  options.optimise_phi = optimise_phi;
  engine::MnmvRun run;
  {
    py::gil_scoped_release release;
    run = engine::RunMnmv(data, options, source, order);
  }
  auto doc = nlohmann::ordered_json::parse(engine::MnmvJson(run));
  doc["session"] = nullptr;
  doc["frame"] = nullptr;
  if (kb) {
    const auto stored = engine::StoreMnmv(&*kb, region, run);
    doc["session"] = stored.session_id;
    doc["frame"] = stored.frame_id;
  }
  return doc.dump();
}

// ---------------------------------------------------------------- knowledge

py::object JsonOrNone(const std::string& text) {
  if (text.empty()) return py::none();
  return py::module_::import("json").attr("loads")(text);
}

py::dict Named(const database::NamedValues& v) {
  py::dict d;
  for (const auto& [k, x] : v) d[py::str(k)] = x;
  return d;
}

py::dict Named(const database::NamedOptionals& v) {
  py::dict d;
  for (const auto& [k, x] : v) d[py::str(k)] = Optional(x);
  return d;
}

py::dict RegionDict(const database::RegionRecord& r) {
  py::dict d;
  d["id"] = r.id;
  d["name"] = r.name;
  d["plant"] = r.plant;
  d["disturbance"] = r.disturbance;
  d["reference"] = JsonOrNone(r.reference_json);
  d["description"] = r.description;
  d["definition"] = r.definition;
  d["created"] = r.created;
  return d;
}

py::dict SessionDict(const database::SessionRecord& s) {
  py::dict d;
  d["id"] = s.id;
  d["region"] = s.region;
  d["region_id"] = s.region_id;
  d["learner"] = s.learner;
  d["status"] = database::ToString(s.status);
  d["message"] = s.message;
  d["started"] = s.started;
  d["finished"] = s.finished.empty() ? py::object(py::none())
                                     : py::object(py::str(s.finished));
  d["trials"] = s.trials;
  d["options"] = JsonOrNone(s.options_json);
  return d;
}

py::dict TrialDict(const database::TrialRecord& t) {
  py::dict d;
  d["id"] = t.id;
  d["session"] = t.session_id;
  d["seq"] = t.seq;
  d["params"] = Named(t.params);
  d["metrics"] = Named(t.metrics);
  d["objective"] = Optional(t.objective);
  d["status"] = t.status;
  d["message"] = t.message;
  d["started"] = t.started;
  d["wall_seconds"] = t.wall_seconds;
  d["detail"] = JsonOrNone(t.detail_json);
  return d;
}

py::dict FrameDict(const database::FrameRecord& f) {
  py::dict d;
  d["id"] = f.id;
  d["region"] = f.region;
  d["region_id"] = f.region_id;
  d["session"] = f.session_id ? py::object(py::int_(*f.session_id))
                              : py::object(py::none());
  d["learner"] = f.learner;
  d["status"] = database::ToString(f.status);
  d["created"] = f.created;
  d["evaluations"] = f.evaluations;
  d["initial_params"] = Named(f.initial_params);
  d["initial_metrics"] = Named(f.initial_metrics);
  d["optimal_params"] = Named(f.optimal_params);
  d["optimal_metrics"] = Named(f.optimal_metrics);
  py::dict sensitivity;
  py::list cells;
  for (const auto& c : f.sensitivity) {
    if (!sensitivity.contains(c.parameter))
      sensitivity[py::str(c.parameter)] = py::dict();
    sensitivity[py::str(c.parameter)][py::str(c.metric)] = c.magnitude;
    py::dict cell;
    cell["parameter"] = c.parameter;
    cell["metric"] = c.metric;
    cell["magnitude"] = c.magnitude;
    cell["signed_mean"] = c.signed_mean;
    cell["samples"] = c.samples;
    cells.append(cell);
  }
  d["sensitivity"] = sensitivity;
  d["sensitivity_cells"] = cells;
  d["rules"] = f.rules;
  d["ilc"] = JsonOrNone(f.ilc_json);
  d["bounds"] = JsonOrNone(f.bounds_json);
  d["origin"] = f.origin;
  return d;
}

// The knowledge base, read-only: it never creates a file or writes one.
class KnowledgeBaseView {
 public:
  explicit KnowledgeBaseView(const std::string& path)
      : kb_(database::KnowledgeBase::Open(path, {.read_only = true})) {}
  const std::string& path() const { return kb_.path(); }
  py::list Regions() const {
    py::list out;
    for (const auto& r : kb_.ListRegions()) out.append(RegionDict(r));
    return out;
  }
  py::object Region(const std::string& name) const {
    const auto r = kb_.FindRegion(name);
    return r ? py::object(RegionDict(*r)) : py::object(py::none());
  }
  py::list Sessions() const {
    py::list out;
    for (const auto& s : kb_.ListSessions()) out.append(SessionDict(s));
    return out;
  }
  py::object Session(int64_t id) const {
    const auto s = kb_.GetSession(id);
    return s ? py::object(SessionDict(*s)) : py::object(py::none());
  }
  py::list Trials(int64_t session) const {
    if (!kb_.GetSession(session))
      throw BadInput("no session " + std::to_string(session) + " in " +
                     kb_.path());
    py::list out;
    for (const auto& t : kb_.ListTrials(session)) out.append(TrialDict(t));
    return out;
  }
  py::list Frames(const std::optional<std::string>& region) const {
    py::list out;
    for (const auto& f : kb_.ListFrames(region)) out.append(FrameDict(f));
    return out;
  }
  py::object Frame(int64_t id) const {
    const auto f = kb_.GetFrame(id);
    return f ? py::object(FrameDict(*f)) : py::object(py::none());
  }
  py::object CurrentFrame(const std::string& region,
                          const std::optional<std::string>& learner) const {
    const auto f = kb_.CurrentFrame(region, learner);
    return f ? py::object(FrameDict(*f)) : py::object(py::none());
  }
  std::string Export(const std::optional<std::string>& region,
                     const std::optional<int64_t>& frame) const {
    return kb_.ExportJson(region, frame);
  }
  std::string IntegrityCheck() const { return kb_.IntegrityCheck(); }

 private:
  database::KnowledgeBase kb_;
};

// ---------------------------------------------------------------- supervisor

py::dict DecisionDict(const engine::Decision& d) {
  py::dict out;
  out["params"] = ParamsDict(d.params);
  out["region"] =
      d.region.empty() ? py::object(py::none()) : py::object(py::str(d.region));
  out["how"] = d.how;
  py::list changes;
  for (const auto& c : d.changes) {
    py::dict change;
    change["rule"] = c.rule;
    change["param"] = c.parameter;
    change["from"] = c.from;
    change["to"] = c.to;
    change["reason"] = c.reason;
    changes.append(change);
  }
  out["changes"] = changes;
  return out;
}

// The online supervisor for a loop the Python program runs itself: one step
// per finished window (engine::OnlineSupervisor).
class SupervisorView {
 public:
  SupervisorView(const std::string& db,
                 const std::string& region,
                 const std::string& scenario,
                 const std::string& rules,
                 bool tuning_rules)
      : SupervisorView(db,
                       region,
                       IsBuiltin(scenario),
                       IsBuiltin(scenario)
                           ? adaptive::BuiltinScenario()
                           : adaptive::LoadScenarioFile(scenario),
                       rules,
                       tuning_rules) {}

 private:
  static bool IsBuiltin(const std::string& scenario) {
    return scenario.empty() || scenario == "builtin";
  }

  // The scenario is read before the knowledge base is opened, so that a bad
  // file makes none; one that starts in a learned region needs the base to
  // exist.
  SupervisorView(const std::string& db,
                 const std::string& region,
                 bool builtin,
                 const adaptive::Scenario& s,
                 const std::string& rules,
                 bool tuning_rules)
      : kb_(database::KnowledgeBase::Open(db, {.existing = !region.empty()})) {
    engine::LiveSupervisionOptions options;
    options.supervisor.rules_file = rules;
    options.supervisor.tuning_rules = tuning_rules;
    options.supervisor.explain_facts = false;
    if (!region.empty()) {
      const auto record = kb_.FindRegion(region);
      if (!record)
        throw BadInput("region: no region named '" + region + "' in " + db);
      options.start = adaptive::ParseRegion(record->definition,
                                            "region '" + region + "' in " + db);
    } else {
      options.start = adaptive::ScenarioRegion(s, 0);
      options.supervisor.envelope = s.envelope;
    }
    if (region.empty() || !builtin) {
      for (int i = 0; i < static_cast<int>(s.segments.size()); ++i)
        options.regions.push_back(adaptive::ScenarioRegion(s, i));
    }
    supervisor_ = std::make_unique<engine::OnlineSupervisor>(
        &kb_, options, nlohmann::json{{"from", "python"}}.dump());
  }

 public:
  py::dict Start() const { return DecisionDict(Live().start()); }
  py::dict Step(double t,
                double rms,
                double me,
                double st,
                const std::string& region,
                const std::optional<py::dict>& signature) {
    engine::WindowInput w;
    w.t = t;
    w.rms = rms;
    w.me = me;
    w.st = st;
    w.region = region;
    if (signature) {
      adaptive::Signature g;
      for (auto [k, v] : *signature) {
        const std::string key = py::str(k);
        double* field = key == "reference_omega"     ? &g.reference_omega
                        : key == "reference_zeta"    ? &g.reference_zeta
                        : key == "effort_rms"        ? &g.effort_rms
                        : key == "effort_frequency"  ? &g.effort_frequency
                        : key == "effort_line_share" ? &g.effort_line_share
                                                     : nullptr;
        if (field == nullptr)
          throw BadInput("signature: unknown key '" + key + "'");
        *field = Cast<double>(v, "signature: " + key);
      }
      w.signature = g;
    }
    engine::Decision d;
    {
      py::gil_scoped_release release;
      d = Live().Step(w);
    }
    return DecisionDict(d);
  }
  void End(bool ok, const std::string& message) {
    Live().End(ok, message);
    ended_ = true;
  }
  int64_t Session() const { return Live().session(); }
  int Windows() const { return Live().windows(); }
  std::vector<std::string> Notes() const { return Live().notes(); }

 private:
  engine::OnlineSupervisor& Live() const {
    if (!supervisor_) throw BadInput("the supervisor has ended");
    return *supervisor_;
  }
  database::KnowledgeBase kb_;
  std::unique_ptr<engine::OnlineSupervisor> supervisor_;
  bool ended_ = false;
};

// ---------------------------------------------------------------- bench

// Seconds for `n` calls of the evaluator path learn uses (GIL taken, the
// params dict built, f called, its dict checked), from C++ with the GIL
// released: what an experiment costs beyond the callable itself, plus it.
double EvaluatorCalls(py::function f,
                      const std::vector<std::string>& names,
                      int n) {
  PythonEvaluator evaluator(std::move(f), names,
                            adaptive::PerformanceWeights{});
  std::vector<double> values(names.size(), 1.0);
  py::gil_scoped_release release;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) {
    values[0] = 1.0 + 1e-9 * i;
    evaluator.Evaluate(values);
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

// The same for the ILC process path: u (p x m) to numpy, f called, y checked.
double RepetitionCalls(py::function f, int p, int m, int q, int n) {
  bool stop = false;
  PythonRepetition repeat(std::move(f), p, q, &stop);
  const Eigen::MatrixXd u = Eigen::MatrixXd::Ones(p, m);
  py::gil_scoped_release release;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) repeat(u);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace
}  // namespace adaptune::python

PYBIND11_MODULE(_core, m) {
  using namespace adaptune;
  using namespace adaptune::python;
  m.doc() =
      "adaptune's compiled core; use the adaptune package (docs/python.md)";
  static py::exception<database::DatabaseError> database_error(
      m, "DatabaseError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const BadInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const config::ConfigError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const engine::RuleError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const database::DatabaseError& e) {
      if (e.kind() == database::ErrorKind::kBadInput)
        PyErr_SetString(PyExc_ValueError, e.what());
      else
        database_error(e.what());
    }
  });
  py::class_<RegionInput>(m, "RegionInput")
      .def(py::init([](bool is_path, std::string value, std::string source,
                       bool evaluator) {
             return RegionInput{is_path, std::move(value), std::move(source),
                                evaluator};
           }),
           py::arg("is_path"), py::arg("value"), py::arg("source"),
           py::arg("evaluator"));
  m.def("simulate", &Simulate, py::arg("region"), py::arg("params"),
        py::arg("method"), py::arg("horizon"), py::arg("open_loop"),
        py::arg("histories"));
  m.def("learn", &Learn, py::arg("region"), py::arg("evaluator"), py::arg("db"),
        py::arg("search"), py::arg("resume"), py::arg("progress"));
  m.def("ilc", &Ilc, py::arg("process"), py::arg("trajectory"),
        py::arg("inputs"), py::arg("horizon"), py::arg("p0"),
        py::arg("p0_scale"), py::arg("u0"), py::arg("rls_covariance"),
        py::arg("options"));
  m.def("default_trajectory", &ilc::DefaultTrajectory, py::arg("steps"),
        py::arg("horizon"));
  m.def("mnmv", &Mnmv, py::arg("data"), py::arg("source"),
        py::arg("optimise_phi"), py::arg("order"), py::arg("db"),
        py::arg("region"));
  m.def("rules_directory", &engine::RulesDirectory);
  m.def("evaluator_calls", &EvaluatorCalls);
  m.def("repetition_calls", &RepetitionCalls);
  m.attr("python_callable_command") = engine::kPythonCallableCommand;
  py::class_<KnowledgeBaseView>(m, "KnowledgeBase")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def_property_readonly("path", &KnowledgeBaseView::path)
      .def("regions", &KnowledgeBaseView::Regions)
      .def("region", &KnowledgeBaseView::Region, py::arg("name"))
      .def("sessions", &KnowledgeBaseView::Sessions)
      .def("session", &KnowledgeBaseView::Session, py::arg("id"))
      .def("trials", &KnowledgeBaseView::Trials, py::arg("session"))
      .def("frames", &KnowledgeBaseView::Frames, py::arg("region") = py::none())
      .def("frame", &KnowledgeBaseView::Frame, py::arg("id"))
      .def("current_frame", &KnowledgeBaseView::CurrentFrame, py::arg("region"),
           py::arg("learner") = py::none())
      .def("export", &KnowledgeBaseView::Export, py::arg("region") = py::none(),
           py::arg("frame") = py::none())
      .def("integrity_check", &KnowledgeBaseView::IntegrityCheck);
  py::class_<SupervisorView>(m, "Supervisor")
      .def(py::init<const std::string&, const std::string&, const std::string&,
                    const std::string&, bool>(),
           py::arg("db"), py::arg("region"), py::arg("scenario"),
           py::arg("rules"), py::arg("tuning_rules"))
      .def_property_readonly("start", &SupervisorView::Start)
      .def("step", &SupervisorView::Step, py::arg("t"), py::arg("rms"),
           py::arg("me"), py::arg("st"), py::arg("region"),
           py::arg("signature"))
      .def("end", &SupervisorView::End, py::arg("ok"), py::arg("message"))
      .def_property_readonly("session", &SupervisorView::Session)
      .def_property_readonly("windows", &SupervisorView::Windows)
      .def_property_readonly("notes", &SupervisorView::Notes);
}
