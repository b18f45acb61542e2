#include "plants/diagram.h"

#include <algorithm>
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/strong_components.hpp>
#include <boost/graph/topological_sort.hpp>
#include <cmath>
#include <map>
#include <stdexcept>

namespace adaptune::plants {

int Diagram::BlockIndex(std::string_view name) const {
  for (int i = 0; i < num_blocks(); ++i) {
    if (blocks_[i]->name() == name) return i;
  }
  std::string names;
  for (const auto& b : blocks_)
    names += (names.empty() ? "" : ", ") + b->name();
  throw std::invalid_argument("the diagram has no block '" + std::string(name) +
                              "' (it has: " + names + ")");
}

Context Diagram::CreateDefaultContext() const {
  Context c;
  c.continuous_state.resize(nx_);
  c.discrete_state.resize(nxd_);
  c.discrete_scratch.resize(nxd_);
  c.signals = Eigen::VectorXd::Zero(nsignals_);
  for (int i = 0; i < num_blocks(); ++i) {
    const auto& l = layouts_[i];
    c.continuous_state.segment(l.x_offset, l.x_size) =
        blocks_[i]->default_continuous_state();
    c.discrete_state.segment(l.xd_offset, l.xd_size) =
        blocks_[i]->default_discrete_state();
    c.parameters.push_back(blocks_[i]->default_parameters());
  }
  return c;
}

SignalRef Diagram::Signal(std::string_view block,
                          std::string_view output_port) const {
  const int b = BlockIndex(block);
  const int p = blocks_[b]->OutputIndex(output_port);
  return {layouts_[b].output_offset[p], layouts_[b].output_size[p]};
}

void Diagram::SetParameter(Context* context,
                           std::string_view block,
                           std::string_view parameter,
                           double value) const {
  const int b = BlockIndex(block);
  context->parameters[b][blocks_[b]->ParameterIndex(parameter)] = value;
}

double Diagram::GetParameter(const Context& context,
                             std::string_view block,
                             std::string_view parameter) const {
  const int b = BlockIndex(block);
  return context.parameters[b][blocks_[b]->ParameterIndex(parameter)];
}

void Diagram::CalcOutputs(Context* context,
                          const std::vector<bool>* hit_by_block) const {
  for (int b : order_) {
    const Block& block = *blocks_[b];
    if (block.is_discrete() &&
        (hit_by_block == nullptr || !(*hit_by_block)[b])) {
      continue;
    }
    const BlockLayout& l = layouts_[b];
    block.CalcOutputs(
        BlockContext(*context, l),
        context->signals.segment(l.outputs_offset, l.outputs_size));
  }
}

void Diagram::CalcDerivatives(const Context& context,
                              Eigen::Ref<Eigen::VectorXd> xdot) const {
  for (int b = 0; b < num_blocks(); ++b) {
    const BlockLayout& l = layouts_[b];
    if (l.x_size == 0) continue;
    blocks_[b]->CalcDerivatives(BlockContext(context, l),
                                xdot.segment(l.x_offset, l.x_size));
  }
}

void Diagram::CalcDiscreteUpdates(Context* context,
                                  const std::vector<bool>& hit_by_block) const {
  // Every block updates from the same instant: compute all next states first,
  // then commit. With one such block there is nothing to wait for.
  const bool alone = updating_.size() == 1;
  for (int b : updating_) {
    if (!hit_by_block[b]) continue;
    const BlockLayout& l = layouts_[b];
    blocks_[b]->CalcUpdate(
        BlockContext(*context, l),
        context->discrete_scratch.segment(l.xd_offset, l.xd_size));
    if (alone) {
      context->discrete_state.segment(l.xd_offset, l.xd_size) =
          context->discrete_scratch.segment(l.xd_offset, l.xd_size);
      return;
    }
  }
  for (int b : updating_) {
    if (!hit_by_block[b]) continue;
    const BlockLayout& l = layouts_[b];
    context->discrete_state.segment(l.xd_offset, l.xd_size) =
        context->discrete_scratch.segment(l.xd_offset, l.xd_size);
  }
}

int DiagramBuilder::FindBlock(std::string_view name) const {
  for (size_t i = 0; i < blocks_.size(); ++i) {
    if (blocks_[i]->name() == name) return static_cast<int>(i);
  }
  throw std::invalid_argument("connect: no block named '" + std::string(name) +
                              "' was added");
}

void DiagramBuilder::AddOwnedBlock(std::unique_ptr<Block> block) {
  if (built_)
    throw std::logic_error("DiagramBuilder: Build() was already called");
  for (const auto& b : blocks_) {
    if (b->name() == block->name()) {
      throw std::invalid_argument("two blocks are named '" + block->name() +
                                  "'");
    }
  }
  blocks_.push_back(std::move(block));
}

void DiagramBuilder::Connect(std::string_view from_block,
                             std::string_view from_port,
                             std::string_view to_block,
                             std::string_view to_port) {
  const int fb = FindBlock(from_block);
  const int tb = FindBlock(to_block);
  const int fp = blocks_[fb]->OutputIndex(from_port);
  const int tp = blocks_[tb]->InputIndex(to_port);
  for (const auto& c : connections_) {
    if (c.to_block == tb && c.to_port == tp) {
      throw std::invalid_argument("input '" + std::string(to_block) + "." +
                                  std::string(to_port) +
                                  "' is already connected");
    }
  }
  const int from_size = blocks_[fb]->output_ports()[fp].size;
  const int to_size = blocks_[tb]->input_ports()[tp].size;
  if (from_size != to_size) {
    throw std::invalid_argument(
        "cannot connect '" + std::string(from_block) + "." +
        std::string(from_port) + "' (width " + std::to_string(from_size) +
        ") to '" + std::string(to_block) + "." + std::string(to_port) +
        "' (width " + std::to_string(to_size) + ")");
  }
  connections_.push_back({fb, fp, tb, tp});
}

std::unique_ptr<Diagram> DiagramBuilder::Build() {
  if (built_)
    throw std::logic_error("DiagramBuilder: Build() was already called");
  const int n = static_cast<int>(blocks_.size());
  auto diagram = std::unique_ptr<Diagram>(new Diagram());

  // Lay out states and output signals.
  diagram->layouts_.resize(n);
  int nx = 0, nxd = 0, ns = 0;
  for (int b = 0; b < n; ++b) {
    BlockLayout& l = diagram->layouts_[b];
    l.block = b;
    l.x_offset = nx;
    l.x_size = blocks_[b]->num_continuous_states();
    nx += l.x_size;
    l.xd_offset = nxd;
    l.xd_size = blocks_[b]->num_discrete_states();
    nxd += l.xd_size;
    l.outputs_offset = ns;
    for (const auto& port : blocks_[b]->output_ports()) {
      l.output_offset.push_back(ns);
      l.output_size.push_back(port.size);
      ns += port.size;
    }
    l.outputs_size = ns - l.outputs_offset;
    l.input_offset.assign(blocks_[b]->input_ports().size(), -1);
    l.input_size.assign(blocks_[b]->input_ports().size(), 0);
  }
  for (const auto& c : connections_) {
    BlockLayout& to = diagram->layouts_[c.to_block];
    const BlockLayout& from = diagram->layouts_[c.from_block];
    to.input_offset[c.to_port] = from.output_offset[c.from_port];
    to.input_size[c.to_port] = from.output_size[c.from_port];
  }
  for (int b = 0; b < n; ++b) {
    const auto& l = diagram->layouts_[b];
    for (size_t p = 0; p < l.input_offset.size(); ++p) {
      if (l.input_offset[p] < 0) {
        throw std::invalid_argument("input '" + blocks_[b]->name() + "." +
                                    blocks_[b]->input_ports()[p].name +
                                    "' is not connected");
      }
    }
  }

  // Direct-feedthrough graph: an edge from a block to each block that reads its
  // output at the same instant. A cycle there is an algebraic loop.
  using Graph =
      boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS>;
  Graph g(n);
  std::vector<bool> self_loop(n, false);
  for (const auto& c : connections_) {
    if (!blocks_[c.to_block]->HasDirectFeedthrough(c.to_port)) continue;
    if (c.from_block == c.to_block) self_loop[c.to_block] = true;
    boost::add_edge(c.from_block, c.to_block, g);
  }
  std::vector<int> component(n);
  boost::strong_components(
      g, boost::make_iterator_property_map(component.begin(),
                                           boost::get(boost::vertex_index, g)));
  std::map<int, std::vector<int>> members;
  for (int b = 0; b < n; ++b) members[component[b]].push_back(b);
  std::string loops;
  for (const auto& [id, blocks] : members) {
    if (blocks.size() < 2 && !self_loop[blocks.front()]) continue;
    std::string names;
    for (int b : blocks)
      names += (names.empty() ? "" : ", ") + blocks_[b]->name();
    loops += (loops.empty() ? "" : "; ") + std::string("{") + names + "}";
  }
  if (!loops.empty()) {
    throw std::invalid_argument(
        "algebraic loop: direct-feedthrough blocks feed each other: " + loops);
  }
  std::vector<int> reversed;
  boost::topological_sort(g, std::back_inserter(reversed));
  diagram->order_.assign(reversed.rbegin(), reversed.rend());

  for (const auto& b : blocks_) {
    if (b->is_discrete()) diagram->periods_.push_back(b->period());
  }
  std::sort(diagram->periods_.begin(), diagram->periods_.end());
  diagram->periods_.erase(
      std::unique(diagram->periods_.begin(), diagram->periods_.end()),
      diagram->periods_.end());
  for (int b = 0; b < n; ++b) {
    if (diagram->layouts_[b].xd_size > 0) diagram->updating_.push_back(b);
  }
  diagram->nx_ = nx;
  diagram->nxd_ = nxd;
  diagram->nsignals_ = ns;
  diagram->blocks_ = std::move(blocks_);
  built_ = true;
  return diagram;
}

}  // namespace adaptune::plants
