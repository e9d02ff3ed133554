// The verification step of the commissioning pipeline (commissioning.h): one interface, so that
// the Ipopt verifier (optim/verifier.h, also behind `bumpless verify`) and the simulation check
// are interchangeable (DefaultVerifier), and a caller or a test can put its own in.
//
// The verdict is optim's (optim/verifier.h): one Verdict type for the verifier and the rows of
// a commissioning run.
#pragma once

#include <functional>
#include <stop_token>
#include <string>
#include <vector>

#include "bumpless/core/simulator.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/optim/verifier.h"

namespace bumpless::commissioning {

/// holds / falsified / inconclusive (optim/verifier.h; ToString there).
using Verdict = optim::Verdict;

/// One bound tried.
struct VerificationRow {
  std::string bound;           // e.g. "dead zone 1: switch-back peak <= F_tol"
  std::string residual_model;  // e.g. "sampled (M_eff, b_eff)"
  Verdict verdict = Verdict::kInconclusive;
  double margin = 0.0;      // worst (limit - attained) over the cases tried [margin_unit]
  std::string margin_unit;  // e.g. "N"
  std::string worst_case;   // the case that attained the worst margin, e.g. "k = 2000 N/m"
  int starts = 0;           // cases / solver starts tried [-]
  int converged = 0;        // of which completed / converged [-]
};

struct VerificationReport {
  std::string method;  // what produced the rows (shown verbatim in the report)
  std::vector<VerificationRow> rows;
  bool cancelled = false;  // a stop request (VerificationInput::stop) ended it: rows are missing
};

/// What a verifier gets: the commissioned scenario (identified plant = model, the gains in
/// use, analytic switching) and the identification it rests on.
struct VerificationInput {
  Scenario scenario;
  const identification::IdentificationResult* identification = nullptr;
  std::vector<double> stiffness_factors;  // CommissionSettings::verify_stiffness_factors [-]
  int threads = 2;
  /// A stop request ends the verification between its problems (and its simulations within
  /// kStopCheckPeriods control periods), with `cancelled` set in the report.
  std::stop_token stop{};
};

using Verifier = std::function<VerificationReport(const VerificationInput&)>;

/// Label of SimulationCheck's report.
inline constexpr const char* kSimulationCheckMethod =
    "simulation check: the realised switch-back peak of every dead zone, and every "
    "switch-to-force peak above its hold-ripple floor, against F_tol, simulated on the "
    "identified bench at the load stiffnesses k_hat x verify_stiffness_factors";

/// The scenarios of the stiffness cases: `scenario` at k = factor k_hat for each factor, in
/// order (k_hat = scenario.plant.k; the plant's k, and the model's where it has one:
/// optim::BuildScenarioGrid on those stiffnesses). SimulationCheck simulates them and step 3 of
/// the commissioning judges the force loop's margin on them (CommissionRun::verified_margins).
std::vector<Scenario> StiffnessCases(const Scenario& scenario,
                                     const std::vector<double>& stiffness_factors);

/// The closed-loop check: the program is simulated at each stiffness k = factor k_hat (plant
/// and model, StiffnessCases; the plant with the scenario's servo-valve, spool dynamics included,
/// issue 17).
/// Rows: one per dead zone (its switch back, judged by its peak), then one per force phase (its
/// switch to force, judged by its peak above its hold-ripple floor, kHoldRippleFloorFormula of
/// bumpless/core/switch_floor.h, as compare, tune, verify and the specification judge it;
/// issue 14). Each row gives margin = F_tol - the largest judged value [N] over the cases, the
/// worst case's k (and valve, when it has spool dynamics), and how many runs completed.
/// Verdict: falsified if a completed run's value exceeds F_tol, inconclusive if a run did not
/// complete (and none falsified), holds otherwise. Results do not depend on input.threads.
VerificationReport SimulationCheck(const VerificationInput& input);

/// The Ipopt verifier (optim/verifier.h) on the boxes around the identified load
/// (BoxesAroundBench, boxes.h; with an identified valve bandwidth, over its 95 % interval:
/// IdentifiedValveBandwidth): the corrected T_res bound with the sampled residual model at every
/// force phase's position and the paper model (one row per box; its bound names the dead zones
/// it covers, DescribePhases), the peak gains kappa; then the rows of SimulationCheck (the
/// switch backs and the switches to force; its report's method, which the label repeats).
VerificationReport IpoptVerification(const VerificationInput& input);

/// The verifier RunCommissioning uses by default: IpoptVerification.
Verifier DefaultVerifier();

}  // namespace bumpless::commissioning
