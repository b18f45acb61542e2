// Building diagrams: evaluation order from the direct-feedthrough graph, and
// the errors a user meets.

#include "plants/diagram.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "plants/primitives.h"

namespace adaptune::plants {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

template <class F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(DiagramBuilder,
     OrdersFeedthroughBlocksAfterTheirSourcesWhateverTheInsertionOrder) {
  // c = 3 * (2 * 5): the gains are added before the constant that feeds them.
  DiagramBuilder b;
  b.AddBlock<Gain>("triple", 3.0);
  b.AddBlock<Gain>("double", 2.0);
  b.AddBlock<Constant>("five", 5.0);
  b.Connect("five", "y", "double", "u");
  b.Connect("double", "y", "triple", "u");
  auto d = b.Build();
  const auto& order = d->evaluation_order();
  auto pos = [&](const char* name) {
    return std::find(order.begin(), order.end(), d->BlockIndex(name)) -
           order.begin();
  };
  EXPECT_LT(pos("five"), pos("double"));
  EXPECT_LT(pos("double"), pos("triple"));
  Context c = d->CreateDefaultContext();
  d->CalcOutputs(&c, nullptr);
  EXPECT_DOUBLE_EQ(d->Value(c, d->Signal("triple", "y"))[0], 30.0);
}

TEST(DiagramBuilder, RejectsAnAlgebraicLoopNamingItsBlocks) {
  DiagramBuilder b;
  b.AddBlock<Constant>("setpoint", 1.0);
  b.AddBlock<Sum>("junction", "+-");
  b.AddBlock<Gain>("forward", 2.0);
  b.AddBlock<Gain>("feedback", 0.5);
  b.Connect("setpoint", "y", "junction", "in0");
  b.Connect("junction", "y", "forward", "u");
  b.Connect("forward", "y", "feedback", "u");
  b.Connect("feedback", "y", "junction", "in1");
  const std::string message = ErrorOf([&] { b.Build(); });
  EXPECT_THAT(message, AllOf(HasSubstr("algebraic loop"), HasSubstr("junction"),
                             HasSubstr("forward"), HasSubstr("feedback")));
  EXPECT_THAT(message, ::testing::Not(HasSubstr("setpoint")));
}

TEST(DiagramBuilder, AcceptsALoopBrokenByAStatefulBlock) {
  // The same loop through an integrator-like LTI block (no direct feedthrough)
  // is not algebraic.
  DiagramBuilder b;
  b.AddBlock<Constant>("setpoint", 1.0);
  b.AddBlock<Sum>("junction", "+-");
  LinearModel lag{Eigen::MatrixXd::Constant(1, 1, -1.0),
                  Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1),
                  Eigen::MatrixXd::Zero(1, 1)};
  b.AddBlock<LinearSystem>("lag", lag, Eigen::VectorXd::Zero(1));
  b.Connect("setpoint", "y", "junction", "in0");
  b.Connect("junction", "y", "lag", "u");
  b.Connect("lag", "y", "junction", "in1");
  EXPECT_NO_THROW(b.Build());
}

TEST(DiagramBuilder, RejectsASelfLoopOfAFeedthroughBlock) {
  DiagramBuilder b;
  b.AddBlock<Gain>("echo", 1.0);
  b.Connect("echo", "y", "echo", "u");
  EXPECT_THAT(ErrorOf([&] { b.Build(); }),
              AllOf(HasSubstr("algebraic loop"), HasSubstr("echo")));
}

TEST(DiagramBuilder, RejectsAnUnconnectedInputNamingIt) {
  DiagramBuilder b;
  b.AddBlock<Gain>("lonely", 1.0);
  EXPECT_THAT(ErrorOf([&] { b.Build(); }),
              HasSubstr("input 'lonely.u' is not connected"));
}

TEST(DiagramBuilder, RejectsUnknownNamesAndMismatchedWidths) {
  DiagramBuilder b;
  b.AddBlock<Constant>("two", 2.0, 2);
  b.AddBlock<Gain>("one", 1.0, 1);
  EXPECT_THAT(ErrorOf([&] { b.Connect("two", "out", "one", "u"); }),
              AllOf(HasSubstr("no output port 'out'"), HasSubstr("it has: y")));
  EXPECT_THAT(ErrorOf([&] { b.Connect("nobody", "y", "one", "u"); }),
              HasSubstr("'nobody'"));
  EXPECT_THAT(ErrorOf([&] { b.Connect("two", "y", "one", "u"); }),
              HasSubstr("width 2"));
  EXPECT_THAT(ErrorOf([&] { b.AddBlock<Gain>("one", 3.0); }),
              HasSubstr("two blocks are named 'one'"));
}

TEST(DiagramBuilder, RejectsASecondSourceForOneInput) {
  DiagramBuilder b;
  b.AddBlock<Constant>("a", 1.0);
  b.AddBlock<Constant>("b", 2.0);
  b.AddBlock<Gain>("g", 1.0);
  b.Connect("a", "y", "g", "u");
  EXPECT_THAT(ErrorOf([&] { b.Connect("b", "y", "g", "u"); }),
              HasSubstr("already connected"));
}

TEST(Diagram, ParametersLiveInTheContextNotInTheBlock) {
  DiagramBuilder b;
  b.AddBlock<Constant>("c", 1.0);
  b.AddBlock<Gain>("g", 4.0);
  b.Connect("c", "y", "g", "u");
  auto d = b.Build();
  Context first = d->CreateDefaultContext();
  Context second = d->CreateDefaultContext();
  d->SetParameter(&second, "g", "k", -1.0);
  d->CalcOutputs(&first, nullptr);
  d->CalcOutputs(&second, nullptr);
  EXPECT_DOUBLE_EQ(d->Value(first, d->Signal("g", "y"))[0], 4.0);
  EXPECT_DOUBLE_EQ(d->Value(second, d->Signal("g", "y"))[0], -1.0);
  EXPECT_DOUBLE_EQ(d->block(d->BlockIndex("g")).default_parameters()[0], 4.0);
  EXPECT_THROW(d->SetParameter(&second, "g", "gain", 1.0),
               std::invalid_argument);
}

}  // namespace
}  // namespace adaptune::plants
