// The verifier's shared pieces: validation, names, and the helpers of verifier_common.h. The
// problems are in verifier_residual.cc (T_res) and verifier_peak_gains.cc (kappa).
#include "bumpless/optim/verifier.h"

#include <cmath>
#include <sstream>
#include <string>

#include "bumpless/core/validation.h"
#include "verifier_common.h"

namespace bumpless::optim {
namespace detail {

void RequireRange(std::string_view prefix, std::string_view field, const Range& r, double min,
                  bool strict, std::string_view unit) {
  const std::string lo = std::string(field) + ".lo", hi = std::string(field) + ".hi";
  if (!std::isfinite(r.lo)) FailField(prefix, lo, "must be finite " + std::string(unit), r.lo);
  if (!std::isfinite(r.hi)) FailField(prefix, hi, "must be finite " + std::string(unit), r.hi);
  if (strict ? !(r.lo > min) : !(r.lo >= min)) {
    std::ostringstream what;
    what << "must be " << (strict ? "> " : ">= ") << min << " " << unit;
    FailField(prefix, lo, what.str(), r.lo);
  }
  if (!(r.hi >= r.lo)) FailField(prefix, hi, "must be >= " + lo, r.hi);
}

void RequireAtLeast(std::string_view prefix, std::string_view field, int value, int min) {
  if (value < min) FailField(prefix, field, "must be >= " + std::to_string(min), value);
}

SolveStatus FromIpopt(detail::IpoptOutcome o) {
  switch (o) {
    case detail::IpoptOutcome::kConverged:
      return SolveStatus::kConverged;
    case detail::IpoptOutcome::kAcceptable:
      return SolveStatus::kAcceptable;
    case detail::IpoptOutcome::kIterationLimit:
      return SolveStatus::kIterationLimit;
    case detail::IpoptOutcome::kCpuTimeLimit:
      return SolveStatus::kCpuTimeLimit;
    case detail::IpoptOutcome::kStepFailure:
      return SolveStatus::kStepFailure;
    case detail::IpoptOutcome::kDiverging:
      return SolveStatus::kDiverging;
    case detail::IpoptOutcome::kInvalidNumber:
      return SolveStatus::kInvalidNumber;
    case detail::IpoptOutcome::kSetupFailure:
      return SolveStatus::kSetupFailure;
    case detail::IpoptOutcome::kInternalError:
      return SolveStatus::kInternalError;
  }
  return SolveStatus::kInternalError;
}

SubProblemReport ReportOf(int start, int sub_problem, const detail::IpoptSolveResult& solve,
                          double violation) {
  SubProblemReport r;
  r.start = start;
  r.sub_problem = sub_problem;
  r.status = FromIpopt(solve.outcome);
  r.message = solve.message;
  r.iterations = solve.iterations;
  r.exact_hessian_iterations = solve.exact_hessian_iterations;
  r.quasi_newton = solve.quasi_newton;
  r.violation = violation;
  return r;
}

std::string StartCounts(int converged, int total) {
  return std::to_string(converged) + "/" + std::to_string(total) + " starts converged";
}

detail::IpoptSettings SettingsOf(const VerifierOptions& o) {
  detail::IpoptSettings s;
  s.max_iterations = o.max_iterations;
  s.exact_hessian_iterations = o.exact_hessian_iterations;
  s.tolerance = o.tolerance;
  s.acceptable_tolerance = o.acceptable_tolerance;
  s.acceptable_iterations = o.acceptable_iterations;
  s.max_cpu_time = o.max_cpu_time;
  return s;
}

std::string Format(double x) {
  std::ostringstream s;
  s.precision(4);
  s << x;
  return s.str();
}

}  // namespace detail

using detail::kInf;
using detail::RequireAtLeast;
using detail::RequireRange;

// ---------------------------------------------------------------------------------------------
// Validation and names.

void Validate(const ResidualBox& box, std::string_view prefix) {
  RequireRange(prefix, "k", box.k, 0.0, true, "N/m");
  RequireRange(prefix, "M", box.M, 0.0, true, "kg");
  RequireRange(prefix, "b", box.b, 0.0, true,
               box.damping == DampingCoordinate::kRatio ? "(damping ratio)" : "N s/m");
  RequireRange(prefix, "y0", box.y0, -kInf, false, "m");
  RequireRange(prefix, "v0", box.v0, -kInf, false, "m/s");
  RequireRange(prefix, "eps_F", box.eps_F, 0.0, false, "N");
  RequirePositive(prefix, "eps_y", box.eps_y, "m");
  RequirePositive(prefix, "eps_v", box.eps_v, "m/s");
  if (!(box.horizon >= 0.0) || !std::isfinite(box.horizon)) {
    FailField(prefix, "horizon", "must be a finite number >= 0 s (0: automatic)", box.horizon);
  }
}

void Validate(const PeakGainBox& box, std::string_view prefix) {
  Validate(box.plant, std::string(prefix) + ".plant");
  RequirePositive(prefix, "gains.c1", box.gains.c1, "1/s");
  RequirePositive(prefix, "gains.c2", box.gains.c2, "1/s");
  RequirePositive(prefix, "gains.c3", box.gains.c3, "1/s");
  RequireRange(prefix, "k", box.k, 0.0, true, "N/m");
  RequireRange(prefix, "y", box.y, -kInf, false, "m");
  RequireRange(prefix, "v", box.v, -kInf, false, "m/s");
  RequireRange(prefix, "e_F", box.e_F, -kInf, false, "N");
}

void Validate(const VerifierOptions& o, std::string_view prefix) {
  RequireAtLeast(prefix, "starts", o.starts, 1);
  RequireAtLeast(prefix, "intervals", o.intervals, 1);
  RequireAtLeast(prefix, "max_iterations", o.max_iterations, 1);
  RequireAtLeast(prefix, "exact_hessian_iterations", o.exact_hessian_iterations, 0);
  RequirePositive(prefix, "tolerance", o.tolerance, "");
  RequirePositive(prefix, "acceptable_tolerance", o.acceptable_tolerance, "");
  RequireAtLeast(prefix, "acceptable_iterations", o.acceptable_iterations, 1);
  RequirePositive(prefix, "max_cpu_time", o.max_cpu_time, "s");
  RequireAtLeast(prefix, "resimulation_steps_per_interval", o.resimulation_steps_per_interval, 1);
  RequireAtLeast(prefix, "vacuous_retries", o.vacuous_retries, 1);
}

std::string_view ToString(Verdict v) {
  switch (v) {
    case Verdict::kHolds:
      return "holds";
    case Verdict::kFalsified:
      return "falsified";
    case Verdict::kInconclusive:
      return "inconclusive";
  }
  return "?";
}

std::string_view ToString(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged:
      return "converged";
    case SolveStatus::kAcceptable:
      return "acceptable";
    case SolveStatus::kIterationLimit:
      return "iteration_limit";
    case SolveStatus::kCpuTimeLimit:
      return "cpu_time_limit";
    case SolveStatus::kStepFailure:
      return "step_failure";
    case SolveStatus::kDiverging:
      return "diverging";
    case SolveStatus::kInvalidNumber:
      return "invalid_number";
    case SolveStatus::kSetupFailure:
      return "setup_failure";
    case SolveStatus::kInternalError:
      return "internal_error";
    case SolveStatus::kVacuous:
      return "vacuous";
  }
  return "?";
}

bool IsConverged(SolveStatus s) {
  return s == SolveStatus::kConverged || s == SolveStatus::kAcceptable ||
         s == SolveStatus::kVacuous;
}

}  // namespace bumpless::optim
