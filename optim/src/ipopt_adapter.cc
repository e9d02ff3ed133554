#include "ipopt_adapter.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <exception>
#include <mutex>

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

namespace {
// Calls of the replaced clocks below (a test checks that libipopt's calls reach them).
std::atomic<long> ipopt_clock_calls{0};
}  // namespace

// Ipopt 3.11 times each of its internal tasks with CpuTime() and SysTime(), each a getrusage
// system call, about 100 calls per iteration and no option to turn them off (timing_statistics
// came with 3.12). On the verifier's problems of a handful of variables these calls and the
// kernel's share of them were about 20 % of `bumpless verify`'s CPU time (perf). libipopt calls
// both through its PLT, so these definitions in the executable replace them: no system call,
// and Ipopt's timing statistics (never printed here, print_level 0) read 0. Ipopt's own
// max_cpu_time test reads CpuTime() too; the adapter enforces max_cpu_time itself, once per
// iteration in intermediate_callback (Tnlp below).
namespace Ipopt {
Number CpuTime() {
  ipopt_clock_calls.fetch_add(1, std::memory_order_relaxed);
  return 0.0;
}
Number SysTime() {
  ipopt_clock_calls.fetch_add(1, std::memory_order_relaxed);
  return 0.0;
}
}  // namespace Ipopt

namespace {
// Calls of the replaced MUMPS routine below.
std::atomic<long> mumps_memory_save_calls{0};
}  // namespace

// MUMPS 5 (Debian's 5.5) ends every call of its driver (analysis, factorisation, solve) and its
// solve driver by DMUMPS_COMPUTE_MEMORY_SAVE(id, FILE_SIZE, STRUC_SIZE): the size a save file of
// the instance would have (JOB = 7, save/restore), walking about 200 components of the
// structure by name with Fortran string selects. The two sizes only fill the informative
// RINFO(7:8), RINFOG(17:18) and KEEP8(55:58); Ipopt never saves an instance nor reads them. On
// the verifier's KKT systems of 4 to 284 unknowns this walk was 31 % of `bumpless verify
// --no-simulation`'s CPU time (perf), more than the factorisations. libdmumps calls it through
// its PLT, so this definition in the program replaces it: both sizes read 0 (no save file),
// nothing else changes (the factors and solutions are MUMPS's, bit for bit).
extern "C" void BumplessMumpsComputeMemorySave(
    void* id, std::int64_t* file_size,
    std::int64_t* struc_size) __asm__("__dmumps_save_restore_MOD_dmumps_compute_memory_save");
extern "C" void BumplessMumpsComputeMemorySave(void* /*id*/, std::int64_t* file_size,
                                               std::int64_t* struc_size) {
  mumps_memory_save_calls.fetch_add(1, std::memory_order_relaxed);
  *file_size = 0;
  *struc_size = 0;
}

namespace bumpless::optim::detail {

long IpoptClockCallsForTesting() {
  return ipopt_clock_calls.load(std::memory_order_relaxed);
}

long MumpsMemorySaveCallsForTesting() {
  return mumps_memory_save_calls.load(std::memory_order_relaxed);
}

namespace {

// This process's CPU time [s] (one system call).
double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The one lock of every Ipopt solve in the process (see the header).
std::mutex& IpoptMutex() {
  static std::mutex mutex;
  return mutex;
}

// Extra MUMPS workspace [%] (see SolveWithIpopt).
constexpr int kMumpsMemPercent = 100;

using Ipopt::Index;
using Ipopt::Number;

class Tnlp final : public Ipopt::TNLP {
 public:
  Tnlp(SmoothBoxProblem& problem, const std::vector<double>& start)
      : problem_(problem), n_(problem.Dimension()) {
    problem_.Bounds(lo_, hi_);
    start_.resize(static_cast<size_t>(n_));
    for (size_t i = 0; i < start_.size(); ++i) {
      const double s = i < start.size() ? start[i] : 0.5 * (lo_[i] + hi_[i]);
      start_[i] = std::clamp(s, lo_[i], hi_[i]);
    }
    gradient_.resize(static_cast<size_t>(n_));
    hessian_structure_ = problem_.HessianStructure();
    hessian_.resize(hessian_structure_.size());
  }

  bool has_hessian() const { return !hessian_structure_.empty(); }
  // max_cpu_time [s] of the next solve, counted from now (see Ipopt::CpuTime above).
  void start_cpu_clock(double max_cpu_time) {
    cpu_deadline_ = ProcessCpuSeconds() + max_cpu_time;
    cpu_limit_hit_ = false;
  }
  bool cpu_limit_hit() const { return cpu_limit_hit_; }

  // Once per iteration: false (Ipopt stops with User_Requested_Stop) past max_cpu_time.
  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number, Number,
                             Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    if (ProcessCpuSeconds() >= cpu_deadline_) cpu_limit_hit_ = true;
    return !cpu_limit_hit_;
  }
  // Whether eval_h is offered to Ipopt (get_nlp_info is asked again for every solve).
  void set_use_hessian(bool use) { use_hessian_ = use && has_hessian(); }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = n_;
    m = 0;
    nnz_jac_g = 0;
    nnz_h_lag = use_hessian_ ? static_cast<Index>(hessian_structure_.size()) : 0;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index, Number*, Number*) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = lo_[static_cast<size_t>(i)];
      x_u[i] = hi_[static_cast<size_t>(i)];
    }
    return true;
  }

  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index n, Number* x_scaling,
                              bool& use_g_scaling, Index, Number*) override {
    obj_scaling = 1.0;
    use_x_scaling = true;
    use_g_scaling = false;
    std::vector<double> scaling;
    problem_.Scaling(scaling);
    for (Index i = 0; i < n; ++i) {
      x_scaling[i] =
          static_cast<size_t>(i) < scaling.size() ? scaling[static_cast<size_t>(i)] : 1.0;
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    for (Index i = 0; i < n; ++i) x[i] = start_[static_cast<size_t>(i)];
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& obj_value) override {
    if (!Evaluate(x)) return false;
    obj_value = f_;
    return true;
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    if (!Evaluate(x)) return false;
    std::copy(gradient_.begin(), gradient_.begin() + n, grad_f);
    return true;
  }

  bool eval_g(Index, const Number*, bool, Index, Number*) override { return true; }

  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index*, Index*, Number*) override {
    return true;
  }

  // sigma_f times the Hessian of f (there are no constraints: the multipliers play no part).
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number*, bool,
              Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    if (!use_hessian_ || static_cast<size_t>(nele_hess) != hessian_structure_.size()) {
      return false;
    }
    if (values == nullptr) {
      for (size_t e = 0; e < hessian_structure_.size(); ++e) {
        iRow[e] = hessian_structure_[e].first;
        jCol[e] = hessian_structure_[e].second;
      }
      return true;
    }
    hessian_point_.resize(static_cast<size_t>(n_));
    for (size_t i = 0; i < hessian_point_.size(); ++i) {
      hessian_point_[i] = std::clamp(x[i], lo_[i], hi_[i]);
    }
    bool ok = false;
    try {
      ok = problem_.EvaluateHessian(hessian_point_.data(), hessian_.data()) &&
           std::all_of(hessian_.begin(), hessian_.end(), [](double h) { return std::isfinite(h); });
    } catch (...) {
      ok = false;  // never across Ipopt's frames
    }
    if (!ok) {
      ++evaluation_errors_;
      return false;
    }
    for (size_t e = 0; e < hessian_.size(); ++e) values[e] = obj_factor * hessian_[e];
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                         const Number*, Index, const Number*, const Number*, Number obj_value,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    final_.assign(x, x + n);
    for (size_t i = 0; i < final_.size(); ++i) final_[i] = std::clamp(final_[i], lo_[i], hi_[i]);
    final_f_ = obj_value;
  }

  const std::vector<double>& final_point() const { return final_; }
  double final_f() const { return final_f_; }
  int evaluation_errors() const { return evaluation_errors_; }

 private:
  // One evaluation per point: f and its gradient come together. Ipopt relaxes the bounds
  // by a relative 1e-8 internally; the problem is evaluated at the point clipped into them.
  bool Evaluate(const Number* x) {
    if (have_ && std::equal(x, x + n_, last_.begin())) return last_ok_;
    last_.assign(x, x + n_);
    clipped_.resize(last_.size());
    for (size_t i = 0; i < last_.size(); ++i) clipped_[i] = std::clamp(last_[i], lo_[i], hi_[i]);
    have_ = true;
    last_ok_ = false;
    try {
      double f = 0.0;
      if (problem_.Evaluate(clipped_.data(), f, gradient_.data()) && std::isfinite(f) &&
          std::all_of(gradient_.begin(), gradient_.end(),
                      [](double g) { return std::isfinite(g); })) {
        f_ = f;
        last_ok_ = true;
      }
    } catch (...) {
      last_ok_ = false;  // never across Ipopt's frames
    }
    if (!last_ok_) ++evaluation_errors_;
    return last_ok_;
  }

  SmoothBoxProblem& problem_;
  Index n_ = 0;
  std::vector<double> lo_, hi_, start_, gradient_, last_, clipped_, final_, hessian_,
      hessian_point_;
  std::vector<std::pair<int, int>> hessian_structure_;
  bool use_hessian_ = false;
  double f_ = 0.0, final_f_ = 0.0;
  bool have_ = false, last_ok_ = false;
  int evaluation_errors_ = 0;
  double cpu_deadline_ = 0.0;
  bool cpu_limit_hit_ = false;
};

IpoptOutcome Map(Ipopt::ApplicationReturnStatus s, std::string& message) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      message = "Solve_Succeeded: converged to the requested tolerance";
      return IpoptOutcome::kConverged;
    case Ipopt::Solved_To_Acceptable_Level:
      message = "Solved_To_Acceptable_Level: converged to the acceptable tolerance";
      return IpoptOutcome::kAcceptable;
    case Ipopt::Maximum_Iterations_Exceeded:
      message = "Maximum_Iterations_Exceeded: stopped at the iteration limit";
      return IpoptOutcome::kIterationLimit;
    case Ipopt::Maximum_CpuTime_Exceeded:
      message = "Maximum_CpuTime_Exceeded: stopped at the CPU-time limit";
      return IpoptOutcome::kCpuTimeLimit;
    case Ipopt::Search_Direction_Becomes_Too_Small:
      message = "Search_Direction_Becomes_Too_Small: no progress possible";
      return IpoptOutcome::kStepFailure;
    case Ipopt::Restoration_Failed:
      message = "Restoration_Failed: the restoration phase failed";
      return IpoptOutcome::kStepFailure;
    case Ipopt::Error_In_Step_Computation:
      message = "Error_In_Step_Computation: the step could not be computed";
      return IpoptOutcome::kStepFailure;
    case Ipopt::Diverging_Iterates:
      message = "Diverging_Iterates: the iterates diverged";
      return IpoptOutcome::kDiverging;
    case Ipopt::Invalid_Number_Detected:
      message = "Invalid_Number_Detected: the problem returned non-finite values";
      return IpoptOutcome::kInvalidNumber;
    case Ipopt::Invalid_Option:
      message = "Invalid_Option: an Ipopt option was rejected";
      return IpoptOutcome::kSetupFailure;
    case Ipopt::Invalid_Problem_Definition:
      message = "Invalid_Problem_Definition: the problem was rejected";
      return IpoptOutcome::kSetupFailure;
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      message = "Not_Enough_Degrees_Of_Freedom: every variable is fixed";
      return IpoptOutcome::kSetupFailure;
    case Ipopt::Insufficient_Memory:
      message = "Insufficient_Memory";
      return IpoptOutcome::kInternalError;
    default:
      message = "Ipopt status " + std::to_string(static_cast<int>(s)) + ": internal failure";
      return IpoptOutcome::kInternalError;
  }
}

}  // namespace

IpoptSolveResult SolveWithIpopt(SmoothBoxProblem& problem, const std::vector<double>& start,
                                const IpoptSettings& settings) {
  IpoptSolveResult result;
  Ipopt::SmartPtr<Tnlp> tnlp = new Tnlp(problem, start);
  const std::lock_guard<std::mutex> lock(IpoptMutex());
  // One Ipopt solve with the given Hessian choice and iteration limit.
  const auto solve = [&](bool exact, int max_iterations, int& iterations, std::string& message) {
    tnlp->set_use_hessian(exact);
    iterations = 0;
    try {
      // A new application per solve, with an empty options list of its own, from a prototype
      // that registered Ipopt's options once (clone: the same registered options and journalist,
      // a copy of the options list): registering them for every solve was 3.6 % of
      // `bumpless verify --no-simulation` (perf record). No console journal at all: the library
      // never prints.
      static const Ipopt::SmartPtr<Ipopt::IpoptApplication> prototype =
          new Ipopt::IpoptApplication(/*create_console_out=*/false);
      Ipopt::SmartPtr<Ipopt::IpoptApplication> app = prototype->clone();
      bool ok = true;
      ok &= app->Options()->SetIntegerValue("print_level", 0);
      ok &= app->Options()->SetStringValue("sb", "yes");
      ok &= app->Options()->SetStringValue("linear_solver", "mumps");
      // MUMPS's workspace is its estimate plus this percentage. Ipopt's default, 1000, makes
      // every factorisation allocate, page in and return 11x the estimate: 30 % of verify's CPU
      // time on these problems of 4 to 177 variables went to the kernel's page faults and to
      // malloc's trimming. Ipopt doubles the percentage and refactorises when MUMPS runs short.
      ok &= app->Options()->SetIntegerValue("mumps_mem_percent", kMumpsMemPercent);
      ok &= app->Options()->SetStringValue("hessian_approximation",
                                           exact ? "exact" : "limited-memory");
      ok &= app->Options()->SetStringValue("nlp_scaling_method", "user-scaling");
      ok &= app->Options()->SetIntegerValue("max_iter", max_iterations);
      ok &= app->Options()->SetNumericValue("tol", settings.tolerance);
      ok &= app->Options()->SetNumericValue("acceptable_tol", settings.acceptable_tolerance);
      ok &= app->Options()->SetIntegerValue("acceptable_iter", settings.acceptable_iterations);
      ok &= app->Options()->SetStringValue("fixed_variable_treatment", "make_parameter");
      ok &= app->Options()->SetStringValue("honor_original_bounds", "yes");
      if (settings.adaptive_mu) {
        ok &= app->Options()->SetStringValue("mu_strategy", "adaptive");
        ok &= app->Options()->SetNumericValue("mu_init", settings.mu_init);
      }
      Ipopt::ApplicationReturnStatus status =
          ok ? app->Initialize(std::string()) : Ipopt::Invalid_Option;
      if (status == Ipopt::Solve_Succeeded) {
        tnlp->start_cpu_clock(settings.max_cpu_time);
        status = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(tnlp)));
        // The adapter's max_cpu_time (Ipopt's own reads the replaced clock, always 0).
        if (status == Ipopt::User_Requested_Stop && tnlp->cpu_limit_hit()) {
          status = Ipopt::Maximum_CpuTime_Exceeded;
        }
        if (Ipopt::IsValid(app->Statistics())) iterations = app->Statistics()->IterationCount();
      }
      result.ipopt_status = static_cast<int>(status);
      return Map(status, message);
    } catch (const std::exception& e) {
      message = std::string("Ipopt threw: ") + e.what();
    } catch (...) {
      message = "Ipopt threw a non-standard exception";
    }
    return IpoptOutcome::kInternalError;
  };

  const bool newton = tnlp->has_hessian() && settings.exact_hessian_iterations > 0;
  int left = settings.max_iterations;
  if (newton) {
    const int limit = std::min(settings.exact_hessian_iterations, left);
    result.outcome = solve(/*exact=*/true, limit, result.exact_hessian_iterations, result.message);
    result.iterations = result.exact_hessian_iterations;
    left -= result.exact_hessian_iterations;
  }
  if (!newton ||
      (!result.converged() && left > 0 && result.outcome != IpoptOutcome::kSetupFailure)) {
    int used = 0;
    std::string message;
    result.outcome = solve(/*exact=*/false, left, used, message);
    result.iterations += used;
    result.quasi_newton = true;
    result.message = newton
                         ? "quasi-Newton after " + std::to_string(result.exact_hessian_iterations) +
                               " exact-Hessian iterations: " + message
                         : message;
  }
  result.z = tnlp->final_point();
  result.f = tnlp->final_f();
  result.evaluation_errors = tnlp->evaluation_errors();
  return result;
}

}  // namespace bumpless::optim::detail
