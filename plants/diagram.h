#pragma once
// A closed loop is built, not hand-wired: add blocks, connect named ports,
// Build(). Build() orders the direct-feedthrough blocks with a topological sort
// (Boost.Graph) and rejects algebraic loops (strong components) with an error
// naming the blocks in each loop.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "plants/block.h"
#include "plants/context.h"

namespace adaptune::plants {

/// Where one output port's values sit in Context::signals.
struct SignalRef {
  int offset = 0;
  int size = 0;
};

class Diagram {
 public:
  int num_blocks() const { return static_cast<int>(blocks_.size()); }
  const Block& block(int index) const { return *blocks_[index]; }
  const BlockLayout& layout(int index) const { return layouts_[index]; }
  /// Index of a block by name; throws std::invalid_argument listing the blocks.
  int BlockIndex(std::string_view name) const;
  /// Blocks in the order their outputs are computed (sources of
  /// direct-feedthrough paths first).
  const std::vector<int>& evaluation_order() const { return order_; }
  int num_continuous_states() const { return nx_; }
  int num_discrete_states() const { return nxd_; }
  /// The distinct sample periods of the discrete blocks, ascending (empty for a
  /// purely continuous diagram).
  const std::vector<double>& sample_periods() const { return periods_; }

  Context CreateDefaultContext() const;
  SignalRef Signal(std::string_view block, std::string_view output_port) const;
  Eigen::VectorBlock<const Eigen::VectorXd> Value(const Context& context,
                                                  SignalRef signal) const {
    return context.signals.segment(signal.offset, signal.size);
  }
  void SetParameter(Context* context,
                    std::string_view block,
                    std::string_view parameter,
                    double value) const;
  double GetParameter(const Context& context,
                      std::string_view block,
                      std::string_view parameter) const;

  /// Recomputes output ports in evaluation order: every continuous block, and
  /// each discrete block with hit_by_block[b] true. Between hits (hit_by_block
  /// null) a discrete block's outputs are held.
  void CalcOutputs(Context* context,
                   const std::vector<bool>* hit_by_block) const;
  /// Continuous state derivative; the outputs in `context` must be current.
  void CalcDerivatives(const Context& context,
                       Eigen::Ref<Eigen::VectorXd> xdot) const;
  /// Advances the discrete state of every discrete block whose period divides
  /// the hit; outputs current.
  void CalcDiscreteUpdates(Context* context,
                           const std::vector<bool>& hit_by_block) const;

 private:
  friend class DiagramBuilder;
  Diagram() = default;
  std::vector<std::unique_ptr<Block>> blocks_;
  std::vector<BlockLayout> layouts_;
  std::vector<int> order_;
  std::vector<double> periods_;
  std::vector<int> updating_;  // the blocks with discrete state
  int nx_ = 0;
  int nxd_ = 0;
  int nsignals_ = 0;
};

class DiagramBuilder {
 public:
  /// Adds a block; names must be unique. Returns a non-owning pointer valid for
  /// the diagram's life.
  template <class B, class... Args>
  B* AddBlock(Args&&... args) {
    auto block = std::make_unique<B>(std::forward<Args>(args)...);
    B* raw = block.get();
    AddOwnedBlock(std::move(block));
    return raw;
  }
  void AddOwnedBlock(std::unique_ptr<Block> block);
  /// Connects an output port to an input port, by block and port names. Each
  /// input takes one source.
  void Connect(std::string_view from_block,
               std::string_view from_port,
               std::string_view to_block,
               std::string_view to_port);
  /// Orders the blocks and lays out the context. Throws std::invalid_argument
  /// for an unconnected input, mismatched port widths or an algebraic loop
  /// (naming the blocks in it).
  std::unique_ptr<Diagram> Build();

 private:
  struct Connection {
    int from_block, from_port, to_block, to_port;
  };
  int FindBlock(std::string_view name) const;
  std::vector<std::unique_ptr<Block>> blocks_;
  std::vector<Connection> connections_;
  bool built_ = false;
};

}  // namespace adaptune::plants
