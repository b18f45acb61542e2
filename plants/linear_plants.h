#pragma once
// Linear plants as users write them: transfer functions (SISO, or a matrix of
// entries with dead times) realised in state space, and the delay lines that
// carry a sampled input d samples late.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "plants/block.h"

namespace adaptune::plants {

/// One entry of a transfer-function matrix: y_row += num(s) / den(s) e^{-s
/// delay} u_col, coefficients in descending powers of s.
struct TransferEntry {
  int row = 0, col = 0;
  std::vector<double> num, den;
  int delay_samples = 0;  // the dead time in whole sample periods
};

/// Why num / den is not a proper transfer function ("" when it is): empty or
/// zero denominator, a numerator of higher degree, a non-finite coefficient.
std::string CheckTransferFunction(const std::vector<double>& num,
                                  const std::vector<double>& den);

/// The controllable canonical realisation of num(s) / den(s): A the companion
/// matrix of den (made monic), B = e_1, C the strictly proper numerator, D the
/// direct term. Throws std::invalid_argument for an improper or empty one.
LinearModel RealiseTransferFunction(const std::vector<double>& num,
                                    const std::vector<double>& den);

/// The transfer-function matrix as one LTI model whose inputs are the entries'
/// own (delayed) inputs, one per entry in order: A, B block-diagonal over the
/// entries, C and D summing each entry into its row. `outputs` rows.
LinearModel RealiseTransferMatrix(const std::vector<TransferEntry>& entries,
                                  int outputs);

/// A bank of sampled delay lines: input "u" (width `inputs`), output "v" with
/// one value per line, v_e = u_{col_e} held from `delays[e]` samples before
/// (0: the current sample, a direct feedthrough). Before t = 0 the input is 0.
/// The discrete state holds, per input, the last max-delay samples, or
/// `history` where that is more (so that banks of other delays share one
/// layout and one state: u_{k-1}, u_{k-2}, ... per input).
class DelayBank final : public Block {
 public:
  DelayBank(std::string name,
            int inputs,
            std::vector<int> columns,
            std::vector<int> delays,
            double period,
            int history = 0);
  bool HasDirectFeedthrough(int input_port) const override;
  void CalcOutput(const BlockContext& context,
                  int port,
                  Eigen::Ref<Eigen::VectorXd> y) const override;
  void CalcUpdate(const BlockContext& context,
                  Eigen::Ref<Eigen::VectorXd> xd_next) const override;

 private:
  int inputs_;
  std::vector<int> columns_, delays_;
  std::vector<int> offset_, length_;  // each input's register in the state
  bool feedthrough_ = false;
};

}  // namespace adaptune::plants
