// Python bindings of identification: identify a plant from a log file (bumpless_io's text
// reader, the CLI's) or from numpy arrays with their units given, by multiple shooting (the
// default of `bumpless identify`) or by the equation-error method. The estimation releases the
// GIL; Ceres offers no cancellation hook to this library, so Ctrl-C is seen when it returns.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "bindings.h"
#include "bumpless/core/params.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/identification/identify.h"
#include "bumpless/identification/log.h"
#include "bumpless/io/log_reader.h"

namespace bumpless::python {
namespace {

namespace id = identification;

// A log from a mapping channel name -> 1-D array, each in units[name] (default: SI).
id::Log LogFromArrays(const py::dict& channels, const std::map<std::string, std::string>& units,
                      double dt) {
  id::Log log;
  log.source = "<arrays>";
  for (const auto& [key, value] : channels) {
    const std::string name = py::str(key);
    const std::optional<id::Channel> channel = id::ChannelFromName(name);
    if (!channel) {
      throw FieldError("log." + name, "must be one of the channels t, u, y, v, p1, p2, F, y_d");
    }
    std::string unit;
    if (const auto u = units.find(name); u != units.end()) unit = u->second;
    const UnitDef* def = id::ChannelUnitDef(*channel, unit);
    if (!def) {
      throw FieldError("units." + name,
                       "must be a unit of " + std::string(id::ChannelUnit(*channel)) + ": " +
                           DescribeUnitsOf(id::ChannelUnit(*channel)),
                       unit);
    }
    const auto array =
        py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
    if (!array || array.ndim() != 1) {
      throw FieldError("log." + name, "must be a one-dimensional array of numbers");
    }
    std::vector<double>& out = log.data(*channel);
    out.resize(static_cast<std::size_t>(array.size()));
    for (py::ssize_t i = 0; i < array.size(); ++i) {
      out[static_cast<std::size_t>(i)] = def->ToSi(array.at(i));
    }
    log.column_label[static_cast<std::size_t>(*channel)] = "array '" + name + "'";
  }
  for (const auto& [name, unit] : units) {
    if (!channels.contains(name)) throw FieldError("units." + name, "names no given channel");
  }
  log.line.resize(log.size());
  for (std::size_t i = 0; i < log.line.size(); ++i) log.line[i] = static_cast<int>(i) + 1;
  if (dt > 0.0) id::PutOnUniformGrid(log, dt);
  const io::LogReadOptions defaults;
  id::ValidateLog(log, defaults.sampling_tolerance, defaults.min_samples);
  return log;
}

}  // namespace

identification::Log LogFromPython(py::object source,
                                  const std::map<std::string, std::string>& units,
                                  const io::LogMapping& mapping) {
  const io::LogMappingNames names = io::PythonLogMappingNames();
  if (py::isinstance<py::dict>(source)) {
    // Arrays are named by their channels: a file's mapping does not apply.
    const io::LogMapping none;
    const std::pair<bool, const std::string&> file_only[] = {
        {mapping.skip != none.skip, names.skip},
        {mapping.no_header, names.no_header},
        {mapping.delimiter != none.delimiter, names.delimiter},
        {!mapping.map.empty(), names.map},
        {!mapping.mat_var.empty(), names.mat_var},
        {!mapping.mat_matrix.empty(), names.mat_matrix}};
    for (const auto& [given, name] : file_only) {
      if (given) throw FieldError(name, "applies to files only (arrays are named by channel)");
    }
    return LogFromArrays(source.cast<py::dict>(), units, mapping.dt);
  }
  if (!units.empty()) {
    throw FieldError("units", "applies to arrays only (a file's header or map names its units)");
  }
  const std::string path = py::str(py::module_::import("os").attr("fspath")(source));
  py::gil_scoped_release release;
  return io::ReadMappedLog(path, mapping, names);
}

namespace {

/// A keyword that takes one string or a list of them.
std::vector<std::string> Strings(const py::object& value, std::string_view name) {
  if (value.is_none()) return {};
  if (py::isinstance<py::str>(value)) return {value.cast<std::string>()};
  try {
    return value.cast<std::vector<std::string>>();
  } catch (const py::cast_error&) {
    throw FieldError(std::string(name), "must be a string or a list of strings",
                     py::str(py::repr(value)).cast<std::string>());
  }
}

}  // namespace

io::LogMapping LogMappingFromPython(int skip, bool no_header, const std::string& delimiter,
                                    const py::object& map, const py::object& mat_var,
                                    const std::string& mat_matrix, double dt) {
  io::LogMapping m;
  m.skip = skip;
  m.no_header = no_header;
  m.delimiter = delimiter;
  m.map = Strings(map, "map");
  m.mat_var = Strings(mat_var, "mat_var");
  m.mat_matrix = mat_matrix;
  m.dt = dt;
  return m;
}

namespace {

void BindResult(py::module_& m) {
  py::enum_<id::IdentificationStatus>(m, "IdentificationStatus", "Outcome of an estimation.")
      .value("converged", id::IdentificationStatus::kConverged)
      .value("no_convergence", id::IdentificationStatus::kNoConvergence)
      .value("not_identifiable", id::IdentificationStatus::kNotIdentifiable)
      .value("at_bound", id::IdentificationStatus::kAtBound)
      .value("failed", id::IdentificationStatus::kFailed)
      .value("cancelled", id::IdentificationStatus::kCancelled);

  py::class_<id::ParameterEstimate>(m, "ParameterEstimate",
                                    "One parameter's estimate, in the unit `unit` (SI).")
      .def_readonly("name", &id::ParameterEstimate::name, "PlantParams field, e.g. 'k'")
      .def_readonly("unit", &id::ParameterEstimate::unit, "its SI unit, e.g. 'N/m'")
      .def_readonly("free", &id::ParameterEstimate::free, "estimated (else fixed)")
      .def_readonly("initial", &id::ParameterEstimate::initial, "initial value [unit]")
      .def_readonly("value", &id::ParameterEstimate::value, "estimate [unit]")
      .def_readonly("std_error", &id::ParameterEstimate::std_error, "standard error [unit]")
      .def_readonly("ci_lower", &id::ParameterEstimate::ci_lower, "95 % CI lower end [unit]")
      .def_readonly("ci_upper", &id::ParameterEstimate::ci_upper, "95 % CI upper end [unit]")
      .def_readonly("identifiable", &id::ParameterEstimate::identifiable, "")
      .def_readonly("at_bound", &id::ParameterEstimate::at_bound,
                    "the estimate sits on a bound: not identified")
      .def_property_readonly(
          "bounds",
          [](const id::ParameterEstimate& p) {
            return py::make_tuple(p.bounds.lower, p.bounds.upper);
          },
          "(lower, upper) of a free parameter [unit]")
      .def_readonly("robust_std_error", &id::ParameterEstimate::robust_std_error,
                    "HAC standard error; 0 when not computed [unit]")
      .def_readonly("robust_ci_lower", &id::ParameterEstimate::robust_ci_lower,
                    "robust 95 % interval, lower end [unit]")
      .def_readonly("robust_ci_upper", &id::ParameterEstimate::robust_ci_upper,
                    "robust 95 % interval, upper end [unit]")
      .def_readonly("windows_agree", &id::ParameterEstimate::windows_agree,
                    "the disjoint windows' estimates agree")
      .def_readonly("ci_contradicted", &id::ParameterEstimate::ci_contradicted,
                    "why the log's windows contradict the covariance interval ('' where they "
                    "do not; the CLI then prints none)")
      .def_readonly("robust_ci_contradicted", &id::ParameterEstimate::robust_ci_contradicted,
                    "why the log's windows contradict the robust interval ('' where they do not; "
                    "not empty exactly where windows_agree is false)")
      .def_readonly("ci_clipped", &id::ParameterEstimate::ci_clipped,
                    "the covariance interval reached past a bound and was cut to it")
      .def_readonly("robust_ci_clipped", &id::ParameterEstimate::robust_ci_clipped,
                    "the robust interval reached past a bound and was cut to it")
      .def("__repr__", [](const id::ParameterEstimate& p) {
        auto num = [](double x) { return py::repr(py::float_(x)).cast<std::string>(); };
        // No interval that the log's windows contradict (estimation.h).
        const std::string ci = p.ci_contradicted.empty()
                                   ? "[" + num(p.ci_lower) + ", " + num(p.ci_upper) + "]"
                                   : "n/a (" + p.ci_contradicted + ")";
        return "ParameterEstimate(" + p.name + " = " + num(p.value) + " " + p.unit + ", 95 % " +
               ci + (p.free ? "" : ", fixed") + ")";
      });

  py::class_<id::ChannelFit>(m, "ChannelFit", "Fit quality on one output channel.")
      .def_readonly("name", &id::ChannelFit::name, "channel")
      .def_readonly("unit", &id::ChannelFit::unit, "its SI unit")
      .def_readonly("rms", &id::ChannelFit::rms, "RMS of model - measured [unit]")
      .def_readonly("nrmse", &id::ChannelFit::nrmse, "rms / std(measured) [1]")
      .def_readonly("fit_percent", &id::ChannelFit::fit_percent, "100 (1 - nrmse) [%]");

  py::class_<id::Discontinuity>(m, "Discontinuity",
                                "A joint in a log: where one continuous record ends (log.h)")
      .def_readonly("sample", &id::Discontinuity::sample, "first sample after the joint")
      .def_readonly("t", &id::Discontinuity::t, "its time [s]")
      .def_readonly("channel", &id::Discontinuity::channel,
                    "'t', 'y', 'v', 'p1', 'p2', 'F', 'y, v' (kinematic) or 'given'")
      .def_readonly("jump", &id::Discontinuity::jump,
                    "the step [unit of the channel; s for t; m for the kinematic]")
      .def_readonly("z", &id::Discontinuity::z, "the statistic (time: step / median step) [1]")
      .def_readonly("message", &id::Discontinuity::message, "file:line and what was found")
      .def("__repr__", [](const id::Discontinuity& d) { return d.message; });

  py::class_<id::LogRecord>(m, "LogRecord", "One continuous record of a log: samples [first, last)")
      .def_readonly("first", &id::LogRecord::first, "first sample")
      .def_readonly("last", &id::LogRecord::last, "one past the last sample")
      .def_readonly("t_begin", &id::LogRecord::t_begin, "[s]")
      .def_readonly("t_end", &id::LogRecord::t_end, "[s]")
      .def_readonly("used", &id::LogRecord::used, "false: too short for the method, left out");

  py::class_<id::IdentificationResult>(m, "IdentificationResult",
                                       "The outcome of identify: a status (never an exception), "
                                       "the estimates with their intervals, the fit.")
      .def_readonly("status", &id::IdentificationResult::status, "IdentificationStatus")
      .def_readonly("message", &id::IdentificationResult::message, "the status in words")
      .def_readonly("parameters", &id::IdentificationResult::parameters,
                    "list of ParameterEstimate: the free ones first")
      .def_readonly("plant", &id::IdentificationResult::plant,
                    "the initial plant with the estimates substituted (PlantParams)")
      .def_readonly("channels", &id::IdentificationResult::channels, "list of ChannelFit")
      .def_readonly("not_identifiable", &id::IdentificationResult::not_identifiable, "names")
      .def_readonly("at_bound", &id::IdentificationResult::at_bound, "names")
      .def_readonly("iterations", &id::IdentificationResult::iterations, "Ceres iterations")
      .def_readonly("solve_time", &id::IdentificationResult::solve_time,
                    "wall time of the estimation [s]")
      .def_readonly("samples_used", &id::IdentificationResult::samples_used, "log samples used")
      .def_readonly("discontinuities", &id::IdentificationResult::discontinuities,
                    "list of Discontinuity: the joints found and given (empty: one record)")
      .def_readonly("records", &id::IdentificationResult::records,
                    "list of LogRecord: the continuous records the joints cut the log into")
      .def_readonly("records_split", &id::IdentificationResult::records_split,
                    "the estimate is over the records jointly")
      .def_readonly("correlation", &id::IdentificationResult::correlation,
                    "correlation of the free parameters, in `parameters` order, of the robust "
                    "covariance when computed, else of the classical one; 0 x 0 without a "
                    "covariance [1]")
      .def_property_readonly(
          "fits", [](const id::IdentificationResult& r) { return r.adequacy.fits; },
          "the model fits the log (adequacy verdict)")
      .def_property_readonly(
          "warnings", [](const id::IdentificationResult& r) { return r.adequacy.warnings; },
          "adequacy warnings")
      .def_property_readonly("usable", &id::IdentificationResult::ok,
                             "estimates usable (possibly with care)")
      .def_property_readonly("trusted", &id::IdentificationResult::trusted,
                             "converged, every free parameter identified, the model fits")
      .def(
          "parameter",
          [](const id::IdentificationResult& r, const std::string& name) {
            for (const id::ParameterEstimate& p : r.parameters) {
              if (p.name == name) return p;
            }
            throw py::key_error(name);
          },
          py::arg("name"), "The estimate called `name` (KeyError if absent).")
      .def("brief_report", &id::IdentificationResult::BriefReport,
           "status, one line per free parameter with its interval, one per channel")
      .def("__repr__", &id::IdentificationResult::BriefReport);
}

}  // namespace

void BindIdentify(py::module_& m) {
  py::register_exception<id::LogError>(m, "LogError", PyExc_ValueError).doc() =
      "A log that cannot be used (a ValueError), naming the file and line.";
  BindResult(m);

  m.def(
      "identify",
      [](py::object log_source, std::optional<PlantParams> plant,
         std::optional<std::vector<std::string>> free_parameters,
         std::map<std::string, std::string> units, double dt,
         std::map<std::string, std::pair<double, double>> bounds, const std::string& method,
         bool zoh, bool reference_instrument, std::optional<double> sigma_F,
         std::optional<int> max_iterations, std::optional<int> half_window, const std::string& loss,
         std::optional<int> windows, std::optional<int> filter_check, bool sampling_check,
         int iv_lag, std::optional<int> iv_past, bool discontinuity_check, int skip, bool no_header,
         const std::string& delimiter, py::object map, py::object mat_var,
         const std::string& mat_matrix) {
        id::IdentifyOptions options;
        if (method == "shooting") {
          options.method = id::IdentifyMethod::kShooting;
        } else if (method == "equation_error") {
          options.method = id::IdentifyMethod::kEquationError;
        } else {
          throw FieldError("method", "must be 'shooting' or 'equation_error'", method);
        }
        const id::Log log = LogFromPython(
            log_source, units,
            LogMappingFromPython(skip, no_header, delimiter, map, mat_var, mat_matrix, dt));
        options.bench = plant.value_or(DefaultPlant());
        if (free_parameters) options.free = *free_parameters;
        for (const auto& [name, b] : bounds) options.bounds[name] = id::Bounds{b.first, b.second};
        options.zoh_force = zoh;
        options.reference_instrument = reference_instrument;
        // The CLI's estimator settings (`bumpless identify --sigma-F ... --no-discontinuity-check`).
        if (loss == "none") {
          options.loss = id::RobustLoss::kNone;
        } else if (loss == "huber") {
          options.loss = id::RobustLoss::kHuber;
        } else if (loss == "cauchy") {
          options.loss = id::RobustLoss::kCauchy;
        } else {
          throw FieldError("loss", "must be 'none', 'huber' or 'cauchy'", loss);
        }
        options.sigma_F = sigma_F;
        options.max_iterations = max_iterations;
        options.half_window = half_window;
        options.windows = windows;
        options.filter_check = filter_check;
        options.sampling_check = sampling_check;
        options.instrument_lag = iv_lag;
        options.past_instruments = iv_past;
        options.discontinuity_check = discontinuity_check;
        // The library's plan (identify.h), as `bumpless identify` makes it: the defaults, the
        // tie F_S = F_C, the bounds' checks.
        return RunInterruptibly([&](std::stop_token stop) {
          options.stop = std::move(stop);
          return id::Identify(log, options).result;
        });
      },
      py::arg("log"), py::kw_only(), py::arg("plant") = py::none(), py::arg("free") = py::none(),
      py::arg("units") = std::map<std::string, std::string>{}, py::arg("dt") = 0.0,
      py::arg("bounds") = std::map<std::string, std::pair<double, double>>{},
      py::arg("method") = "shooting", py::arg("zoh") = false,
      py::arg("reference_instrument") = false, py::arg("sigma_F") = py::none(),
      py::arg("max_iterations") = py::none(), py::arg("half_window") = py::none(),
      py::arg("loss") = "none", py::arg("windows") = py::none(),
      py::arg("filter_check") = py::none(), py::arg("sampling_check") = true, py::arg("iv_lag") = 0,
      py::arg("iv_past") = py::none(), py::arg("discontinuity_check") = true, py::arg("skip") = 0,
      py::arg("no_header") = false, py::arg("delimiter") = "auto", py::arg("map") = py::none(),
      py::arg("mat_var") = py::none(), py::arg("mat_matrix") = "",
      "identify(log, *, plant=None, free=None, units={}, dt=0.0, bounds={}, method='shooting', "
      "zoh=False, reference_instrument=False, sigma_F=None, max_iterations=None, "
      "half_window=None, loss='none', windows=None, filter_check=None, sampling_check=True, "
      "iv_lag=0, iv_past=None, discontinuity_check=True, skip=0, no_header=False, "
      "delimiter='auto', map=None, mat_var=None, mat_matrix='') -> IdentificationResult\n\n"
      "Estimates plant parameters from a log: a file path (CSV / delimited text whose header "
      "names every column 'name [unit]', a raw DAQ export or a MAT file, read as `bumpless "
      "identify` reads it, with its mapping: skip, no_header, delimiter, map "
      "('CH=COL[:SCALE[:OFFSET[:UNIT]]]' items, a string or a list; a MAT matrix's columns), "
      "mat_var ('CH=VAR[:SCALE[:OFFSET[:UNIT]]]'), mat_matrix, the flags --skip, --no-header, "
      "--delimiter, --map, --mat-var, --mat-matrix) or a dict of 1-D arrays "
      "named t [s], u [V], y [m], v [m/s], p1 [Pa], p2 [Pa], F [N], y_d [m] (the reference "
      "position, the command the controller tracked), each in SI or in the unit "
      "units[name] gives (e.g. {'y': 'mm', 'p1': 'bar'}). dt > 0 [s] puts the samples on a "
      "uniform grid. `plant` gives the bench and the initial values (default: the default bench); "
      "`free` the parameters to estimate (default k, b, F_C, ra for shooting); `bounds` "
      "name -> (lower, upper) in SI. method 'shooting' (multiple shooting on y, p1, p2) or "
      "'equation_error' (the force balance); for it, zoh=True averages the force over the "
      "intervals the logged u is held (a controller at the log's rate, `bumpless identify --zoh`) "
      "and reference_instrument=True takes the log's y_d as instrument (`--iv-reference`: the "
      "estimate for a closed-loop log with noisy sensors; LogError without a y_d channel). "
      "The settings of `bumpless identify` (None: the method's default): sigma_F [N] "
      "(--sigma-F), max_iterations, half_window (equation error's Savitzky-Golay m, "
      "--half-window), loss ('none', 'huber', 'cauchy'), windows (the window check's K, 0: "
      "none), filter_check (its factor, 0: none), sampling_check (False: --no-sampling-check), "
      "iv_lag (instruments L samples back, --iv-lag), iv_past (K lags of the raw y, u, p1, p2 "
      "just before each equation's filter windows as instruments, --iv-past; 1 ... 64, with "
      "half_window 2 or 3), discontinuity_check (False: no search for "
      "state jumps; time gaps are joints still). The result's discontinuities and records say "
      "where the log is not one continuous record. "
      "Every estimate has its 95 % interval, classical and "
      "robust. Raises FieldError or LogError on invalid input; a failed estimation is the "
      "result's status. Releases the GIL; Ctrl-C stops the solver at its next iteration "
      "(KeyboardInterrupt).");
}

}  // namespace bumpless::python
