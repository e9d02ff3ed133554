// `bumpless robustness` (issue 18) on the real executable: thread counts give the same bytes,
// bad input exits 2 naming the flag and the field, no progress when stderr is not a terminal.
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/robustness_command.h"
#include "bumpless/core/simulator.h"
#include "bumpless/io/config.h"
#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using testing::Outcome;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

const std::string kScenario = BUMPLESS_SOURCE_DIR "/tests/apps/data/robustness_short.toml";
const std::string kBox = " --vary k=995:1005 --vary b=50:200 --vary \"M=5.88 kg:5.92 kg\" ";

TEST(RobustnessCliTest, TheJsonDoesNotDependOnTheThreadCount) {
  TempDir dir;
  const Outcome one = Bumpless(
      dir, "robustness " + kScenario + kBox + "--samples 8 --seed 5 --threads 1 --json one.json");
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(one.err, "");  // stderr is a file here: no progress display
  const Outcome two = Bumpless(
      dir, "robustness " + kScenario + kBox + "--samples 8 --seed 5 --threads 2 --json two.json");
  ASSERT_EQ(two.status, 0) << two.err;
  EXPECT_EQ(ReadText(dir / "one.json"), ReadText(dir / "two.json"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "one.json"));
  EXPECT_EQ(j["seed"], 5);
  EXPECT_EQ(j["samples"], 8);
  ASSERT_EQ(j["switches"].size(), 2u);
  EXPECT_EQ(j["switches"][1]["switch"], "phase 0 switch back");
  const double p = j["switches"][1]["probability"];
  EXPECT_EQ(p, static_cast<double>(j["switches"][1]["exceedances"]) / 8.0);
  EXPECT_LE(static_cast<double>(j["switches"][1]["interval"][0]), p);
  EXPECT_GE(static_cast<double>(j["switches"][1]["interval"][1]), p);
  EXPECT_EQ(j["parameters"][2]["name"], "M");
  EXPECT_EQ(j["parameters"][2]["lo"], 5.88);
  EXPECT_THAT(one.out, HasSubstr("phase 0 switch back"));
  EXPECT_THAT(one.out, HasSubstr("worst cases"));
}

TEST(RobustnessCliTest, BadInputExits2NamingTheField) {
  TempDir dir;
  struct Case {
    std::string args;
    std::string message;
  };
  const Case cases[] = {
      {"--vary k=2000:1000", "bumpless: --vary k=2000:1000: lo: must be <= hi (1000) (got 2000)"},
      {"--vary valve_bandwidth=-10:100", "--vary valve_bandwidth=-10:100: lo: must be"},
      {"--vary k=1:2 --target 1.5", "bumpless: --target: must be in ]0, 1[ (got 1.5)"},
      {"--vary k=1:2 --target 0", "bumpless: --target: must be in ]0, 1[ (got 0)"},
      {"--vary k=1:2 --confidence 1", "bumpless: --confidence: must be in ]0, 1[ (got 1)"},
      {"--vary k=1:2 --control-delay 2", "bumpless: --control-delay: must be 0 or 1"},
      {"--vary stiffness=1:2", "--vary stiffness=1:2: unknown plant parameter stiffness"},
      {"--normal k=1000:-5", "the standard deviation must be a finite number >= 0"},
      {"", "--vary, --normal or --bench: give at least one sampled parameter"},
  };
  for (const Case& c : cases) {
    const Outcome r = Bumpless(dir, "robustness " + kScenario + " --samples 2 " + c.args);
    EXPECT_EQ(r.status, 2) << c.args;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.args;
  }
}

TEST(RobustnessCliTest, TheControlDelayIsAFactorOfTheStudy) {
  // The same samples with and without the one-sample delay: the study says which it ran,
  // and the delay moves the switch-back peaks.
  TempDir dir;
  for (const char* delay : {"0", "1"}) {
    const Outcome r = Bumpless(dir, "robustness " + kScenario + kBox +
                                        "--samples 3 --threads 1 --control-delay " + delay +
                                        " --json d" + delay + ".json");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr(std::string("delay      ") + delay + " control period(s)"));
  }
  const nlohmann::json d0 = nlohmann::json::parse(ReadText(dir / "d0.json"));
  const nlohmann::json d1 = nlohmann::json::parse(ReadText(dir / "d1.json"));
  EXPECT_EQ(d0["control_delay"], 0);
  EXPECT_EQ(d1["control_delay"], 1);
  EXPECT_EQ(d0["worst_cases"].size(), d1["worst_cases"].size());
  EXPECT_NE(d0["switches"][1]["margin_N"]["min"], d1["switches"][1]["margin_N"]["min"]);
}

TEST(RobustnessCliTest, TheDelayProbabilityDrawsTheDelayPerSample) {
  // --delay-probability Q: each sample draws its own delay; the worst cases say which ran with
  // it, and the JSON does not depend on the thread count.
  TempDir dir;
  for (const char* threads : {"1", "2"}) {
    const Outcome r = Bumpless(dir, "robustness " + kScenario + kBox +
                                        "--samples 8 --seed 2 --worst 8 --delay-probability 0.5 "
                                        "--threads " +
                                        threads + " --json q" + threads + ".json");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_THAT(r.out, HasSubstr("with probability 0.5, drawn per sample"));
    EXPECT_THAT(r.out, HasSubstr(" delay="));
  }
  EXPECT_EQ(ReadText(dir / "q1.json"), ReadText(dir / "q2.json"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "q1.json"));
  EXPECT_EQ(j["delay_probability"], 0.5);
  int delayed = 0;
  ASSERT_EQ(j["worst_cases"].size(), 8u);  // every sample listed
  for (const nlohmann::json& w : j["worst_cases"]) delayed += w["control_delay"].get<int>();
  EXPECT_EQ(j["delayed_samples"], delayed);

  const Outcome both = Bumpless(dir, "robustness " + kScenario + kBox +
                                         "--samples 2 --delay-probability 0.5 --control-delay 1");
  EXPECT_EQ(both.status, 2);
  EXPECT_THAT(both.err, HasSubstr("--delay-probability: draws each sample's control delay"));
  const Outcome bad =
      Bumpless(dir, "robustness " + kScenario + kBox + "--samples 2 --delay-probability 1.5");
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("bumpless: --delay-probability: must be in [0, 1] (got 1.5)"));
}

// ---- tune --robust-target: the robust dead zone in `tune` (issue 18, deliver 2). ----

TEST(RobustnessCliTest, TuneFindsTheRobustDeadZoneOfTheRobustnessCommand) {
  // The same rigs (box, samples, seed) and target: tune's robust widths are the robustness
  // command's, next to tune's own analytic and minimal widths.
  TempDir dir;
  const std::string rigs = kBox + "--samples 12 --seed 3 --threads 2 ";
  const Outcome robustness =
      Bumpless(dir, "robustness " + kScenario + rigs + "--target 0.4 --quiet --json r.json");
  ASSERT_EQ(robustness.status, 0) << robustness.err;
  const Outcome tune = Bumpless(
      dir, "tune " + kScenario + " --dead-zone-only --robust-target 0.4" + rigs + "--json t.json");
  ASSERT_EQ(tune.status, 0) << tune.err;
  const nlohmann::json r = nlohmann::json::parse(ReadText(dir / "r.json"));
  const nlohmann::json t = nlohmann::json::parse(ReadText(dir / "t.json"));
  const nlohmann::json& robust = t["robust_dead_zone"];
  EXPECT_EQ(robust["target"], 0.4);
  EXPECT_EQ(robust["samples"], 12);
  EXPECT_EQ(robust["seed"], 3);
  EXPECT_EQ(robust["parameters"], (std::vector<std::string>{"k", "b", "M"}));
  ASSERT_EQ(robust["phases"].size(), r["robust_dead_zone"]["phases"].size());
  ASSERT_EQ(robust["phases"].size(), 1u);
  for (std::size_t p = 0; p < robust["phases"].size(); ++p) {
    const nlohmann::json& a = robust["phases"][p];
    const nlohmann::json& b = r["robust_dead_zone"]["phases"][p];
    EXPECT_EQ(a["found"], b["found"]);
    EXPECT_EQ(a["width_s"], b["width_s"]);
    EXPECT_EQ(a["robust_s"], a["found"].get<bool>() ? a["width_s"] : nlohmann::json(nullptr));
    EXPECT_EQ(a["exceedances"], b["exceedances"]);
    EXPECT_EQ(a["interval"], b["interval"]);
    EXPECT_EQ(a["sample_sets"], b["sample_sets"]);
    EXPECT_LE(static_cast<double>(a["interval"][1]), 0.4);
    EXPECT_EQ(a["analytic_s"], t["dead_zone"][p]["analytic_s"]);
    EXPECT_EQ(a["minimal_s"], t["dead_zone"][p]["minimal_s"]);
  }
  EXPECT_THAT(tune.out, HasSubstr("robust dead zone: P(switch-back peak > F_tol) <= 40 %"));

  struct Case {
    std::string args;
    std::string message;
  };
  const Case bad[] = {
      {"--robust-target 1.5 --vary k=1:2",
       "bumpless: --robust-target: must be in ]0, 1[ (got 1.5)"},
      {"--robust-target 0.1", "--robust-target: give at least one sampled parameter"},
      {"--vary k=1:2", "give --robust-target P"},
      {"--robust-target 0.1 --vary k=2000:1000", "--vary k=2000:1000: lo: must be <= hi"},
      {"--robust-target 0.1 --vary k=1:2 --confidence 0", "--confidence: must be in ]0, 1["},
  };
  for (const Case& c : bad) {
    const Outcome o =
        Bumpless(dir, "tune " + kScenario + " --dead-zone-only --samples 2 " + c.args);
    EXPECT_EQ(o.status, 2) << c.args;
    EXPECT_THAT(o.err, HasSubstr(c.message)) << c.args;
  }
}

// ---- --bench: the rig drawn from an identified bench's covariance. ----

// A bench of k, b, M with standard errors 50 N/m, 10 N s/m, 0.1 kg and correlations
// r(k, b) = -0.6, r(k, M) = 0.3, r(b, M) = 0.5 (positive definite: determinant 0.12).
io::PlantUncertainty ThreeParameterUncertainty() {
  io::PlantUncertainty u;
  u.names = {"k", "b", "M"};
  u.std_error = {50.0, 10.0, 0.1};
  u.correlation.resize(3, 3);
  u.correlation << 1.0, -0.6, 0.3, -0.6, 1.0, 0.5, 0.3, 0.5, 1.0;
  return u;
}

TEST(RobustnessBenchTest, TheSampleCovarianceIsTheBenchsCovariance) {
  // The bench file as identify writes it, read back, sampled 4000 times (no simulation runs):
  // every variance within 4 standard errors (sqrt(2 / n) relative), every correlation within
  // 4 (1 - r^2) / sqrt(n), the means within 4 sd / sqrt(n).
  TempDir dir;
  const io::PlantUncertainty u = ThreeParameterUncertainty();
  WriteText(dir / "bench.toml", io::FormatBenchToml(DefaultPlant(), u, "a test bench"));
  const io::ScenarioFile bench = io::ReadScenarioFile(dir / "bench.toml");
  ASSERT_TRUE(bench.uncertainty.has_value());
  optim::RobustnessOptions o;
  o.scenario = DefaultScenario();
  o.scenario.plant = bench.scenario.plant;
  o.gaussian = optim::GaussianAround(bench.scenario.plant, bench.uncertainty->names,
                                     io::CovarianceOf(*bench.uncertainty));
  o.samples = 4000;
  o.seed = 11;
  optim::Validate(o);
  const Eigen::Index n = 3;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd sum2 = Eigen::MatrixXd::Zero(n, n);
  for (std::size_t i = 0; i < o.samples; ++i) {
    std::vector<double> p;
    const Scenario s = optim::SampleScenario(o, i, &p);
    ASSERT_EQ(p.size(), 3u);
    EXPECT_EQ(s.plant.k, p[0]);
    EXPECT_EQ(s.plant.M, p[2]);
    const Eigen::Vector3d x(p[0], p[1], p[2]);
    sum += x;
    sum2 += x * x.transpose();
  }
  const double N = static_cast<double>(o.samples);
  const Eigen::VectorXd mean = sum / N;
  const Eigen::MatrixXd cov = sum2 / N - mean * mean.transpose();
  const Eigen::Vector3d truth(DefaultPlant().k, DefaultPlant().b, DefaultPlant().M);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double sd = u.std_error[static_cast<std::size_t>(i)];
    EXPECT_NEAR(mean[i], truth[i], 4.0 * sd / std::sqrt(N)) << u.names[i];
    EXPECT_NEAR(cov(i, i) / (sd * sd), 1.0, 4.0 * std::sqrt(2.0 / N)) << u.names[i];
    for (Eigen::Index j = 0; j < i; ++j) {
      const double r = u.correlation(i, j);
      EXPECT_NEAR(cov(i, j) / std::sqrt(cov(i, i) * cov(j, j)), r,
                  4.0 * (1.0 - r * r) / std::sqrt(N))
          << u.names[i] << ", " << u.names[j];
    }
  }
}

TEST(RobustnessBenchTest, TheCommandSamplesTheBenchAndRejectsABadMatrix) {
  TempDir dir;
  PlantParams plant = DefaultPlant();
  plant.k = 1010.0;  // the bench's plant is the mean
  WriteText(dir / "bench.toml",
            io::FormatBenchToml(plant, ThreeParameterUncertainty(), "a test bench"));
  const Outcome r = Bumpless(
      dir, "robustness " + kScenario + " --bench bench.toml --samples 3 --threads 1 --json b.json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("sampled    k [N/m] normal, mean 1010, sd 50 (truncated), "
                               "correlated: --bench bench.toml"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "b.json"));
  ASSERT_EQ(j["parameters"].size(), 3u);
  EXPECT_EQ(j["parameters"][0]["name"], "k");
  EXPECT_EQ(j["parameters"][0]["mean"], 1010.0);
  EXPECT_EQ(j["parameters"][1]["sd"], 10.0);
  EXPECT_EQ(j["bench"]["correlation"][0][1], -0.6);
  EXPECT_EQ(j["bench"]["names"][2], "M");

  struct Case {
    std::string table;
    std::string message;
  };
  const std::string head = "[uncertainty]\nnames = [\"k\", \"b\"]\nstd_error = [10, 1]\n";
  const Case cases[] = {
      {head + "correlation = [[1, 0.5], [0.4, 1]]\n",
       "bad.toml:4: uncertainty.correlation: must be symmetric: [0][1] = 0.5 but [1][0] = 0.4"},
      {"[uncertainty]\nnames = [\"k\", \"b\", \"M\"]\nstd_error = [10, 1, 0.1]\n"
       "correlation = [[1, 0.9, -0.9], [0.9, 1, 0.9], [-0.9, 0.9, 1]]\n",
       "bad.toml:4: uncertainty.correlation: must be positive semi-definite"},
      {head + "correlation = [[1, 0.5]]\n", "bad.toml:4: uncertainty.correlation: must be 2 x 2"},
      {"[plant]\nk = 1000\n", "--bench bad.toml: has no [uncertainty] table"},
  };
  for (const Case& c : cases) {
    WriteText(dir / "bad.toml", c.table);
    const Outcome bad =
        Bumpless(dir, "robustness " + kScenario + " --bench bad.toml --samples 2 --threads 1");
    EXPECT_EQ(bad.status, 2) << c.table;
    EXPECT_THAT(bad.err, HasSubstr(c.message)) << c.table;
  }
}

TEST(RobustnessBenchTest, TheBenchsSwitchingKeysOverrideTheScenarios) {
  // A bench commissioned with the re-initialised switch back says so in its [switching]
  // table: the study runs that policy (the keys it sets; the scenario's other keys stay).
  TempDir dir;
  const std::string bench = io::FormatBenchToml(DefaultPlant(), ThreeParameterUncertainty(), "b");
  WriteText(dir / "plain.toml", bench);
  WriteText(dir / "reinit.toml",
            bench + "\n[switching]\npolicy = \"reinitialised\"\nreinitialise = true\n");
  for (const char* name : {"plain", "reinit"}) {
    const Outcome r = Bumpless(dir, "robustness " + kScenario + " --bench " + name +
                                        ".toml --samples 2 --threads 1 --json " + name + ".json");
    ASSERT_EQ(r.status, 0) << r.err;
  }
  const nlohmann::json plain = nlohmann::json::parse(ReadText(dir / "plain.json"));
  const nlohmann::json reinit = nlohmann::json::parse(ReadText(dir / "reinit.json"));
  const io::ScenarioFile scenario = io::ReadScenarioFile(kScenario);
  EXPECT_EQ(plain["switching"]["policy"],
            std::string(ToString(scenario.scenario.switching.policy)));
  EXPECT_EQ(plain["switching"]["reinitialise"], false);
  EXPECT_EQ(reinit["switching"]["policy"], "reinitialised");
  EXPECT_EQ(reinit["switching"]["reinitialise"], true);
  EXPECT_EQ(reinit["F_tol_N"], plain["F_tol_N"]);  // a key the bench does not set
  EXPECT_NE(reinit["switches"][1]["margin_N"]["min"], plain["switches"][1]["margin_N"]["min"]);

  // A key the scenario sets away from its default and the bench does not set keeps the
  // scenario's value (the bench is read over the scenario's switching, not over the defaults).
  WriteText(dir / "tol.toml", "include = \"" + kScenario + "\"\n[switching]\nF_tol = \"1.5 N\"\n");
  const Outcome tol = Bumpless(dir,
                               "robustness tol.toml --bench reinit.toml --samples 2 "
                               "--threads 1 --json tol.json");
  ASSERT_EQ(tol.status, 0) << tol.err;
  const nlohmann::json tol_json = nlohmann::json::parse(ReadText(dir / "tol.json"));
  ASSERT_NE(DefaultScenario().switching.F_tol, 1.5);
  EXPECT_EQ(tol_json["F_tol_N"], 1.5);
  EXPECT_EQ(tol_json["switching"]["policy"], "reinitialised");
}

TEST(RobustnessBenchTest, IdentifyWritesTheCovarianceThatRobustnessSamples) {
  // identify --out-bench on the shipped commissioning log (F_S tied to F_C), then robustness
  // --bench on the file: the table holds the free parameters' robust standard errors of the
  // JSON, the tied F_S with correlation 1 to F_C, and every draw keeps F_S = F_C.
  TempDir dir;
  const Outcome id =
      Bumpless(dir, "identify " + testing::Quote(BUMPLESS_DATA_DIR "/logs/commissioning.csv") +
                        " --json id.json --out-bench identified.toml");
  ASSERT_EQ(id.status, 0) << id.err;
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "id.json"));
  const io::ScenarioFile bench = io::ReadScenarioFile(dir / "identified.toml");
  ASSERT_TRUE(bench.uncertainty.has_value());
  const io::PlantUncertainty& u = *bench.uncertainty;
  ASSERT_EQ(u.names, (std::vector<std::string>{"k", "b", "F_C", "ra", "F_S"}));
  for (std::size_t i = 0; i + 1 < u.names.size(); ++i) {
    EXPECT_EQ(u.std_error[i], static_cast<double>(j["parameters"][u.names[i]]["robust_std_error"]))
        << u.names[i];
  }
  EXPECT_EQ(u.std_error[4], u.std_error[2]);
  EXPECT_EQ(u.correlation(4, 2), 1.0);
  EXPECT_EQ(u.correlation.row(4).head(4), u.correlation.row(2).head(4));
  EXPECT_GT(u.correlation(0, 1), 0.0);  // k and b: both from the force's slope
  const Outcome r =
      Bumpless(dir, "robustness " + kScenario +
                        " --bench identified.toml --samples 4 --worst 4 --json r.json");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rj = nlohmann::json::parse(ReadText(dir / "r.json"));
  ASSERT_EQ(rj["worst_cases"].size(), 4u);
  for (const nlohmann::json& w : rj["worst_cases"]) {
    EXPECT_EQ(w["parameters"]["F_S"], w["parameters"]["F_C"]);
    EXPECT_NE(w["parameters"]["k"], j["parameters"]["k"]["estimate"]);
  }
}

// Issue 15: under mpirun the program loads its MPI transport, bumpless_mpi_transport.so, from
// beside itself or from the installed tree's library folder. A copy of the program in a folder
// without it, run as mpirun runs a rank (OMPI_COMM_WORLD_SIZE set; the module is missing, so MPI
// is never initialised), fails naming the module, the loader's reason and the Debian package.
TEST(RobustnessCliTest, UnderMpirunAMissingTransportIsNamed) {
#ifndef BUMPLESS_MPI_TRANSPORT_BUILT
  GTEST_SKIP() << "built without MPI: robustness runs on one rank under mpirun";
#else
  TempDir dir;
  const std::filesystem::path copy = dir / "bumpless";
  std::filesystem::copy_file(BUMPLESS_EXECUTABLE, copy);
  const std::string command = "cd " + testing::Quote(dir.path().string()) +
                              " && OMPI_COMM_WORLD_SIZE=2 " + testing::Quote(copy.string()) +
                              " robustness " + kScenario + kBox + "--samples 2 >out.txt 2>err.txt";
  const int rc = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(rc)) << command;
  EXPECT_EQ(WEXITSTATUS(rc), 1);
  const std::string err = ReadText(dir / "err.txt");
  EXPECT_THAT(err, ::testing::StartsWith("bumpless: robustness: mpirun launched the program"));
  for (const char* text :
       {"bumpless_mpi_transport.so cannot be loaded", "No such file or directory", "libopenmpi3"}) {
    EXPECT_THAT(err, HasSubstr(text));
  }
  EXPECT_EQ(ReadText(dir / "out.txt"), "");
#endif
}

}  // namespace
}  // namespace bumpless::app
