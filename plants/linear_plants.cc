#include "plants/linear_plants.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace adaptune::plants {
namespace {

// The coefficients without leading zeros.
std::vector<double> Trim(const std::vector<double>& p) {
  size_t first = 0;
  while (first < p.size() && p[first] == 0.0) ++first;
  return std::vector<double>(p.begin() + static_cast<long>(first), p.end());
}

}  // namespace

std::string CheckTransferFunction(const std::vector<double>& num,
                                  const std::vector<double>& den) {
  for (double c : num)
    if (!std::isfinite(c)) return "num has a coefficient that is not finite";
  for (double c : den)
    if (!std::isfinite(c)) return "den has a coefficient that is not finite";
  const auto d = Trim(den), n = Trim(num);
  if (d.empty()) return "den must have a non-zero coefficient";
  if (n.size() > d.size()) {
    return "is improper: num has degree " + std::to_string(n.size() - 1) +
           ", above den's " + std::to_string(d.size() - 1) +
           " (a plant's transfer function must be proper)";
  }
  return "";
}

LinearModel RealiseTransferFunction(const std::vector<double>& num,
                                    const std::vector<double>& den) {
  const std::string why = CheckTransferFunction(num, den);
  if (!why.empty()) throw std::invalid_argument("transfer function " + why);
  const auto d = Trim(den);
  auto n = Trim(num);
  const int order = static_cast<int>(d.size()) - 1;
  // Monic denominator s^n + a1 s^{n-1} + ... + an; numerator padded to n + 1.
  std::vector<double> a(d.size()), b(d.size(), 0.0);
  for (size_t i = 0; i < d.size(); ++i) a[i] = d[i] / d[0];
  for (size_t i = 0; i < n.size(); ++i)
    b[d.size() - n.size() + i] = n[i] / d[0];
  LinearModel m;
  m.A = Eigen::MatrixXd::Zero(order, order);
  m.B = Eigen::MatrixXd::Zero(order, 1);
  m.C = Eigen::MatrixXd::Zero(1, order);
  m.D = Eigen::MatrixXd::Constant(1, 1, b[0]);
  if (order > 0) {
    for (int j = 0; j < order; ++j) m.A(0, j) = -a[j + 1];
    for (int i = 1; i < order; ++i) m.A(i, i - 1) = 1.0;
    m.B(0, 0) = 1.0;
    for (int j = 0; j < order; ++j) m.C(0, j) = b[j + 1] - b[0] * a[j + 1];
  }
  return m;
}

LinearModel RealiseTransferMatrix(const std::vector<TransferEntry>& entries,
                                  int outputs) {
  std::vector<LinearModel> parts;
  int states = 0;
  for (const auto& e : entries) {
    parts.push_back(RealiseTransferFunction(e.num, e.den));
    states += static_cast<int>(parts.back().A.rows());
  }
  const int inputs = static_cast<int>(entries.size());
  LinearModel m;
  m.A = Eigen::MatrixXd::Zero(states, states);
  m.B = Eigen::MatrixXd::Zero(states, inputs);
  m.C = Eigen::MatrixXd::Zero(outputs, states);
  m.D = Eigen::MatrixXd::Zero(outputs, inputs);
  int at = 0;
  for (int e = 0; e < inputs; ++e) {
    const auto& p = parts[e];
    const int n = static_cast<int>(p.A.rows());
    const int row = entries[e].row;
    if (row < 0 || row >= outputs)
      throw std::invalid_argument("transfer matrix: entry row out of range");
    m.A.block(at, at, n, n) = p.A;
    m.B.block(at, e, n, 1) = p.B;
    m.C.block(row, at, 1, n) = p.C;
    m.D(row, e) = p.D(0, 0);
    at += n;
  }
  return m;
}

DelayBank::DelayBank(std::string name,
                     int inputs,
                     std::vector<int> columns,
                     std::vector<int> delays,
                     double period,
                     int history)
    : Block(std::move(name)),
      inputs_(inputs),
      columns_(std::move(columns)),
      delays_(std::move(delays)) {
  if (columns_.size() != delays_.size())
    throw std::invalid_argument("delay bank: one column per delay");
  length_.assign(inputs_, std::max(history, 0));
  for (size_t e = 0; e < delays_.size(); ++e) {
    if (columns_[e] < 0 || columns_[e] >= inputs_ || delays_[e] < 0)
      throw std::invalid_argument("delay bank: bad column or delay");
    length_[columns_[e]] = std::max(length_[columns_[e]], delays_[e]);
    feedthrough_ = feedthrough_ || delays_[e] == 0;
  }
  offset_.assign(inputs_, 0);
  int size = 0;
  for (int j = 0; j < inputs_; ++j) {
    offset_[j] = size;
    size += length_[j];
  }
  DeclareInputPort("u", inputs_);
  DeclareOutputPort("v", static_cast<int>(delays_.size()));
  if (size > 0) {
    DeclareDiscreteState(Eigen::VectorXd::Zero(size), period);
  } else {
    DeclarePeriod(period);
  }
}

bool DelayBank::HasDirectFeedthrough(int /*input_port*/) const {
  return feedthrough_;
}

void DelayBank::CalcOutput(const BlockContext& context,
                           int /*port*/,
                           Eigen::Ref<Eigen::VectorXd> y) const {
  const auto u = context.input(0);
  const auto xd = context.discrete_state();
  for (size_t e = 0; e < delays_.size(); ++e) {
    const int j = columns_[e], d = delays_[e];
    // The register holds u_{k-1}, u_{k-2}, ... for input j.
    y[static_cast<Eigen::Index>(e)] = d == 0 ? u[j] : xd[offset_[j] + d - 1];
  }
}

void DelayBank::CalcUpdate(const BlockContext& context,
                           Eigen::Ref<Eigen::VectorXd> xd_next) const {
  const auto u = context.input(0);
  const auto xd = context.discrete_state();
  for (int j = 0; j < inputs_; ++j) {
    const int o = offset_[j], n = length_[j];
    if (n == 0) continue;
    for (int i = n - 1; i > 0; --i) xd_next[o + i] = xd[o + i - 1];
    xd_next[o] = u[j];
  }
}

}  // namespace adaptune::plants
