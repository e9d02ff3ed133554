// White box: the Ipopt adapter's Newton-then-quasi-Newton strategy (ipopt_adapter.h) on a
// problem with a known solution, the bounded Rosenbrock valley
//   f(x, y) = (1 - x)^2 + 100 (y - x^2)^2,  -2 <= x, y <= 2,  minimum 0 at (1, 1).
#include "ipopt_adapter.h"

#include <cmath>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace bumpless::optim::detail {
namespace {

class Rosenbrock final : public SmoothBoxProblem {
 public:
  // hessian_sign = -1 gives a wrong Hessian (the negated one): Newton cannot converge with it.
  explicit Rosenbrock(bool with_hessian, double hessian_sign = 1.0)
      : with_hessian_(with_hessian), hessian_sign_(hessian_sign) {}

  int Dimension() const override { return 2; }
  void Bounds(std::vector<double>& lo, std::vector<double>& hi) const override {
    lo = {-2.0, -2.0};
    hi = {2.0, 2.0};
  }
  bool Evaluate(const double* z, double& f, double* gradient) override {
    const double x = z[0], y = z[1];
    f = (1.0 - x) * (1.0 - x) + 100.0 * (y - x * x) * (y - x * x);
    gradient[0] = -2.0 * (1.0 - x) - 400.0 * x * (y - x * x);
    gradient[1] = 200.0 * (y - x * x);
    return true;
  }
  std::vector<std::pair<int, int>> HessianStructure() const override {
    if (!with_hessian_) return {};
    return {{0, 0}, {1, 0}, {1, 1}};
  }
  bool EvaluateHessian(const double* z, double* values) override {
    ++hessian_evaluations;
    const double x = z[0], y = z[1];
    values[0] = hessian_sign_ * (2.0 - 400.0 * (y - x * x) + 800.0 * x * x);
    values[1] = hessian_sign_ * (-400.0 * x);
    values[2] = hessian_sign_ * 200.0;
    return true;
  }
  int hessian_evaluations = 0;

 private:
  bool with_hessian_;
  double hessian_sign_;
};

const std::vector<double> kStart = {-1.2, 1.0};

TEST(IpoptAdapterTest, NewtonWithTheExactHessianConvergesAlone) {
  Rosenbrock problem(/*with_hessian=*/true);
  IpoptSettings s;
  s.max_iterations = 200;
  s.exact_hessian_iterations = 60;
  const IpoptSolveResult r = SolveWithIpopt(problem, kStart, s);
  EXPECT_TRUE(r.converged()) << r.message;
  EXPECT_FALSE(r.quasi_newton);
  EXPECT_EQ(r.exact_hessian_iterations, r.iterations);
  EXPECT_GT(problem.hessian_evaluations, 0);
  ASSERT_EQ(r.z.size(), 2u);
  EXPECT_NEAR(r.z[0], 1.0, 1e-5);
  EXPECT_NEAR(r.z[1], 1.0, 1e-5);
}

TEST(IpoptAdapterTest, AFailedNewtonSolveFallsBackToQuasiNewtonWithTheIterationsLeft) {
  // Three Newton iterations cannot reach the minimum from (-1.2, 1): the quasi-Newton solve
  // then starts again from the start and converges.
  Rosenbrock problem(/*with_hessian=*/true);
  IpoptSettings s;
  s.max_iterations = 300;
  s.exact_hessian_iterations = 3;
  const IpoptSolveResult r = SolveWithIpopt(problem, kStart, s);
  EXPECT_TRUE(r.converged()) << r.message;
  EXPECT_TRUE(r.quasi_newton);
  EXPECT_EQ(r.exact_hessian_iterations, 3);
  EXPECT_GT(r.iterations, 3);
  EXPECT_LE(r.iterations, 300);
  EXPECT_NE(r.message.find("quasi-Newton after 3 exact-Hessian iterations"), std::string::npos)
      << r.message;
  EXPECT_NEAR(r.z[0], 1.0, 1e-3);
  EXPECT_NEAR(r.z[1], 1.0, 1e-3);
}

TEST(IpoptAdapterTest, AWrongHessianStillEndsConvergedThroughTheFallback) {
  Rosenbrock problem(/*with_hessian=*/true, /*hessian_sign=*/-1.0);
  IpoptSettings s;
  s.max_iterations = 300;
  s.exact_hessian_iterations = 20;
  const IpoptSolveResult r = SolveWithIpopt(problem, kStart, s);
  EXPECT_TRUE(r.converged()) << r.message;
  EXPECT_TRUE(r.quasi_newton);
  EXPECT_NEAR(r.z[0], 1.0, 1e-3);
}

TEST(IpoptAdapterTest, WithoutAHessianOrWithNewtonOffOnlyQuasiNewtonRuns) {
  for (const bool with_hessian : {false, true}) {
    Rosenbrock problem(with_hessian);
    IpoptSettings s;
    s.max_iterations = 300;
    s.exact_hessian_iterations = with_hessian ? 0 : 60;
    const IpoptSolveResult r = SolveWithIpopt(problem, kStart, s);
    EXPECT_TRUE(r.converged()) << r.message;
    EXPECT_TRUE(r.quasi_newton);
    EXPECT_EQ(r.exact_hessian_iterations, 0);
    EXPECT_EQ(problem.hessian_evaluations, 0);
  }
}

TEST(IpoptAdapterTest, TheIterationLimitCoversBothSolves) {
  Rosenbrock problem(/*with_hessian=*/true);
  IpoptSettings s;
  s.max_iterations = 1;
  s.exact_hessian_iterations = 60;
  const IpoptSolveResult r = SolveWithIpopt(problem, kStart, s);
  EXPECT_EQ(r.outcome, IpoptOutcome::kIterationLimit) << r.message;
  EXPECT_FALSE(r.quasi_newton);  // no iteration left for it
  EXPECT_EQ(r.iterations, 1);
}

// The adapter replaces libipopt's getrusage clocks (ipopt_adapter.cc: about 20 % of `bumpless
// verify`'s CPU time). If libipopt's calls stop reaching the replacements (a link change, a
// removed definition), no call is counted and this fails.
TEST(IpoptAdapterTest, IpoptsTimersCallTheAdaptersClockNotGetrusage) {
  Rosenbrock problem(/*with_hessian=*/true);
  const long before = IpoptClockCallsForTesting();
  const IpoptSolveResult r = SolveWithIpopt(problem, kStart, IpoptSettings{});
  EXPECT_TRUE(r.converged()) << r.message;
  EXPECT_GT(IpoptClockCallsForTesting() - before, r.iterations);
}

// MUMPS's per-call size walk of a save file (DMUMPS_COMPUTE_MEMORY_SAVE) reaches the adapter's
// replacement, at least once per factorisation and once per solve, and the solve is unchanged
// in substance: Rosenbrock's minimum (1, 1) to Ipopt's tolerance. It fails when the definition
// is renamed or no longer exported from the program (MUMPS's own walk runs again).
TEST(IpoptAdapterTest, MumpsSaveFileSizeWalkCallsTheAdaptersReplacement) {
  Rosenbrock problem(/*with_hessian=*/true);
  const long before = MumpsMemorySaveCallsForTesting();
  const IpoptSolveResult r = SolveWithIpopt(problem, kStart, IpoptSettings{});
  ASSERT_TRUE(r.converged()) << r.message;
  EXPECT_GE(MumpsMemorySaveCallsForTesting() - before, 2L * r.iterations);
  ASSERT_EQ(r.z.size(), 2u);
  EXPECT_NEAR(r.z[0], 1.0, 1e-6);
  EXPECT_NEAR(r.z[1], 1.0, 1e-6);
}

// Ipopt's own max_cpu_time reads the replaced clock (always 0): the adapter's check stops both
// solves instead.
TEST(IpoptAdapterTest, TheCpuTimeLimitStillStopsBothSolves) {
  Rosenbrock problem(/*with_hessian=*/true);
  IpoptSettings s;
  s.max_cpu_time = 0.0;  // the CPU clock has moved on by the first iteration
  const IpoptSolveResult r = SolveWithIpopt(problem, kStart, s);
  EXPECT_EQ(r.outcome, IpoptOutcome::kCpuTimeLimit) << r.message;
  EXPECT_TRUE(r.quasi_newton);
  EXPECT_LE(r.iterations, 2);
}

}  // namespace
}  // namespace bumpless::optim::detail
