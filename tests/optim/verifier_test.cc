// The verifier (optim/include/bumpless/optim/verifier.h) against the acceptance points of
// issue 6: the corrected T_res holds on the three root cases, the mutations are falsified on
// the shipped verification set (and the counterexamples re-simulated here), the verifier's
// worst case agrees with the exact one, a failed solve is never "holds", and concurrent calls
// are safe.
#include "bumpless/optim/verifier.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "bumpless/io/verification_boxes.h"
#include "bumpless/optim/bounds_under_test.h"
#include "bumpless/core/residual.h"
#include "bumpless/core/simulator.h"
#include "small_boxes.h"
#include "verifier_mutations.h"

namespace bumpless::optim {
namespace {

using io::VerificationCase;
using io::VerificationSet;

// Starts per verification in these tests (the command's default is 8).
constexpr int kTestStarts = 4;
// Rounding threshold of a margin relative to eps_i (the verifier's: a tight bound holds).
constexpr double kTight = 1e-9;

const VerificationSet& ShippedSet() {
  static const VerificationSet set = io::ReadVerificationBoxes(
      std::filesystem::path(BUMPLESS_DATA_DIR) / "verification" / "boxes.toml", DefaultScenario());
  return set;
}

VerifierOptions TestOptions(std::uint64_t seed = 1) {
  VerifierOptions o;
  o.starts = kTestStarts;
  o.seed = seed;
  return o;
}

double Eps(const ResidualPoint& p) {
  return p.component == ResidualComponent::kPosition ? p.tolerances.eps_y : p.tolerances.eps_v;
}

// |x_i(tau)| by an independent fine re-simulation of the counterexample (here, in the test).
double ResimulatedAbs(const ResidualPoint& p) {
  constexpr int kSteps = 20000;  // fine grid over [0, tau]
  const ResidualTrajectory traj = SimulateResidual(p.load, p.x0, p.e_F, p.tau, p.tau / kSteps);
  return std::abs(traj.x.back()[static_cast<int>(p.component)]);
}

// A counterexample is admissible (|e_F| <= eps_F, inside the box, tau >= T(p)) and really
// violates the tolerance.
void ExpectConfirmedCounterexample(const ConvergenceVerification& r, const ResidualBox& box,
                                   const ConvergenceBound& bound, const std::string& what) {
  ASSERT_EQ(r.verdict, Verdict::kFalsified) << what << ": " << r.message;
  const ResidualPoint& p = r.worst;
  const double eps_F = p.tolerances.eps_F;
  for (double e : p.e_F.value) EXPECT_LE(std::abs(e), eps_F * (1.0 + 1e-12)) << what;
  EXPECT_GE(p.load.k, box.k.lo * (1.0 - 1e-12)) << what;
  EXPECT_LE(p.load.k, box.k.hi * (1.0 + 1e-12)) << what;
  EXPECT_GE(p.x0.y0, box.y0.lo - 1e-15) << what;
  EXPECT_LE(p.x0.y0, box.y0.hi + 1e-15) << what;
  EXPECT_GE(p.x0.v0, box.v0.lo - 1e-15) << what;
  EXPECT_LE(p.x0.v0, box.v0.hi + 1e-15) << what;
  const double T = bound(p.load, p.tolerances, p.x0);
  EXPECT_GE(p.tau, std::max(T, 0.0) * (1.0 - 1e-12)) << what;
  const double x_abs = ResimulatedAbs(p);
  EXPECT_GT(x_abs, Eps(p)) << what << ": the re-simulation does not confirm the violation";
  EXPECT_NEAR(Eps(p) - x_abs, r.resimulated_margin, 1e-6 * Eps(p)) << what;
  EXPECT_LT(r.resimulated_margin, 0.0) << what;
}

TEST(VerifierTest, ShippedSetCoversTheThreeRootCasesForBothModels) {
  std::set<std::pair<RootCase, ResidualModelKind>> covered;
  for (const VerificationCase& c : ShippedSet().residual) {
    const ResidualBox& b = c.box;
    for (int corner = 0; corner < 8; ++corner) {
      const double k = corner & 1 ? b.k.hi : b.k.lo;
      const double M = corner & 2 ? b.M.hi : b.M.lo;
      const double d = corner & 4 ? b.b.hi : b.b.lo;
      const double damping =
          b.damping == DampingCoordinate::kRatio ? d * 2.0 * std::sqrt(k * M) : d;
      covered.insert({ClassifyRoots({M, damping, k}), c.model});
    }
  }
  for (ResidualModelKind m : {ResidualModelKind::kSampled, ResidualModelKind::kPaper}) {
    for (RootCase rc : {RootCase::kComplex, RootCase::kDouble, RootCase::kReal}) {
      EXPECT_TRUE(covered.count({rc, m}) == 1)
          << "root case " << static_cast<int>(rc) << " model " << ToString(m);
    }
  }
}

TEST(VerifierTest, CorrectedClosedFormHoldsOnEveryShippedBox) {
  const ConvergenceBound bound = CorrectedClosedFormBound();
  for (const VerificationCase& c : ShippedSet().residual) {
    const ConvergenceVerification r = VerifyConvergenceBound(c.box, bound, TestOptions());
    const std::string what = c.box.name + " / " + std::string(ToString(c.model));
    EXPECT_EQ(r.verdict, Verdict::kHolds) << what << ": " << r.message;
    EXPECT_EQ(r.starts_converged, r.starts_total) << what;
    if (r.starts_vacuous < r.starts_total) {
      // The closed form is attained on some phases of x0 (margin 0 to rounding): >= 0 up to
      // the verifier's rounding threshold.
      EXPECT_GE(r.margin_y, -kTight * c.box.eps_y) << what;
      EXPECT_GE(r.margin_v, -kTight * c.box.eps_v) << what;
      const double eps = Eps(r.worst);
      EXPECT_GE(r.resimulated_margin, -kTight * eps) << what;
      // The continuous worst case at the same point is within the tolerance too.
      EXPECT_GE(r.envelope_margin, -kTight * eps) << what;
    }
  }
}

// bounds_under_test.h: the paper mutation equals the closed form where the roots are not
// complex, so on the double and real boxes its verification is the closed form's, copied
// (`verify --mutations` solved these four boxes twice: about 3 s of CPU). On the complex box
// it is solved. Either way the result is the mutation's own verification, point for point.
TEST(VerifierTest, ThePaperMutationIsSolvedAgainOnlyWhereItDiffersFromTheClosedForm) {
  const std::vector<NamedConvergenceBound> bounds = ConvergenceBoundsUnderTest(true);
  ASSERT_EQ(bounds.size(), 3u);
  EXPECT_TRUE(bounds[0].corrected);
  VerifierOptions o = TestOptions();
  o.starts = 2;
  int reused = 0;
  for (const VerificationCase& c : ShippedSet().residual) {
    if (c.model != ResidualModelKind::kSampled || c.box.name == "paper_tolerances") continue;
    const std::string what = c.box.name;
    const ConvergenceVerifications v = VerifyConvergenceBounds(c.box, bounds, o);
    ASSERT_EQ(v.results.size(), 3u);
    EXPECT_EQ(v.reused[1], c.box.name != "complex") << what;
    EXPECT_FALSE(v.reused[2]) << what;
    reused += v.reused[1] ? 1 : 0;
    const ConvergenceVerification own = VerifyConvergenceBound(c.box, bounds[1].bound, o);
    const ConvergenceVerification& r = v.results[1];
    EXPECT_EQ(r.verdict, own.verdict) << what;
    EXPECT_EQ(r.resimulated_margin, own.resimulated_margin) << what;
    EXPECT_EQ(r.margin, own.margin) << what;
    EXPECT_EQ(r.worst.load.k, own.worst.load.k) << what;
    EXPECT_EQ(r.worst.x0.v0, own.worst.x0.v0) << what;
    EXPECT_EQ(r.worst.tau, own.worst.tau) << what;
    EXPECT_EQ(r.starts_converged, own.starts_converged) << what;
    EXPECT_EQ(r.sub_problems.size(), own.sub_problems.size()) << what;
  }
  EXPECT_EQ(reused, 2);  // double and real
}

// Each mutation is falsified on at least one box of the shipped set (searched in file order
// until the first), with the counterexample confirmed by a re-simulation in this test.
void ExpectFalsifiedSomewhere(const ConvergenceBound& bound, const std::string& name,
                              const std::string& first = "") {
  // The box named `first` (where the mutation is expected to fail) is tried first.
  std::vector<const VerificationCase*> order;
  for (const VerificationCase& c : ShippedSet().residual) {
    if (c.box.name == first)
      order.insert(order.begin(), &c);
    else
      order.push_back(&c);
  }
  int falsified = 0;
  for (const VerificationCase* cp : order) {
    const VerificationCase& c = *cp;
    const ConvergenceVerification r = VerifyConvergenceBound(c.box, bound, TestOptions());
    if (r.verdict != Verdict::kFalsified) continue;
    ++falsified;
    ExpectConfirmedCounterexample(
        r, c.box, bound, name + " on " + c.box.name + " / " + std::string(ToString(c.model)));
    break;
  }
  EXPECT_GE(falsified, 1) << name << " was not falsified on any shipped box";
}

TEST(VerifierTest, PaperPrintedCaseOneFormulaIsFalsified) {
  ExpectFalsifiedSomewhere(PaperPrintedCaseOneBound(), "paper eq. 40/41 as printed",
                           "paper_tolerances");
}

TEST(VerifierTest, ClosedFormDividedByOnePointFiveIsFalsified) {
  ExpectFalsifiedSomewhere(ScaledBound(CorrectedClosedFormBound(), 1.0 / 1.5), "closed form / 1.5");
}

TEST(VerifierTest, DoubleRootFormOnTheW0BranchIsFalsified) {
  ExpectFalsifiedSomewhere(testing::DoubleRootLambertBound(testing::LambertBranch::kW0),
                           "double-root form on W_0", "double");
}

TEST(VerifierTest, DoubleRootFormOnTheWm1BranchIsNotFalsified) {
  // The control of the W_0 mutation: the same formula on the right branch has no
  // counterexample. (Not asserted "holds": its max(T_1, T_2) kinks make some velocity
  // sub-problems stop at the iteration limit, i.e. inconclusive.)
  const ConvergenceBound bound = testing::DoubleRootLambertBound(testing::LambertBranch::kWm1);
  int double_boxes = 0;
  for (const VerificationCase& c : ShippedSet().residual) {
    if (!(c.box.damping == DampingCoordinate::kRatio && c.box.b.lo == 1.0 && c.box.b.hi == 1.0)) {
      continue;
    }
    ++double_boxes;
    VerifierOptions o = TestOptions();
    o.starts = 2;  // keeps the test under ~30 s on a shared machine
    const ConvergenceVerification r = VerifyConvergenceBound(c.box, bound, o);
    EXPECT_NE(r.verdict, Verdict::kFalsified) << c.box.name << ": " << r.message;
    EXPECT_GE(r.resimulated_margin, -kTight * Eps(r.worst)) << c.box.name;
  }
  EXPECT_GE(double_boxes, 1);
}

TEST(VerifierTest, PaperPrintedFormulaIsFiniteWhereNoFiniteTresExists) {
  const ResidualLoad load{5.9, 100.0, 1000.0};
  const ResidualTolerances paper{1e-6, 1e-6, 1e-3};
  const ResidualState x0{1e-3, 1e-2};
  EXPECT_FALSE(ClosedFormConvergenceTime(load, paper, x0).ok());
  EXPECT_TRUE(std::isinf(CorrectedClosedFormBound()(load, paper, x0)));
  EXPECT_TRUE(std::isfinite(PaperPrintedCaseOneBound()(load, paper, x0)));
}

// A box of one point: every coordinate fixed, only tau and e_F are searched.
ResidualBox PointBox(const ResidualLoad& l, const ResidualState& x0,
                     const ResidualTolerances& tol) {
  ResidualBox b;
  b.name = "point";
  b.k = {l.k, l.k};
  b.M = {l.M, l.M};
  b.b = {l.b, l.b};
  b.y0 = {x0.y0, x0.y0};
  b.v0 = {x0.v0, x0.v0};
  b.eps_F = {tol.eps_F, tol.eps_F};
  b.eps_y = tol.eps_y;
  b.eps_v = tol.eps_v;
  return b;
}

struct PointCase {
  ResidualLoad load;
  ResidualState x0;
  ResidualTolerances tol;
};

std::vector<PointCase> PointCases() {
  const double k = 1000.0, M = 6.4;
  const double b_crit = 2.0 * std::sqrt(k * M);
  const ResidualTolerances tol{2.0e-5, 4.0e-4, 0.01};
  return {{{M, 0.6 * b_crit, k}, {4e-3, -3e-2}, tol},
          {{M, b_crit, k}, {-2e-3, 4e-2}, tol},
          {{M, 1.8 * b_crit, k}, {3e-3, 2e-2}, tol}};
}

TEST(VerifierTest, WorstCaseAgreesWithTheExactEnvelopeAtTheVerifiersTau) {
  // At the verifier's worst point (tau >= the corrected closed form), its best |x_i(tau)|
  // must be the continuous worst case E_i(tau) (WorstCaseEnvelope) within 1 %.
  constexpr double kAgreement = 0.01;
  for (const PointCase& c : PointCases()) {
    const ConvergenceVerification r = VerifyConvergenceBound(
        PointBox(c.load, c.x0, c.tol), CorrectedClosedFormBound(), TestOptions());
    ASSERT_EQ(r.verdict, Verdict::kHolds) << r.message;
    ASSERT_GT(r.worst.tau, 0.0);
    const ResidualPoint& p = r.worst;
    const double found = Eps(p) - r.resimulated_margin;
    const double exact = WorstCaseEnvelope(p.load, p.tolerances.eps_F, p.x0, p.component, p.tau);
    EXPECT_NEAR(found, exact, kAgreement * exact)
        << "zeta = " << c.load.b / (2 * std::sqrt(c.load.k * c.load.M));
    EXPECT_LE(found, exact * (1.0 + 1e-9));  // the grid's e_F is admissible: never above
  }
}

TEST(VerifierTest, VerdictSwitchesAtTheExactWorstCaseTStarWithinOnePercent) {
  // With T(p) = (1 -+ 1 %) T*(p) (ExactConvergenceTime) the verifier falsifies the shorter
  // and confirms the longer one: its boundary is T* within 1 %.
  for (const PointCase& c : PointCases()) {
    const ConvergenceTime exact = ExactConvergenceTime(c.load, c.tol, c.x0);
    ASSERT_TRUE(exact.ok());
    ASSERT_GT(exact.T, 0.0);
    const auto scaled = [](double f) -> ConvergenceBound {
      return [f](const ResidualLoad& l, const ResidualTolerances& t, const ResidualState& x) {
        return f * ExactConvergenceTime(l, t, x).T;
      };
    };
    const ResidualBox box = PointBox(c.load, c.x0, c.tol);
    const ConvergenceVerification below = VerifyConvergenceBound(box, scaled(0.99), TestOptions());
    const ConvergenceVerification above = VerifyConvergenceBound(box, scaled(1.01), TestOptions());
    EXPECT_EQ(below.verdict, Verdict::kFalsified) << below.message;
    EXPECT_EQ(above.verdict, Verdict::kHolds) << above.message;
    if (below.verdict == Verdict::kFalsified) {
      EXPECT_GE(below.worst.tau, 0.99 * exact.T * (1.0 - 1e-12));
      EXPECT_LE(below.worst.tau, exact.T * (1.0 + 1e-6));
    }
  }
}

// The Hessian of the T_res sub-problem (nested automatic differentiation, verifier.h) is
// right: on the complex-root boxes, where the bound is smooth, Newton's method alone solves
// most sub-problems in a few dozen iterations. A wrong Hessian (a sign, a missing chain-rule
// term) leaves Newton crawling to its 60-iteration cap and every solve in the quasi-Newton
// fallback.
TEST(VerifierTest, NewtonWithTheExactHessianSolvesTheComplexBoxes) {
  int cases = 0;
  for (const VerificationCase& c : ShippedSet().residual) {
    if (c.box.name != "complex") continue;
    ++cases;
    const ConvergenceVerification r =
        VerifyConvergenceBound(c.box, CorrectedClosedFormBound(), TestOptions());
    const std::string what = c.box.name + " / " + std::string(ToString(c.model));
    EXPECT_EQ(r.verdict, Verdict::kHolds) << what << ": " << r.message;
    int newton = 0, solved = 0;
    for (const SubProblemReport& s : r.sub_problems) {
      if (s.status == SolveStatus::kVacuous) continue;
      ++solved;
      if (IsConverged(s.status) && !s.quasi_newton) {
        ++newton;
        EXPECT_EQ(s.exact_hessian_iterations, s.iterations) << what;
        EXPECT_LE(s.iterations, 60) << what;
      }
    }
    EXPECT_GE(2 * newton, solved) << what << ": " << newton << " of " << solved
                                  << " sub-problems solved by Newton alone";
  }
  EXPECT_EQ(cases, 2);  // sampled and paper
}

TEST(VerifierTest, IterationLimitOfOneIsInconclusiveNeverHolds) {
  VerifierOptions o = TestOptions();
  o.max_iterations = 1;
  const VerificationCase& c = ShippedSet().residual.front();
  const ConvergenceVerification r = VerifyConvergenceBound(c.box, CorrectedClosedFormBound(), o);
  EXPECT_EQ(r.verdict, Verdict::kInconclusive) << r.message;
  EXPECT_EQ(r.status, SolveStatus::kIterationLimit) << r.status_message;
  EXPECT_EQ(r.starts_converged, 0);
  EXPECT_NE(r.status_message.find("Maximum_Iterations_Exceeded"), std::string::npos)
      << r.status_message;
  for (const SubProblemReport& s : r.sub_problems) EXPECT_FALSE(IsConverged(s.status));

  const PeakGainVerification k =
      VerifyPeakGains(*ShippedSet().peak_gains, ComputedPeakGainBound(), o);
  EXPECT_NE(k.verdict, Verdict::kHolds) << k.message;
}

TEST(VerifierTest, DeterministicForASeedAndTheSeedIsEchoed) {
  const VerificationCase& c = ShippedSet().residual.front();
  const ConvergenceVerification a =
      VerifyConvergenceBound(c.box, CorrectedClosedFormBound(), TestOptions(7));
  const ConvergenceVerification b =
      VerifyConvergenceBound(c.box, CorrectedClosedFormBound(), TestOptions(7));
  EXPECT_EQ(a.options.seed, 7u);
  EXPECT_EQ(a.margin_y, b.margin_y);
  EXPECT_EQ(a.margin_v, b.margin_v);
  EXPECT_EQ(a.worst.tau, b.worst.tau);
  EXPECT_EQ(a.worst.load.k, b.worst.load.k);
}

TEST(VerifierTest, PeakGainsHoldAndAShrunkenKappaIsFalsified) {
  const PeakGainBox& box = *ShippedSet().peak_gains;
  const PeakGainVerification ok = VerifyPeakGains(box, ComputedPeakGainBound(), TestOptions());
  EXPECT_EQ(ok.verdict, Verdict::kHolds) << ok.message;
  EXPECT_GE(ok.resimulated_margin, -kTight * ok.worst.bound);
  EXPECT_EQ(ok.starts_converged, ok.starts_total);
  // kappa_* are sups (PeakGain): the verifier attains the bound along one coordinate.
  EXPECT_LT(ok.relative_margin, 1e-3) << ok.message;
  // The work (issue 15), robust to load: every orthant is solved by Newton with the exact
  // Hessian (a wrong Hessian stalls Newton, which then falls back to quasi-Newton, at three
  // times the cost per iteration), in about 14 iterations per sub-problem (measured: 881
  // for 8 starts x 8 orthants with the Hessian, 1063 by quasi-Newton).
  int iterations = 0, quasi_newton = 0;
  for (const SubProblemReport& s : ok.sub_problems) {
    iterations += s.iterations;
    quasi_newton += s.quasi_newton ? 1 : 0;
  }
  EXPECT_EQ(quasi_newton, 0);
  EXPECT_LE(iterations, 20 * static_cast<int>(ok.sub_problems.size()));

  const PeakGainBound shrunk = [](const PlantParams& p, const PositionGains& g) {
    PeakGains k = ComputePeakGains(p, g);
    k.kappa_y *= 0.8;
    k.kappa_v *= 0.8;
    k.kappa_F *= 0.8;
    return k;
  };
  const PeakGainVerification bad = VerifyPeakGains(box, shrunk, TestOptions());
  ASSERT_EQ(bad.verdict, Verdict::kFalsified) << bad.message;
  // Re-simulate the counterexample here: the transient exceeds the shrunken bound.
  PlantParams plant = box.plant;
  plant.k = bad.worst.k;
  const PositionErrorSystem sys = BuildPositionErrorSystem(plant, box.gains);
  const Eigen::Vector3d e0 =
      sys.d_y * bad.worst.y + sys.d_v * bad.worst.v + sys.d_F * bad.worst.e_F;
  const Eigen::Matrix3d E = (sys.A_e * bad.worst.t).exp();
  const double output = sys.C.dot(E * e0);
  const PeakGains k = shrunk(plant, box.gains);
  const double bound = k.kappa_y * std::abs(bad.worst.y) + k.kappa_v * std::abs(bad.worst.v) +
                       k.kappa_F * std::abs(bad.worst.e_F);
  EXPECT_GT(std::abs(output), bound);
  EXPECT_NEAR(bound - std::abs(output), bad.resimulated_margin, 1e-6 * bound);
}

TEST(VerifierTest, InvalidInputThrowsNamingTheField) {
  ResidualBox box = ShippedSet().residual.front().box;
  box.k = {2000.0, 1000.0};
  try {
    VerifyConvergenceBound(box, CorrectedClosedFormBound());
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "box.k.hi: must be >= k.lo (got 1000)");
  }
  VerifierOptions o;
  o.starts = 0;
  try {
    VerifyConvergenceBound(ShippedSet().residual.front().box, CorrectedClosedFormBound(), o);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "options.starts: must be >= 1 (got 0)");
  }
  o = VerifierOptions{};
  o.exact_hessian_iterations = -1;
  try {
    VerifyConvergenceBound(ShippedSet().residual.front().box, CorrectedClosedFormBound(), o);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "options.exact_hessian_iterations: must be >= 0 (got -1)");
  }
  try {
    detail::EvaluateSubProblem(ShippedSet().residual.front().box, CorrectedClosedFormBound(),
                               VerifierOptions{}, 4, {});
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "sub_problem: must be 0, 1, 2 or 3 (got 4)");
  }
}

// ---------------------------------------------------------------------------------------------
// Eight threads at once. Ipopt 3.11 crashes when two threads solve at once, and one such crash
// exited 0: the case runs in a child process (this binary, filtered to the disabled test
// below), which writes a token to a marker file only after every thread's result was checked.
// The parent requires both a zero exit status and the token.

constexpr const char* kMarkerEnv = "BUMPLESS_VERIFIER_MARKER";
constexpr const char* kToken = "eight-threads-ok";

TEST(VerifierThreadsChild, DISABLED_EightThreadsAtOnce) {
  const char* marker = std::getenv(kMarkerEnv);
  ASSERT_NE(marker, nullptr) << "run by VerifierTest.EightThreadsCallingTheVerifierAtOnce";
  // A one-point box (about 0.3 s per verification): the case is the concurrency, not the box.
  const PointCase pc = PointCases().front();
  const ResidualBox box = PointBox(pc.load, pc.x0, pc.tol);
  VerifierOptions o = TestOptions();
  o.starts = 2;
  const ConvergenceBound bound = CorrectedClosedFormBound();
  const ConvergenceVerification reference = VerifyConvergenceBound(box, bound, o);
  constexpr int kThreads = 8;
  std::vector<ConvergenceVerification> results(kThreads);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back(
        [&, i] { results[static_cast<size_t>(i)] = VerifyConvergenceBound(box, bound, o); });
  }
  for (std::thread& t : threads) t.join();
  bool all_equal = true;
  for (const ConvergenceVerification& r : results) {
    EXPECT_EQ(r.verdict, reference.verdict) << r.message;
    EXPECT_EQ(r.margin_y, reference.margin_y);
    EXPECT_EQ(r.margin_v, reference.margin_v);
    all_equal = all_equal && r.verdict == reference.verdict && r.margin_y == reference.margin_y &&
                r.margin_v == reference.margin_v;
  }
  ASSERT_EQ(reference.verdict, Verdict::kHolds) << reference.message;
  ASSERT_TRUE(all_equal);
  std::ofstream(marker) << kToken;
}

TEST(VerifierTest, EightThreadsCallingTheVerifierAtOnce) {
  const std::filesystem::path marker = std::filesystem::temp_directory_path() /
                                       ("bumpless-verifier-marker-" + std::to_string(::getpid()));
  std::filesystem::remove(marker);
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::string command = std::string(kMarkerEnv) + "='" + marker.string() + "' '" + self +
                              "' --gtest_also_run_disabled_tests "
                              "--gtest_filter=VerifierThreadsChild.DISABLED_EightThreadsAtOnce "
                              "> /dev/null 2>&1";
  const int status = std::system(command.c_str());
  ASSERT_NE(status, -1);
  EXPECT_TRUE(WIFEXITED(status)) << "the child did not exit normally (status " << status << ")";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::ifstream in(marker);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, kToken) << "the child exited without writing its success token";
  std::filesystem::remove(marker);
}

}  // namespace
}  // namespace bumpless::optim

namespace bumpless::optim {
namespace {

// A smooth stand-in for the bound (no kinks, unlike a max over components), so that central
// differences of the gradient are accurate everywhere.
ConvergenceBound SmoothBound() {
  return [](const ResidualLoad& load, const ResidualTolerances& tol, const ResidualState& x0) {
    return 0.05 * std::sqrt(load.M / load.k * 1000.0) *
               (1.0 + 10.0 * x0.y0 * x0.y0 + 0.5 * x0.v0 * x0.v0 + load.b * 1e-3) +
           0.1 * tol.eps_F;
  };
}

// Every entry of the Hessian that Ipopt is given equals the central difference of the exact
// gradient, on each root case (the complex, double and real branches of the discretisation,
// the series near the double root included), for both components and signs.
// Both formulations: the weights as variables (7 + N) and eliminated (7; the Hessian of the
// piece w(q), which is constant between sign changes of g: a step of 1e-6 crosses none here).
TEST(VerifierTest, SubProblemHessianMatchesDifferencesOfTheGradient) {
  for (const WeightFormulation formulation :
       {WeightFormulation::kVariables, WeightFormulation::kEliminated}) {
    for (const VerificationCase& c : ShippedSet().residual) {
      if (c.box.name == "paper_tolerances") continue;
      const std::string what =
          c.box.name + " / " + std::string(ToString(c.model)) +
          (formulation == WeightFormulation::kEliminated ? " / eliminated" : " / variables");
      VerifierOptions o = TestOptions();
      o.intervals = 8;  // small N: the test is about the formulae, not the grid
      o.weights = formulation;
      const ConvergenceBound bound = SmoothBound();
      const int N = detail::SubProblemIntervals(c.box, bound, o);
      const size_t n =
          static_cast<size_t>(formulation == WeightFormulation::kEliminated ? 7 : 7 + N);
      std::mt19937_64 rng(3);
      std::uniform_real_distribution<double> unit(0.05, 0.95);
      for (int sub = 0; sub < 4; ++sub) {
        std::vector<double> z(n);
        for (size_t i = 0; i < 7; ++i) z[i] = unit(rng);
        for (size_t i = 7; i < n; ++i) z[i] = 2.0 * unit(rng) - 1.0;
        const detail::SubProblemDerivatives d = detail::EvaluateSubProblem(c.box, bound, o, sub, z);
        ASSERT_TRUE(d.ok) << what;
        double scale = 0.0;
        for (double h : d.hessian) scale = std::max(scale, std::abs(h));
        ASSERT_GT(scale, 0.0) << what;
        constexpr double kStep = 1e-6;
        for (size_t col = 0; col < n; ++col) {
          std::vector<double> up = z, down = z;
          up[col] += kStep;
          down[col] -= kStep;
          const detail::SubProblemDerivatives a =
              detail::EvaluateSubProblem(c.box, bound, o, sub, up);
          const detail::SubProblemDerivatives b =
              detail::EvaluateSubProblem(c.box, bound, o, sub, down);
          ASSERT_TRUE(a.ok && b.ok) << what;
          for (size_t row = 0; row < n; ++row) {
            const double fd = (a.gradient[row] - b.gradient[row]) / (2.0 * kStep);
            // The bound's own second derivatives are differences too (step 1e-4): 1e-4 of the
            // largest entry covers both.
            EXPECT_NEAR(d.hessian[row * n + col], fd, 1e-4 * scale)
                << what << ", sub-problem " << sub << ", H(" << row << ", " << col << ")";
          }
        }
      }
    }
  }
}

// The elimination of the weights (verifier.h, 1.): at a point (p, s_tau), the eliminated
// objective is the minimum over w in [-1, 1]^N of the weights-as-variables objective (f is
// minus the violation), attained at the returned sign vector w(q): f with those weights is the
// same number, no single flipped weight and no random w gives a smaller f, and the gradient is
// that of the full objective in (p, s_tau) at w(q). Fails with a wrong sign rule (w = sign(g)
// instead of sign(s g), or the signs of eps_F g at eps_F = 0).
TEST(VerifierTest, EliminatedWeightsAreTheInnerMaximumOverTheWeightBox) {
  int checked = 0;
  for (const VerificationCase& c : ShippedSet().residual) {
    if (c.box.name == "paper_tolerances") continue;
    const std::string what = c.box.name + " / " + std::string(ToString(c.model));
    VerifierOptions reduced = TestOptions(), full = TestOptions();
    reduced.weights = WeightFormulation::kEliminated;
    full.weights = WeightFormulation::kVariables;
    const ConvergenceBound bound = CorrectedClosedFormBound();
    const int N = detail::SubProblemIntervals(c.box, bound, full);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int point = 0; point < 4; ++point) {
      std::vector<double> head(7);
      for (double& u : head) u = unit(rng);
      if (point == 0) head[5] = 0.0;  // eps_F at its lower end, 0 N: the signs still matter
      for (int sub = 0; sub < 4; ++sub) {
        const detail::SubProblemDerivatives r =
            detail::EvaluateSubProblem(c.box, bound, reduced, sub, head);
        if (!r.ok) continue;
        ASSERT_EQ(r.weights.size(), static_cast<size_t>(N)) << what;
        std::vector<double> z = head;
        z.insert(z.end(), r.weights.begin(), r.weights.end());
        const detail::SubProblemDerivatives at =
            detail::EvaluateSubProblem(c.box, bound, full, sub, z);
        ASSERT_TRUE(at.ok) << what;
        const double scale = std::max(1.0, std::abs(r.f));
        EXPECT_NEAR(at.f, r.f, 1e-12 * scale) << what << ", sub-problem " << sub;
        for (size_t i = 0; i < 7; ++i) {
          EXPECT_NEAR(at.gradient[i], r.gradient[i], 1e-9 * std::max(1.0, std::abs(r.gradient[i])))
              << what << ", sub-problem " << sub << ", df/dz_" << i;
        }
        for (int j = point; j < N; j += 5) {  // a fifth of the weights per point
          std::vector<double> flipped = z;
          double& w = flipped[static_cast<size_t>(7 + j)];
          w = w == 0.0 ? 1.0 : -w;
          const detail::SubProblemDerivatives f =
              detail::EvaluateSubProblem(c.box, bound, full, sub, flipped);
          EXPECT_GE(f.f, r.f - 1e-12 * scale) << what << ", sub-problem " << sub << ", w_" << j;
        }
        for (int draw = 0; draw < 4; ++draw) {
          std::vector<double> random = head;
          for (int j = 0; j < N; ++j) random.push_back(2.0 * unit(rng) - 1.0);
          const detail::SubProblemDerivatives f =
              detail::EvaluateSubProblem(c.box, bound, full, sub, random);
          EXPECT_GE(f.f, r.f - 1e-12 * scale) << what << ", sub-problem " << sub;
        }
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 48) << "points where the bound claims a finite T";
}

// The same optimum in both formulations, from the same starts: the minimum re-simulated margins
// (position and velocity) of the closed form / 1.5 (falsified on every box, so the optimum is
// a definite violation, not a tight 0) on the complex, double and real boxes, as shipped and
// with eps_F fixed at its 0.01 N (so that the eliminated forced part eps_F sum |g_j| is in
// the optimum: as shipped, the worst points have eps_F ~ 1e-10 N). Ipopt solves the 7 + N
// variable problem and the 7 variable one independently. A wrong reduction (a missing or
// wrong inner maximum) finds less violation than the reference: the eliminated margins must
// be at most the reference's, and equal to 1e-4 relative in all but one of the 12 (measured:
// 11 agree to 1e-6; on real / sampled with eps_F fixed the reference stops at a position
// margin of +2.9e-5 m where the eliminated problem finds -4.5e-4 m).
TEST(VerifierTest, EliminatedAndVariableWeightsFindTheSameWorstCase) {
  const ConvergenceBound bound = ScaledBound(CorrectedClosedFormBound(), 1.0 / 1.5);
  int cases = 0, equal = 0, compared = 0;
  for (const VerificationCase& c : ShippedSet().residual) {
    if (c.box.name == "paper_tolerances" || c.model != ResidualModelKind::kSampled) continue;
    for (const bool forced : {false, true}) {
      ResidualBox box = c.box;
      if (forced) box.eps_F = {box.eps_F.hi, box.eps_F.hi};
      const std::string what =
          c.box.name + " / " + std::string(ToString(c.model)) + (forced ? " / eps_F fixed" : "");
      VerifierOptions reduced = TestOptions(), full = TestOptions();
      reduced.weights = WeightFormulation::kEliminated;
      full.weights = WeightFormulation::kVariables;
      const ConvergenceVerification a = VerifyConvergenceBound(box, bound, reduced);
      const ConvergenceVerification b = VerifyConvergenceBound(box, bound, full);
      EXPECT_EQ(a.verdict, Verdict::kFalsified) << what << ": " << a.message;
      EXPECT_EQ(b.verdict, Verdict::kFalsified) << what << ": " << b.message;
      for (const auto& [eliminated, variables] :
           {std::pair{a.margin_y, b.margin_y}, std::pair{a.margin_v, b.margin_v}}) {
        const double tol = 1e-4 * std::abs(variables);
        EXPECT_LE(eliminated, variables + tol) << what;
        ++compared;
        if (std::abs(eliminated - variables) <= tol) ++equal;
      }
      ++cases;
    }
  }
  EXPECT_EQ(cases, 6);
  EXPECT_GE(equal, compared - 1) << equal << " of " << compared << " margins agree";
}

// The one derivation of a box's fields from a bench (commissioning's boxes, a box file's
// omitted keys): it sets what it is asked to, from the hull and the tolerances over k, and
// leaves every other field as it was.
TEST(DeriveResidualBoxTest, DerivesTheLoadAndTheTolerancesAskedForAndNothingElse) {
  const Scenario s = DefaultScenario();
  const double y_sp = 0.05;
  ResidualBox box;
  box.k = {800.0, 1200.0};
  box.M = {1.0, 2.0};
  box.b = {3.0, 4.0};
  box.y0 = {-0.01, 0.01};
  box.eps_y = 7.0;
  box.eps_v = 8.0;
  ResidualBoxDerivation d;
  d.y_sp = y_sp;
  d.F_tol = s.switching.F_tol;
  d.eps_F_reserved = s.switching.eps_F;
  d.tolerances = false;
  ResidualBox load = box;
  DeriveResidualBox(load, s.plant, s.controller, d);
  const LoadHull hull =
      ResidualLoadHull(s.plant, s.controller, ResidualModelKind::kSampled, box.k, y_sp);
  EXPECT_EQ(load.M.lo, hull.M.lo);
  EXPECT_EQ(load.M.hi, hull.M.hi);
  EXPECT_EQ(load.b.lo, hull.b.lo);
  EXPECT_EQ(load.b.hi, hull.b.hi);
  EXPECT_EQ(load.eps_y, 7.0);
  EXPECT_EQ(load.eps_v, 8.0);
  EXPECT_EQ(load.y0.hi, 0.01);
  d.load = false;
  d.tolerances = true;
  ResidualBox tolerances = box;
  DeriveResidualBox(tolerances, s.plant, s.controller, d);
  const ResidualTolerances tol =
      TolerancesOverStiffness(s.plant, s.controller, ResidualModelKind::kSampled, box.k, y_sp,
                              s.switching.F_tol, s.switching.eps_F);
  EXPECT_EQ(tolerances.eps_y, tol.eps_y);
  EXPECT_EQ(tolerances.eps_v, tol.eps_v);
  EXPECT_EQ(tolerances.M.lo, 1.0);
  EXPECT_EQ(tolerances.b.hi, 4.0);
  // The reserve is the caller's: none leaves the whole budget to eps_y, eps_v.
  d.eps_F_reserved = 0.0;
  ResidualBox unreserved = box;
  DeriveResidualBox(unreserved, s.plant, s.controller, d);
  EXPECT_GT(unreserved.eps_y, tolerances.eps_y);
}

}  // namespace
}  // namespace bumpless::optim

namespace bumpless::optim {
namespace {

TEST(VerifySetTest, EveryBoxUnderEveryBoundBoundMajorAndThePeakGains) {
  // The small box, and a second one beside it (stiffer), so that the layout shows.
  const io::VerificationSet set = io::ReadVerificationBoxesString(::bumpless::testing::kSmallBoxes,
                                                                  "small.toml", DefaultScenario());
  ASSERT_EQ(set.residual.size(), 1u);
  VerificationSetOptions o;
  o.residual = {set.residual[0].box, set.residual[0].box};
  o.residual[1].name = "stiffer";
  o.residual[1].k = {2e3, 3e3};
  o.peak_gains = set.peak_gains;
  o.mutations = true;
  o.options.starts = 2;
  const VerificationSetResult r = VerifySet(o);
  ASSERT_EQ(r.bounds.size(), 3u);
  EXPECT_TRUE(r.bounds[0].corrected);
  ASSERT_EQ(r.residual.size(), 6u);
  // Each box's verifications, solved alone, are the set's at [bound * boxes + box].
  for (std::size_t c = 0; c < 2; ++c) {
    const ConvergenceVerifications alone =
        VerifyConvergenceBounds(o.residual[c], r.bounds, o.options);
    for (std::size_t b = 0; b < 3; ++b) {
      const ConvergenceVerification& v = r.residual[b * 2 + c];
      EXPECT_EQ(v.verdict, alone.results[b].verdict) << b << " " << c;
      EXPECT_EQ(v.resimulated_margin, alone.results[b].resimulated_margin) << b << " " << c;
      EXPECT_EQ(v.worst.load.k, alone.results[b].worst.load.k) << b << " " << c;
    }
  }
  ASSERT_TRUE(r.peak_gains.has_value());
  const PeakGainVerification kappa =
      VerifyPeakGains(*o.peak_gains, ComputedPeakGainBound(), o.options);
  EXPECT_EQ(r.peak_gains->verdict, kappa.verdict);
  EXPECT_EQ(r.peak_gains->resimulated_margin, kappa.resimulated_margin);
  EXPECT_EQ(r.friction_bounds.size(), 2u);
  EXPECT_TRUE(r.friction.empty());
  EXPECT_TRUE(r.simulation.empty());
  // The corrected bound holds on both boxes, and so do the peak gains.
  EXPECT_TRUE(r.residual[0].ok() && r.residual[1].ok());
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.message, "every corrected bound holds");
}

TEST(VerifySetTest, TheVerdictIsTheCorrectedBoundsAndThePeakGainsOnly) {
  VerificationSetResult r;
  r.bounds = ConvergenceBoundsUnderTest(true);        // corrected, then two mutations
  r.friction_bounds = FrictionBoundsUnderTest(true);  // corrected, then one mutation
  r.residual.resize(r.bounds.size() * 2);             // two boxes
  r.friction.resize(r.friction_bounds.size() * 3);    // three friction boxes
  for (ConvergenceVerification& v : r.residual) v.verdict = Verdict::kHolds;
  for (FrictionVerification& v : r.friction) v.verdict = Verdict::kHolds;
  EXPECT_TRUE(r.ok());
  r.residual[1 * 2 + 1].verdict = Verdict::kFalsified;  // a mutation: not judged
  r.residual[2 * 2 + 0].verdict = Verdict::kInconclusive;
  r.friction[1 * 3 + 2].verdict = Verdict::kFalsified;
  EXPECT_TRUE(r.ok());
  VerificationSetResult t = r;
  t.residual[0 * 2 + 1].verdict = Verdict::kInconclusive;  // the corrected T_res on box 1
  EXPECT_FALSE(t.ok());
  t = r;
  t.friction[0 * 3 + 2].verdict = Verdict::kFalsified;  // the corrected friction bound, box 2
  EXPECT_FALSE(t.ok());
  t = r;
  t.peak_gains.emplace();
  t.peak_gains->verdict = Verdict::kHolds;
  EXPECT_TRUE(t.ok());
  t.peak_gains->verdict = Verdict::kInconclusive;
  EXPECT_FALSE(t.ok());
}

TEST(VerifySetTest, InvalidSearchOptionsNameTheirField) {
  const auto path = [](VerificationSetOptions o) {
    try {
      VerifySet(o);
    } catch (const FieldError& e) {
      return e.path();
    }
    return std::string("(accepted)");
  };
  VerificationSetOptions o;
  o.options.starts = 0;
  EXPECT_EQ(path(o), "verify.options.starts");
  o = {};
  o.options.max_iterations = 0;
  EXPECT_EQ(path(o), "verify.options.max_iterations");
  EXPECT_EQ(path({}), "(accepted)");  // nothing to verify
}

// verify prints "tight" where ConvergenceVerification::tight() holds: the re-simulated margin is
// rounding, within kConfirmRelative of the worst component's own tolerance.
TEST(ConvergenceVerificationTest, TightMeansAMarginWithinRoundingOfTheWorstComponentsTolerance) {
  ConvergenceVerification r;
  r.worst.tolerances.eps_y = 1e-3;  // [m]
  r.worst.tolerances.eps_v = 1e-1;  // [m/s]
  r.worst.component = ResidualComponent::kPosition;
  r.resimulated_margin = -0.5 * kConfirmRelative * 1e-3;
  EXPECT_TRUE(r.tight());
  r.resimulated_margin = 2.0 * kConfirmRelative * 1e-3;
  EXPECT_FALSE(r.tight());
  // The same margin is rounding against the larger eps_v of a velocity point.
  r.worst.component = ResidualComponent::kVelocity;
  EXPECT_TRUE(r.tight());
}

}  // namespace
}  // namespace bumpless::optim
