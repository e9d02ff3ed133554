// Private adapter between the verifier and Ipopt 3.11 (DESIGN.md sections 7 and 10).
//
// A bound-constrained smooth problem
//
//   minimise f(z)  subject to  lo <= z <= hi   (no other constraints)
//
// is solved by Ipopt's interior-point method, MUMPS (the only linear solver of Debian's build),
// no output (no console journal, print_level 0, sb yes) and no options file. The adapter never
// lets an exception cross Ipopt's callbacks: a throwing or non-finite evaluation is reported to
// Ipopt as an evaluation error (it then shortens the step) and counted.
//
// Hessian. A problem that gives the Hessian of f (HessianStructure non-empty) is first solved
// with it (hessian_approximation exact: one sparse factorisation per iteration, Newton's
// convergence), for at most IpoptSettings::exact_hessian_iterations iterations. Newton's model
// is poor where f has kinks or a flat ridge (a bound attained along a manifold, a bound's
// max over components): Ipopt then regularises the Hessian heavily and crawls. Such a solve is
// restarted from the same start with Ipopt's limited-memory quasi-Newton approximation for the
// iterations left, which is robust there but slower per iteration (its low-rank update costs a
// dozen MUMPS solves per iteration, and Ipopt's fixed cost per MUMPS call, not f, dominates)
// and needs more of them. Without a Hessian only the quasi-Newton solve runs.
//
// Clocks. Ipopt 3.11's timers call getrusage about 100 times per iteration; the adapter
// replaces libipopt's Ipopt::CpuTime and Ipopt::SysTime in the process (ipopt_adapter.cc) and
// enforces IpoptSettings::max_cpu_time itself, once per iteration.
//
// MUMPS's save-file size. MUMPS 5 walks its whole instance by component name after every
// factorisation and solve to fill two informative sizes of its save/restore feature, which
// Ipopt does not use; the adapter replaces that routine too (ipopt_adapter.cc): the factors and
// solutions are unchanged, the walk was 31 % of `bumpless verify --no-simulation`.
//
// Thread safety: Ipopt 3.11 with MUMPS is not thread-safe (two threads solving at once crash,
// one such crash exited 0). Every solve holds one process-wide mutex from the creation of the
// IpoptApplication to its destruction, so concurrent callers are serialised. Parallel
// verification has to use processes.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace bumpless::optim::detail {

/// The problem as the adapter sees it. Implementations must not throw from Evaluate (the
/// adapter catches anyway and reports an evaluation error).
class SmoothBoxProblem {
 public:
  virtual ~SmoothBoxProblem() = default;
  virtual int Dimension() const = 0;
  /// Bounds, both of size Dimension(); lo[i] == hi[i] fixes z[i].
  virtual void Bounds(std::vector<double>& lo, std::vector<double>& hi) const = 0;
  /// Ipopt's internal variable is scaling[i] * z[i] (nlp_scaling_method user-scaling); 1 by
  /// default. A small factor makes Ipopt's quasi-Newton steps in z[i] larger.
  virtual void Scaling(std::vector<double>& scaling) const {
    scaling.assign(static_cast<size_t>(Dimension()), 1.0);
  }
  /// f(z) and its gradient (size Dimension()); false if f cannot be evaluated at z.
  virtual bool Evaluate(const double* z, double& f, double* gradient) = 0;
  /// The sparsity of the Hessian of f: (row, column) pairs of its lower triangle (row >=
  /// column), each once. Empty (the default): no Hessian, Ipopt approximates it.
  virtual std::vector<std::pair<int, int>> HessianStructure() const { return {}; }
  /// The Hessian's entries at z, in the order of HessianStructure(); false if they cannot be
  /// evaluated there.
  virtual bool EvaluateHessian(const double* /*z*/, double* /*values*/) { return false; }
};

/// Ipopt's outcome, in our words.
enum class IpoptOutcome {
  kConverged,       // Solve_Succeeded
  kAcceptable,      // Solved_To_Acceptable_Level (counted as converged)
  kIterationLimit,  // Maximum_Iterations_Exceeded
  kCpuTimeLimit,    // Maximum_CpuTime_Exceeded
  kStepFailure,     // Search_Direction_Becomes_Too_Small, Restoration_Failed,
                    // Error_In_Step_Computation
  kDiverging,       // Diverging_Iterates
  kInvalidNumber,   // Invalid_Number_Detected (non-finite evaluations)
  kSetupFailure,    // invalid option or problem definition, too few degrees of freedom
  kInternalError,   // Internal_Error, Insufficient_Memory, an unexpected status or exception
};

struct IpoptSettings {
  int max_iterations = 200;            // max_iter, over both solves
  int exact_hessian_iterations = 60;   // iterations of the exact-Hessian solve, >= 0 (0: the
                                       // quasi-Newton solve only)
  double tolerance = 1e-6;             // tol (on the scaled KKT error)
  double acceptable_tolerance = 1e-3;  // acceptable_tol
  int acceptable_iterations = 5;       // acceptable_iter
  double max_cpu_time = 30.0;          // CPU-time limit [s] of each of the two solves, checked
                                       // by the adapter once per iteration (3.11 has no
                                       // wall-time limit)
  // Barrier parameter update: false keeps Ipopt's default (mu_strategy monotone, mu_init 0.1);
  // true selects mu_strategy adaptive starting from mu_init. Adaptive lowers mu as fast as the
  // iterates allow, which on the T_res sub-problems (a tight bound attained at interior
  // points) takes a quarter fewer iterations (verifier_residual.cc).
  bool adaptive_mu = false;
  double mu_init = 0.1;  // initial barrier parameter (mu_init) [1]
};

struct IpoptSolveResult {
  IpoptOutcome outcome = IpoptOutcome::kInternalError;
  int ipopt_status = 0;              // Ipopt's ApplicationReturnStatus as an integer
  std::string message;               // the status name and, on failure, what it means
  std::vector<double> z;             // final point (within the bounds)
  double f = 0.0;                    // f(z)
  int iterations = 0;                // of both solves
  int exact_hessian_iterations = 0;  // of them, with the exact Hessian
  bool quasi_newton = false;         // the quasi-Newton solve ran (the exact one did not converge)
  int evaluation_errors = 0;         // evaluations reported to Ipopt as failed
  bool converged() const {
    return outcome == IpoptOutcome::kConverged || outcome == IpoptOutcome::kAcceptable;
  }
};

/// How often libipopt called the adapter's replacements of Ipopt::CpuTime and Ipopt::SysTime
/// (ipopt_adapter.cc): 0 after a solve means libipopt's getrusage clocks are back.
long IpoptClockCallsForTesting();

/// How often libdmumps called the adapter's replacement of MUMPS's
/// DMUMPS_COMPUTE_MEMORY_SAVE (ipopt_adapter.cc): 0 after a solve means MUMPS's own is back.
long MumpsMemorySaveCallsForTesting();

/// Solves from `start` (clipped into the bounds). Takes the process-wide Ipopt mutex.
IpoptSolveResult SolveWithIpopt(SmoothBoxProblem& problem, const std::vector<double>& start,
                                const IpoptSettings& settings);

}  // namespace bumpless::optim::detail
