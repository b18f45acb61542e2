#pragma once
// The run-time state of a diagram: time, the stacked continuous and discrete
// states, each block's parameters and the value of every output port. Made by
// Diagram::CreateDefaultContext(); a tuner changes parameters here, never in
// the blocks.

#include <Eigen/Core>
#include <vector>

#include "plants/block.h"

namespace adaptune::plants {

class Context {
 public:
  double time = 0.0;
  Eigen::VectorXd continuous_state;
  Eigen::VectorXd discrete_state;
  std::vector<Eigen::VectorXd>
      parameters;  // one vector per block, in the diagram's block order
  Eigen::VectorXd signals;  // every output port, stacked
  Eigen::VectorXd
      discrete_scratch;  // work space for simultaneous discrete updates
};

/// Where one block's pieces sit in a Context.
struct BlockLayout {
  int block = 0;
  int x_offset = 0, x_size = 0;
  int xd_offset = 0, xd_size = 0;
  std::vector<int> input_offset, input_size;  // into Context::signals
  std::vector<int> output_offset,
      output_size;  // into Context::signals, contiguous per block
  int outputs_offset = 0,
      outputs_size = 0;  // all of the block's outputs together
};

inline double BlockContext::time() const { return context_->time; }

inline Eigen::VectorBlock<const Eigen::VectorXd>
BlockContext::continuous_state() const {
  return context_->continuous_state.segment(layout_->x_offset, layout_->x_size);
}

inline Eigen::VectorBlock<const Eigen::VectorXd> BlockContext::discrete_state()
    const {
  return context_->discrete_state.segment(layout_->xd_offset, layout_->xd_size);
}

inline const Eigen::VectorXd& BlockContext::parameters() const {
  return context_->parameters[layout_->block];
}

inline Eigen::VectorBlock<const Eigen::VectorXd> BlockContext::input(
    int port) const {
  return context_->signals.segment(layout_->input_offset[port],
                                   layout_->input_size[port]);
}

inline Eigen::VectorBlock<const Eigen::VectorXd> BlockContext::output(
    int port) const {
  return context_->signals.segment(layout_->output_offset[port],
                                   layout_->output_size[port]);
}

}  // namespace adaptune::plants
