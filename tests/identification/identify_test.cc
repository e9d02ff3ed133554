// identify.h: one request -> plan -> estimate, the decisions `bumpless identify` and Python's
// identify share.
#include "bumpless/identification/identify.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/plant_fields.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/free_parameters.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

TEST(PlantFieldsTest, TheTableIsForEachFieldsNamesAndUnits) {
  PlantParams p;
  std::vector<std::string> names, units;
  ForEachField(p, [&](const char* n, double&, const char* u) {
    names.push_back(n);
    units.push_back(u);
  });
  ASSERT_EQ(PlantFields().size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(PlantFields()[i].name, names[i]);
    EXPECT_EQ(PlantFieldUnit(names[i]), units[i]);
  }
  EXPECT_EQ(PlantFieldUnit("kk"), "");
  EXPECT_EQ(FindPlantField("kk"), nullptr);
  EXPECT_EQ(PlantFieldOf(p, "k"), &p.k);
  EXPECT_EQ(PlantFieldOf(p, "kk"), nullptr);
  EXPECT_EQ(PlantFieldList().substr(0, 14), "M, b, k, g, F_");
}

TEST(IdentifyTest, InvalidRequestsNameTheOptionAndTheEntry) {
  const auto error = [](const IdentifyOptions& o) {
    try {
      Validate(o);
    } catch (const FieldError& e) {
      return e.path() + " | " + e.detail();
    }
    return std::string("valid");
  };
  IdentifyOptions o;
  EXPECT_EQ(error(o), "valid");
  o.free = {"k", "S"};
  EXPECT_EQ(error(o),
            "free[1] | cannot be estimated by the shooting method (allowed: M, k, b, F_C, F_S, "
            "v_s, F_offset, ra, beta, V0, valve_bandwidth, valve_damping)");
  o.free = {"k", "kk"};
  EXPECT_TRUE(error(o).starts_with("free[1] | unknown parameter (expected one of M, b, k, "))
      << error(o);
  o.free = {"k", "k"};
  EXPECT_EQ(error(o), "free[1] | listed twice");
  o = {};
  o.fixed["k"] = 2500.0;  // k is free by default
  EXPECT_EQ(error(o), "fixed.k | is also free (free): a parameter is free or fixed");
  o = {};
  o.start["M"] = 5.0;
  EXPECT_EQ(error(o), "start.M | is not free: only free parameters start");
  o = {};
  o.bounds["M"] = {1.0, 10.0};
  EXPECT_EQ(error(o), "bounds.M | is not free (free): only free parameters have bounds");
  o.bounds = {{"k", {5.0, 1.0}}};
  EXPECT_EQ(error(o), "bounds.k | the lower bound must be below the upper one (got 5 >= 1 N/m)");
  // Below the parameter's domain (k >= 0): was accepted, and the estimate ended at k = -1e5
  // N/m on a log without valve excitation.
  o.bounds = {{"k", {-1e5, 1e5}}};
  EXPECT_EQ(error(o),
            "bounds.k | the lower bound must be >= 0 N/m (k cannot be negative) (got "
            "-100000 N/m)");
  o.free = {"M", "b", "k", "F_offset"};
  o.method = IdentifyMethod::kEquationError;
  o.bounds = {{"M", {-10.0, 10.0}}};
  EXPECT_EQ(error(o),
            "bounds.M | the lower bound must be >= 0 kg (M cannot be negative) (got -10 "
            "kg)");
  o.bounds = {{"F_offset", {-1e6, 1e6}}, {"M", {0.0, 10.0}}};
  EXPECT_EQ(error(o), "valid");
  o = {};
  o.bounds = {{"k", {3000.0, 1e6}}};
  EXPECT_EQ(error(o),
            "bounds.k | the start value 1000 N/m is outside [3000, 1e+06] (give one inside with "
            "start['k'])");
  // The hint is text with "{}" for the name, not a format string: other braces stay.
  IdentifyOptionNames names;
  names.start_hint = "--start {}=VALUE {or {{}} a bench}";
  try {
    Validate(o, names);
    ADD_FAILURE() << "the start outside its bounds was accepted";
  } catch (const FieldError& e) {
    EXPECT_TRUE(std::string(e.detail())
                    .ends_with("(give one inside with --start k=VALUE {or {k} a "
                               "bench})"))
        << e.detail();
  }
  o.start["k"] = 4000.0;  // a start inside makes the bounds valid
  EXPECT_EQ(error(o), "valid");
  o = {};
  o.windows = 1;
  EXPECT_EQ(error(o), "windows | must be 0 (no check) or 2 ... 100 (got 1)");
  o = {};
  o.method = IdentifyMethod::kEquationError;
  o.instrument_lag = 22;
  EXPECT_EQ(error(o),
            "instrument_lag | must be at least 23 samples (2 m + 3, half window m = 10): a "
            "shorter lag is inside the filter windows, so its instruments are not independent of "
            "the equation error (got 22)");
  o.zoh_force = true;
  o.instrument_lag = 45;
  EXPECT_TRUE(error(o).starts_with(
      "instrument_lag | must be at least 46 samples (4 m + 6 with zoh_force, half window m = 10)"))
      << error(o);
}

// The estimator settings are checked by the request (as `bumpless identify` needs them, before
// the log is read): each error names the setting's path, in the caller's spelling when given.
TEST(IdentifyTest, InvalidEstimatorSettingsNameTheirOption) {
  const auto error = [](const IdentifyOptions& o, const IdentifyOptionNames& names) {
    try {
      Validate(o, names);
    } catch (const FieldError& e) {
      return e.path() + " | " + e.detail();
    }
    return std::string("valid");
  };
  IdentifyOptionNames flags;
  flags.segment_samples = "--segment";
  flags.max_iterations = "--max-iterations";
  flags.half_window = "--half-window";
  flags.sigma_y = "--sigma-y";
  flags.sigma_p = "--sigma-p";
  flags.sigma_F = "--sigma-F";
  flags.zoh_force = "--zoh";
  flags.instrument_lag = "--iv-lag";
  flags.reference_instrument = "--iv-reference";
  flags.free = "--free";
  flags.method_hint = "--method {}";
  struct Case {
    IdentifyMethod method;
    void (*set)(IdentifyOptions&);
    std::string library;  // with the default names
    std::string renamed;  // with `flags`
  };
  const IdentifyMethod shooting = IdentifyMethod::kShooting;
  const IdentifyMethod equation_error = IdentifyMethod::kEquationError;
  const std::vector<Case> cases = {
      {shooting, [](IdentifyOptions& o) { o.segment_samples = 1; },
       "segment_samples | must be an integer >= 2 (got 1)",
       "--segment | must be an integer >= 2 (got 1)"},
      {shooting, [](IdentifyOptions& o) { o.max_iterations = 0; },
       "max_iterations | must be an integer >= 1 (got 0)",
       "--max-iterations | must be an integer >= 1 (got 0)"},
      {equation_error, [](IdentifyOptions& o) { o.half_window = 1; },
       "half_window | must be an integer >= 2 (got 1)",
       "--half-window | must be an integer >= 2 (got 1)"},
      {shooting, [](IdentifyOptions& o) { o.sigma_y = -1e-3; },
       "sigma_y | must be > 0 m (got -0.001)", "--sigma-y | must be > 0 m (got -0.001)"},
      {shooting, [](IdentifyOptions& o) { o.sigma_p = 0.0; }, "sigma_p | must be > 0 Pa (got 0)",
       "--sigma-p | must be > 0 Pa (got 0)"},
      {equation_error, [](IdentifyOptions& o) { o.sigma_F = std::nan(""); },
       "sigma_F | must be > 0 N (got nan)", "--sigma-F | must be > 0 N (got nan)"},
      {shooting, [](IdentifyOptions& o) { o.zoh_force = true; },
       "zoh_force | used by the equation-error method only",
       "--zoh | used by --method equation-error only"},
      {shooting, [](IdentifyOptions& o) { o.instrument_lag = 60; },
       "instrument_lag | used by the equation-error method only",
       "--iv-lag | used by --method equation-error only"},
      {shooting, [](IdentifyOptions& o) { o.reference_instrument = true; },
       "reference_instrument | used by the equation-error method only",
       "--iv-reference | used by --method equation-error only"},
      {equation_error,
       [](IdentifyOptions& o) {
         o.reference_instrument = true;
         o.instrument_lag = 60;
       },
       "reference_instrument | give one instrument: the reference y_d or the lagged regressors "
       "(instrument_lag), not both",
       "--iv-reference | give one instrument: the reference y_d or the lagged regressors "
       "(--iv-lag), not both"},
      {equation_error,
       [](IdentifyOptions& o) {
         o.reference_instrument = true;
         o.free = {"M", "b", "k", "F_C", "v_s"};
       },
       "reference_instrument | instrumental variables need a model linear in the free "
       "parameters: v_s cannot be free (free)",
       "--iv-reference | instrumental variables need a model linear in the free parameters: v_s "
       "cannot be free (--free)"},
      {equation_error,
       [](IdentifyOptions& o) {
         o.instrument_lag = 60;
         o.loss = RobustLoss::kHuber;
       },
       "instrument_lag | instrumental variables take no robust loss (the loss must be none)",
       "--iv-lag | instrumental variables take no robust loss (the loss must be none)"},
      {shooting, [](IdentifyOptions& o) { o.half_window = 20; },
       "half_window | used by the equation-error method only",
       "--half-window | used by --method equation-error only"},
      {equation_error, [](IdentifyOptions& o) { o.segment_samples = 50; },
       "segment_samples | used by the shooting method only",
       "--segment | used by --method shooting only"},
      {equation_error, [](IdentifyOptions& o) { o.sigma_y = 1e-5; },
       "sigma_y | used by the shooting method only", "--sigma-y | used by --method shooting only"},
      {equation_error, [](IdentifyOptions& o) { o.sigma_p = 1e4; },
       "sigma_p | used by the shooting method only", "--sigma-p | used by --method shooting only"},
  };
  for (const Case& c : cases) {
    IdentifyOptions o;
    o.method = c.method;
    EXPECT_EQ(error(o, {}), "valid") << c.library;
    c.set(o);
    EXPECT_EQ(error(o, {}), c.library);
    EXPECT_EQ(error(o, flags), c.renamed);
    EXPECT_THROW(PlanIdentification(o), FieldError) << c.library;  // the plan refuses it too
  }
}

TEST(IdentifyTest, ThePlanAppliesTheDefaultsTheStartAndFixedValuesAndTheTie) {
  IdentifyOptions o;
  o.bench.F_C = 20.0;
  o.bench.F_S = 30.0;
  o.fixed["M"] = 7.0;
  o.start["k"] = 4000.0;
  o.bounds["k"] = {100.0, 1e5};
  o.windows = 0;
  o.segment_samples = 50;
  IdentifyPlan plan = PlanIdentification(o);
  EXPECT_EQ(plan.free, DefaultShootingFree());
  EXPECT_TRUE(plan.tied);  // F_C free, F_S neither free nor fixed
  EXPECT_EQ(plan.plant.F_S, 20.0);
  EXPECT_EQ(plan.plant.M, 7.0);
  EXPECT_EQ(plan.plant.k, 4000.0);
  EXPECT_EQ(plan.fixed, std::vector<std::string>{"M"});
  EXPECT_EQ(plan.shooting.initial.k, 4000.0);
  EXPECT_TRUE(plan.shooting.static_equals_coulomb);
  EXPECT_EQ(plan.shooting.bounds.at("k").lower, 100.0);
  EXPECT_EQ(plan.shooting.uncertainty.windows, 0);
  EXPECT_EQ(plan.shooting.segment_samples, 50u);
  // A fixed F_S is the user's value: no tie.
  o.fixed["F_S"] = 25.0;
  plan = PlanIdentification(o);
  EXPECT_FALSE(plan.tied);
  EXPECT_EQ(plan.plant.F_S, 25.0);
  // The equation-error options get the method's own settings.
  IdentifyOptions e;
  e.method = IdentifyMethod::kEquationError;
  e.free = {"M", "b", "k", "F_C"};
  e.half_window = 12;
  e.zoh_force = true;
  plan = PlanIdentification(e);
  EXPECT_TRUE(plan.tied);
  EXPECT_TRUE(plan.equation_error.static_equals_coulomb);
  EXPECT_EQ(plan.equation_error.differentiator.half_window, 12);
  EXPECT_TRUE(plan.equation_error.zoh_force);
}

TEST(IdentifyTest, IdentifyIsTheEstimatorOnThePlansOptionsAndNamesWhereEachValueCameFrom) {
  testing::SyntheticOptions so;
  so.plant = testing::AcceptanceBench();
  so.duration = 6.0;
  so.log_force = true;
  const Log log = testing::MakeSyntheticLog(so);
  IdentifyOptions o;
  o.method = IdentifyMethod::kEquationError;
  o.bench = so.plant;
  o.free = {"M", "b", "k", "F_C"};
  o.fixed["g"] = so.plant.g;
  o.windows = 0;
  const Identification id = Identify(log, o);
  const IdentificationResult direct = EstimateMechanical(log, PlanIdentification(o).equation_error);
  ASSERT_EQ(id.result.parameters.size(), direct.parameters.size());
  for (std::size_t i = 0; i < direct.parameters.size(); ++i) {
    EXPECT_EQ(id.result.parameters[i].value, direct.parameters[i].value);
    EXPECT_EQ(id.result.parameters[i].robust_std_error, direct.parameters[i].robust_std_error);
  }
  std::size_t fields = 0;
  for (const FixedParameter& f : id.fixed) {
    ++fields;
    EXPECT_EQ(f.unit, PlantFieldUnit(f.name));
    if (f.name == "g") {
      EXPECT_EQ(f.source, ValueSource::kFixed);
    } else if (f.name == "S") {
      EXPECT_EQ(f.source, ValueSource::kBench);
    }
    if (f.name == "F_S") {
      EXPECT_EQ(f.source, ValueSource::kTied);
      EXPECT_EQ(f.value, id.result.Parameter("F_C").value);
    }
  }
  EXPECT_EQ(fields, PlantFields().size() - o.free.size());
  EXPECT_EQ(id.WritesBench(true), true);
  EXPECT_EQ(id.WritesBench(false), id.result.trusted());
  EXPECT_EQ(id.Distrust().empty(), id.result.trusted());
  // The bench's uncertainty: the free parameters, then the tied F_S moving with F_C.
  const ParameterUncertainty u = id.BenchUncertainty();
  ASSERT_EQ(u.names, (std::vector<std::string>{"M", "b", "k", "F_C", "F_S"}));
  ASSERT_EQ(u.correlation.rows(), 5);
  EXPECT_EQ(u.std_error[4], u.std_error[3]);
  EXPECT_EQ(u.std_error[3], id.result.Parameter("F_C").robust_std_error);
  EXPECT_EQ(u.correlation(4, 4), 1.0);
  EXPECT_EQ(u.correlation(4, 0), u.correlation(3, 0));
  EXPECT_EQ(u.correlation(2, 4), u.correlation(2, 3));
}

// The reference instrument from the log's y_d: the estimator with EquationErrorOptions::reference
// = y_d, bit for bit; a log without y_d is refused before any work, naming the file, the column
// and the option in the caller's spelling.
TEST(IdentifyTest, TheReferenceInstrumentIsTheLogsReferencePosition) {
  testing::SyntheticOptions so;
  so.plant = testing::AcceptanceBench();
  so.plant.F_C = so.plant.F_S = 0.0;
  so.duration = 6.0;
  Log log = testing::MakeSyntheticLog(so);
  ASSERT_TRUE(log.has_reference());
  IdentifyOptions o;
  o.method = IdentifyMethod::kEquationError;
  o.bench = so.plant;
  o.free = {"M", "b", "k", "F_offset"};
  o.windows = 0;
  o.reference_instrument = true;
  const IdentifyPlan plan = PlanIdentification(o);
  EXPECT_TRUE(plan.reference_instrument);
  EXPECT_TRUE(plan.equation_error.reference.empty());  // the log's, at the run
  const Identification id = RunIdentification(log, plan);
  EquationErrorOptions direct = plan.equation_error;
  direct.reference = log.y_d;
  const IdentificationResult r = EstimateMechanical(log, direct);
  ASSERT_EQ(id.result.status, r.status) << id.result.BriefReport();
  for (const char* name : {"M", "b", "k", "F_offset"}) {
    EXPECT_EQ(id.result.Parameter(name).value, r.Parameter(name).value) << name;
    EXPECT_EQ(id.result.Parameter(name).robust_std_error, r.Parameter(name).robust_std_error);
  }
  // Least squares is another estimate (no instrument).
  o.reference_instrument = false;
  EXPECT_NE(Identify(log, o).result.Parameter("M").value, r.Parameter("M").value);
  o.reference_instrument = true;
  log.y_d.clear();
  log.source = "rig.csv";
  IdentifyOptionNames flags;
  flags.reference_instrument = "--iv-reference";
  for (const bool run : {false, true}) {
    try {
      if (run) {
        Identify(log, o, flags);
      } else {
        RequireLog(log, PlanIdentification(o, flags));
      }
      ADD_FAILURE() << "no error";
    } catch (const LogError& e) {
      EXPECT_EQ(std::string(e.what()),
                "rig.csv: missing required column 'y_d' (needed by --iv-reference: the reference "
                "position, the command the controller tracked, e.g. a column 'y_d [mm]')");
    }
  }
}

}  // namespace
}  // namespace bumpless::identification
