// Python bindings of verification and commissioning: verify (the commissioning module's
// verifiers on a scenario: the Ipopt verifier on the boxes around its load, then the simulation
// check; or the simulation check alone) and commission (RunCommissioning: identify, tune,
// verify, simulate, compare, and the specification check). Both release the GIL and run on a
// worker thread (RunInterruptibly): Ctrl-C requests the library's stop (std::stop_token), which
// the verifier sees between its problems and the pipeline at the tuner's evaluations, in its
// simulations and between its steps, and raises KeyboardInterrupt. commission(..., out=DIR) writes the
// report of `bumpless commission` (report.html, report.json, run.csv) through the apps layer's
// bumpless_output, the CLI's own writer: the same files, checked before the run and written
// atomically, never over the log.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bindings.h"
#include "bumpless/app/commission.h"
#include "bumpless/app/sha256.h"
#include "bumpless/commissioning/commissioning.h"
#include "bumpless/commissioning/verification.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/log_mapping.h"

namespace bumpless::python {
namespace {

namespace cm = commissioning;

void BindVerification(py::module_& m) {
  py::enum_<optim::Verdict>(m, "Verdict", "A bound's verdict.")
      .value("holds", optim::Verdict::kHolds)
      .value("falsified", optim::Verdict::kFalsified)
      .value("inconclusive", optim::Verdict::kInconclusive);
  py::class_<cm::VerificationRow>(m, "VerificationRow", "One bound tried.")
      .def_readonly("bound", &cm::VerificationRow::bound, "e.g. 'dead zone 1: switch-back ...'")
      .def_readonly("residual_model", &cm::VerificationRow::residual_model, "")
      .def_readonly("verdict", &cm::VerificationRow::verdict, "Verdict")
      .def_readonly("margin", &cm::VerificationRow::margin,
                    "worst (limit - attained) over the cases [margin_unit]")
      .def_readonly("margin_unit", &cm::VerificationRow::margin_unit, "e.g. 'N'")
      .def_readonly("worst_case", &cm::VerificationRow::worst_case, "e.g. 'k = 2000 N/m'")
      .def_readonly("starts", &cm::VerificationRow::starts, "cases / solver starts tried")
      .def_readonly("converged", &cm::VerificationRow::converged, "of which completed")
      .def("__repr__", [](const cm::VerificationRow& r) {
        return "VerificationRow(" + r.bound + ": " + std::string(optim::ToString(r.verdict)) +
               ", margin " + py::repr(py::float_(r.margin)).cast<std::string>() + " " +
               r.margin_unit + ")";
      });
  py::class_<cm::VerificationReport>(m, "VerificationReport", "A verifier's rows.")
      .def_readonly("method", &cm::VerificationReport::method, "what produced the rows")
      .def_readonly("rows", &cm::VerificationReport::rows, "list of VerificationRow")
      .def_readonly("cancelled", &cm::VerificationReport::cancelled,
                    "a stop request ended it: rows are missing");

  m.def(
      "verify",
      [](const Scenario& scenario, std::vector<double> stiffness_factors, int threads,
         const std::string& method) {
        cm::VerificationInput input;
        input.scenario = scenario;
        input.stiffness_factors = std::move(stiffness_factors);
        input.threads = threads;
        if (method != "ipopt" && method != "simulation") {
          throw FieldError("method", "must be 'ipopt' or 'simulation'", method);
        }
        return RunInterruptibly([&](std::stop_token stop) {
          input.stop = std::move(stop);
          return method == "ipopt" ? cm::IpoptVerification(input) : cm::SimulationCheck(input);
        });
      },
      py::arg("scenario"), py::kw_only(),
      py::arg("stiffness_factors") = std::vector<double>{0.8, 1.0, 1.25}, py::arg("threads") = 2,
      py::arg("method") = "ipopt",
      "verify(scenario, *, stiffness_factors=[0.8, 1.0, 1.25], threads=2, method='ipopt') -> "
      "VerificationReport\n\n"
      "method 'ipopt': the Ipopt verifier attacks the dead-zone bound T_res (sampled and paper "
      "residual models) and the peak gains on boxes around the scenario's load, then the "
      "simulation check; 'simulation': the check alone, the realised switch-back peak [N] of "
      "every dead zone against F_tol [N] at the stiffnesses k x stiffness_factors [N/m]. Each row "
      "has its verdict and margin. Releases the GIL; Ctrl-C stops it between problems "
      "(KeyboardInterrupt).");
}

void BindCommissionRun(py::module_& m) {
  py::enum_<cm::StepState>(m, "StepState", "A commissioning step's state.")
      .value("not_run", cm::StepState::kNotRun)
      .value("done", cm::StepState::kDone)
      .value("failed", cm::StepState::kFailed);
  py::class_<cm::StepOutcome>(m, "StepOutcome", "One step of the pipeline.")
      .def_property_readonly(
          "step", [](const cm::StepOutcome& s) { return std::string(cm::ToString(s.step)); },
          "'identify', 'tune', 'verify', 'simulate' or 'compare'")
      .def_readonly("state", &cm::StepOutcome::state, "StepState")
      .def_readonly("message", &cm::StepOutcome::message, "")
      .def("__repr__", [](const cm::StepOutcome& s) {
        return "StepOutcome(" + std::string(cm::ToString(s.step)) + ": " +
               std::string(cm::ToString(s.state)) + (s.message.empty() ? "" : ", " + s.message) +
               ")";
      });
  py::class_<cm::CriterionResult>(m, "CriterionResult", "One criterion of the specification.")
      .def_readonly("criterion", &cm::CriterionResult::criterion, "")
      .def_readonly("value", &cm::CriterionResult::value, "attained (worst) value [unit]")
      .def_readonly("limit", &cm::CriterionResult::limit, "[unit]")
      .def_readonly("unit", &cm::CriterionResult::unit, "")
      .def_readonly("evaluated", &cm::CriterionResult::evaluated, "")
      .def_readonly("passed", &cm::CriterionResult::pass, "")
      .def_readonly("cause", &cm::CriterionResult::cause,
                    "why it failed or was not evaluated, what to change; empty otherwise");
  py::class_<cm::CommissionRun>(m, "CommissionRun",
                                "Everything the commissioning did, in order: a step that fails "
                                "is recorded, never raised.")
      .def_property_readonly("ok", &cm::CommissionRun::ok,
                             "every step done and every criterion met")
      .def_property_readonly("message", &cm::CommissionRun::message, "the outcome in words")
      .def_readonly("steps", &cm::CommissionRun::steps, "list of StepOutcome")
      .def_readonly("identification", &cm::CommissionRun::identification,
                    "IdentificationResult of step 1, or None")
      .def_readonly("identified", &cm::CommissionRun::identified,
                    "the bench with the identified plant (Scenario)")
      .def_readonly("dead_zone_search", &cm::CommissionRun::dead_zone_search,
                    "step 2's dead-zone search, or None (see tune)")
      .def_readonly("tune", &cm::CommissionRun::tune, "step 2's TuneResult with tune_gains")
      .def_readonly("gains_before", &cm::CommissionRun::gains_before, "ControllerOptions")
      .def_readonly("gains_after", &cm::CommissionRun::gains_after, "ControllerOptions")
      .def_readonly("verification", &cm::CommissionRun::verification,
                    "step 3's VerificationReport, or None")
      .def_readonly("program", &cm::CommissionRun::program, "step 4's SimulationResult, or None")
      .def_readonly("policies", &cm::CommissionRun::policies, "step 5's list of PolicyRun, or None")
      .def_property_readonly("specification", &cm::CheckSpecification,
                             "list of CriterionResult (the report's summary)")
      .def("__repr__", [](const cm::CommissionRun& r) {
        std::string out = "CommissionRun(" + r.message() + ")";
        for (const cm::StepOutcome& s : r.steps) {
          out += "\n  " + std::string(cm::ToString(s.step)) + ": " +
                 std::string(cm::ToString(s.state));
        }
        return out;
      });
}

}  // namespace

void BindCommission(py::module_& m) {
  BindVerification(m);
  BindCommissionRun(m);
  m.def(
      "commission",
      [](py::object log_source, std::optional<Scenario> bench,
         std::map<std::string, std::string> units, double dt, std::uint64_t seed, bool tune_gains,
         int threads, std::optional<std::vector<std::string>> free_parameters,
         std::optional<py::object> out, std::optional<std::string> timestamp, int skip,
         bool no_header, const std::string& delimiter, py::object map, py::object mat_var,
         const std::string& mat_matrix) {
        const auto fspath = [](const py::handle& p) {
          return py::str(py::module_::import("os").attr("fspath")(p)).cast<std::string>();
        };
        // The CLI's record of the run (app::CommissionRecord), so that the report is the CLI's.
        app::CommissionOptions options;
        options.seed = seed;
        options.tune_gains = tune_gains;
        options.threads = threads;
        options.quiet = true;
        options.timestamp = timestamp;
        app::CommissionInputs inputs;
        options.log_mapping =
            LogMappingFromPython(skip, no_header, delimiter, map, mat_var, mat_matrix, dt);
        inputs.log = LogFromPython(log_source, units, options.log_mapping);
        inputs.bench.scenario = bench.value_or(DefaultScenario());
        inputs.bench.name = bench ? "bench given in Python" : "built-in default bench";
        if (free_parameters) inputs.bench.commission.free = *free_parameters;
        std::string command = "bumpless.commission(";
        if (py::isinstance<py::dict>(log_source)) {
          options.log = "(arrays)";
          command += "{arrays}";
        } else {
          options.log = fspath(log_source);
          inputs.files.push_back({"log", options.log, app::Sha256OfFile(options.log)});
          command += py::repr(py::str(options.log.string())).cast<std::string>();
        }
        if (out) {
          options.out_dir = fspath(*out);
          app::PrepareReportDirectory(options.out_dir, inputs.paths(), "out");
          command += ", out=" + py::repr(py::str(options.out_dir.string())).cast<std::string>();
        }
        command += ", seed=" + std::to_string(seed) +
                   ", tune_gains=" + (tune_gains ? "True" : "False") +
                   ", threads=" + std::to_string(threads);
        // The parameters identified, when given (instead of the bench's [commission] free,
        // which the CLI's bench file carries): they change every result.
        if (free_parameters) {
          command += ", free=" + py::repr(py::cast(*free_parameters)).cast<std::string>();
        }
        // How the log was read, as the CLI's provenance records its log flags: the settings
        // bumpless_io lists (ChangedLogSettings, the CLI's too), in Python's syntax; map and
        // mat_var as one comma-separated string, which the keywords take back.
        if (!units.empty()) command += ", units=" + py::repr(py::cast(units)).cast<std::string>();
        for (const io::LogSetting& s :
             io::ChangedLogSettings(options.log_mapping, io::PythonLogMappingNames())) {
          command += ", " + s.name + "=";
          switch (s.kind) {
            case io::LogSetting::Kind::kFlag:
              command += "True";
              break;
            case io::LogSetting::Kind::kNumber:
              command += s.value;
              break;
            case io::LogSetting::Kind::kText:
              command += py::repr(py::str(s.value)).cast<std::string>();
              break;
          }
        }
        // The report prints it (as the CLI's command line records --timestamp).
        if (timestamp) {
          command += ", timestamp=" + py::repr(py::str(*timestamp)).cast<std::string>();
        }
        command += ")";
        return RunInterruptibly([&](std::stop_token stop) {
          app::CommissionRecord record = app::RunCommissioningOn(
              options, std::move(inputs), cm::DefaultVerifier(), {}, std::move(stop));
          if (out) app::WriteCommissionReport(record, command);
          return std::move(record.run);
        });
      },
      py::arg("log"), py::kw_only(), py::arg("bench") = py::none(),
      py::arg("units") = std::map<std::string, std::string>{}, py::arg("dt") = 0.0,
      py::arg("seed") = 1, py::arg("tune_gains") = false, py::arg("threads") = 2,
      py::arg("free") = py::none(), py::arg("out") = py::none(), py::arg("timestamp") = py::none(),
      py::arg("skip") = 0, py::arg("no_header") = false, py::arg("delimiter") = "auto",
      py::arg("map") = py::none(), py::arg("mat_var") = py::none(), py::arg("mat_matrix") = "",
      "commission(log, *, bench=None, units={}, dt=0.0, seed=1, tune_gains=False, threads=2, "
      "free=None, out=None, timestamp=None, skip=0, no_header=False, delimiter='auto', map=None, "
      "mat_var=None, mat_matrix='') -> CommissionRun\n\n"
      "The commissioning pipeline of `bumpless commission`: identify the load from `log` (a path, "
      "read with the mapping skip, no_header, delimiter, map, mat_var, mat_matrix, or a dict of "
      "arrays, as identify takes them), tune the dead zones (or, with tune_gains, the "
      "gains too; `seed` seeds the tuner), verify the bounds, simulate the bench's program on "
      "the identified plant and compare the policies; then the specification check "
      "(run.specification: switch-back peaks <= F_tol [N], position-to-force peaks <= F_tol above "
      "their hold-ripple floor [N], position error [m], force RMS [N]). "
      "`bench` (a Scenario) gives the fixed values and the program (default: the default "
      "scenario). With `out` (a directory, created if missing), the CLI's report is written "
      "there whatever the outcome: report.html, report.json and run.csv, all three or none, "
      "never over the log; the directory is checked before the run (ValueError, or RuntimeError "
      "for a target that cannot be written). `timestamp` (text) is printed in the report only "
      "when given. The report's provenance records the call (log, out, seed, tune_gains, "
      "threads, free and timestamp when given, and the log's units and mapping keywords that "
      "differ from their defaults, as `bumpless commission` records its log flags). A failing "
      "step is recorded in run.steps, never raised; invalid input raises FieldError. Releases "
      "the GIL; Ctrl-C stops the pipeline (KeyboardInterrupt, no report written).");
}

}  // namespace bumpless::python
