#include "engine/ilc_process.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace adaptune::engine {

Eigen::MatrixXd ParseIlcReply(const std::string& line, int steps, int outputs) {
  nlohmann::json reply;
  try {
    reply = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception&) {
    throw std::runtime_error("the answer is not JSON: " + line.substr(0, 80));
  }
  if (!reply.is_object())
    throw std::runtime_error("the answer is not a JSON object");
  if (reply.contains("error")) {
    throw std::runtime_error("the process reported an error: " +
                             (reply["error"].is_string()
                                  ? reply["error"].get<std::string>()
                                  : reply["error"].dump()));
  }
  if (!reply.contains("y") || !reply["y"].is_array())
    throw std::runtime_error("the answer has no \"y\" array");
  const auto& y = reply["y"];
  if (static_cast<int>(y.size()) != steps) {
    throw std::runtime_error("\"y\" has " + std::to_string(y.size()) +
                             " rows, the task has " + std::to_string(steps) +
                             " steps");
  }
  Eigen::MatrixXd out(steps, outputs);
  for (int t = 0; t < steps; ++t) {
    if (!y[t].is_array() || static_cast<int>(y[t].size()) != outputs) {
      throw std::runtime_error("\"y\" row " + std::to_string(t + 1) +
                               " needs " + std::to_string(outputs) + " values");
    }
    for (int i = 0; i < outputs; ++i) {
      if (!y[t][i].is_number() || !std::isfinite(y[t][i].get<double>())) {
        throw std::runtime_error("\"y\" row " + std::to_string(t + 1) +
                                 " holds a value that is not a finite number");
      }
      out(t, i) = y[t][i].get<double>();
    }
  }
  return out;
}

ilc::Repetition ProcessRepetition(LineProcess* process,
                                  int steps,
                                  int outputs) {
  return [process, steps, outputs](const Eigen::MatrixXd& u) {
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index t = 0; t < u.rows(); ++t) {
      nlohmann::json row = nlohmann::json::array();
      for (Eigen::Index i = 0; i < u.cols(); ++i) row.push_back(u(t, i));
      rows.push_back(row);
    }
    std::string line, status, message;
    if (!process->Exchange(nlohmann::json{{"u", rows}}.dump(), &line, &status,
                           &message))
      throw std::runtime_error(status + ": " + message);
    try {
      return ParseIlcReply(line, steps, outputs);
    } catch (const std::runtime_error&) {
      process->Restart();  // a bad answer: the process state is unknown
      throw;
    }
  };
}

}  // namespace adaptune::engine
