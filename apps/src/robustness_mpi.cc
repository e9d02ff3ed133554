// DistributedRun over MPI (robustness_mpi.h): the samples' split and their bytes here, the MPI
// calls in bumpless_mpi_transport.so (mpi_transport.h), loaded only when mpirun launched the
// program.
#include "robustness_mpi.h"

#include <dlfcn.h>
#include <link.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "bumpless/io/runtime_library.h"
#include "mpi_transport.h"

// The module's file name, and the installed module's folder relative to the installed program's
// (apps/CMakeLists.txt).
#ifndef BUMPLESS_MPI_TRANSPORT
#error \
    "BUMPLESS_MPI_TRANSPORT (the MPI transport module's file name) is defined by apps/CMakeLists.txt"
#endif
#ifndef BUMPLESS_MPI_TRANSPORT_FROM_BINDIR
#error \
    "BUMPLESS_MPI_TRANSPORT_FROM_BINDIR (the module's folder from the program's) is defined by apps/CMakeLists.txt"
#endif

namespace bumpless::app {
namespace {

/// The transport's functions (mpi_transport.h).
struct Transport {
  decltype(&::bumpless_mpi_begin) begin = nullptr;
  decltype(&::bumpless_mpi_end) end = nullptr;
  decltype(&::bumpless_mpi_sum) sum = nullptr;
  decltype(&::bumpless_mpi_max) max = nullptr;
  decltype(&::bumpless_mpi_gather_count) gather_count = nullptr;
  decltype(&::bumpless_mpi_gather_bytes) gather_bytes = nullptr;
  std::string error;  // empty: every function resolved
};

// Marks this file's object (the program, or a shared library linking bumpless_app) for dladdr.
const char kHere = 0;

/// The folder of the object this code is in: the shared library's, or the program's
/// (/proc/self/exe: the main program's name in the link map is empty).
std::filesystem::path FolderOfThisObject() {
  Dl_info info{};
  link_map* map = nullptr;
  if (::dladdr1(&kHere, &info, reinterpret_cast<void**>(&map), RTLD_DL_LINKMAP) != 0 &&
      map != nullptr && map->l_name != nullptr && map->l_name[0] == '/') {
    return std::filesystem::path(map->l_name).parent_path();
  }
  std::error_code e;
  const std::filesystem::path program = std::filesystem::read_symlink("/proc/self/exe", e);
  return e ? std::filesystem::path() : program.parent_path();
}

/// The module beside the program or library (the build tree), then in the installed tree's
/// library folder.
Transport LoadTransport() {
  Transport t;
  const std::filesystem::path here = FolderOfThisObject();
  const std::string beside = (here / BUMPLESS_MPI_TRANSPORT).string();
  const std::string installed = (here / BUMPLESS_MPI_TRANSPORT_FROM_BINDIR / BUMPLESS_MPI_TRANSPORT)
                                    .lexically_normal()
                                    .string();
  io::RuntimeLibrary library = io::RuntimeLibrary::Open({beside.c_str(), installed.c_str()});
  if (!library.loaded()) {
    t.error = fmt::format(
        "robustness: mpirun launched the program, and its MPI transport {} cannot be loaded "
        "({}); it is built beside the program and installed in its library folder with Open "
        "MPI's libmpi (Debian: libopenmpi3)",
        BUMPLESS_MPI_TRANSPORT, library.error());
    return t;
  }
  if (!(library.Resolve("bumpless_mpi_begin", t.begin) &&
        library.Resolve("bumpless_mpi_end", t.end) && library.Resolve("bumpless_mpi_sum", t.sum) &&
        library.Resolve("bumpless_mpi_max", t.max) &&
        library.Resolve("bumpless_mpi_gather_count", t.gather_count) &&
        library.Resolve("bumpless_mpi_gather_bytes", t.gather_bytes))) {
    t.error = "robustness: " + library.error();
  }
  return t;
}

/// @throws std::runtime_error when the module cannot be loaded.
const Transport& LoadedTransport() {
  static const Transport transport = LoadTransport();  // once per process
  if (!transport.error.empty()) throw std::runtime_error(transport.error);
  return transport;
}

/// @throws std::runtime_error when an MPI call failed (MPI's default handler aborts first).
void Check(int status, const char* call) {
  if (status != 0)
    throw std::runtime_error(fmt::format("robustness: {} failed ({})", call, status));
}

bool LaunchedByMpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr ||
         std::getenv("PMIX_RANK") != nullptr;
}

// A sample as 8-byte words: index, seed, status, control delay, the parameters, the peaks, the
// floors (one per peak).
void Pack(const optim::RobustnessSample& s, std::vector<unsigned char>& out) {
  const auto word = [&out](const void* p) {
    const auto* b = static_cast<const unsigned char*>(p);
    out.insert(out.end(), b, b + 8);
  };
  const std::uint64_t index = s.index, status = static_cast<std::uint64_t>(s.status),
                      delay = static_cast<std::uint64_t>(s.control_delay);
  word(&index);
  word(&s.seed);
  word(&status);
  word(&delay);
  for (const double& x : s.parameters) word(&x);
  for (const double& x : s.peaks) word(&x);
  for (const double& x : s.floors) word(&x);
}

optim::RobustnessSample Unpack(const unsigned char* p, std::size_t parameters, std::size_t peaks) {
  const auto word = [&p](void* to) {
    std::memcpy(to, p, 8);
    p += 8;
  };
  optim::RobustnessSample s;
  std::uint64_t index = 0, status = 0, delay = 0;
  word(&index);
  word(&s.seed);
  word(&status);
  word(&delay);
  s.index = static_cast<std::size_t>(index);
  s.status = static_cast<SimulationStatus>(status);
  s.control_delay = static_cast<int>(delay);
  s.parameters.resize(parameters);
  for (double& x : s.parameters) word(&x);
  s.peaks.resize(peaks);
  for (double& x : s.peaks) word(&x);
  s.floors.resize(peaks);
  for (double& x : s.floors) word(&x);
  return s;
}

}  // namespace

DistributedRun DistributedRun::Begin() {
  DistributedRun run;
  if (!LaunchedByMpirun()) return run;
  const Transport& mpi = LoadedTransport();
  int initialised = 0;
  Check(mpi.begin(&run.rank_, &run.size_, &initialised), "MPI_Init");
  run.initialised_ = initialised != 0;
  return run;
}

DistributedRun::~DistributedRun() {
  if (initialised_) LoadedTransport().end();
}

std::vector<optim::RobustWidth> DistributedRun::RobustDeadZone(
    const optim::RobustnessOptions& o, optim::RobustDeadZoneOptions r) const {
  if (size_ == 1) return optim::RobustDeadZone(o, r);
  const optim::SampleSlice slice = optim::SliceOfSamples(o.samples, rank_, size_);
  r.begin = slice.begin;
  r.end = slice.end;
  r.sum = [](std::size_t mine) {
    std::uint64_t total = 0;
    Check(LoadedTransport().sum(static_cast<std::uint64_t>(mine), &total), "MPI_Allreduce");
    return static_cast<std::size_t>(total);
  };
  return optim::RobustDeadZone(o, r);
}

std::optional<std::vector<optim::RobustnessSample>> DistributedRun::RunSamples(
    const optim::RobustnessOptions& o) const {
  if (size_ == 1) return optim::RunRobustnessSamples(o, 0, o.samples);
  const optim::SampleSlice slice = optim::SliceOfSamples(o.samples, rank_, size_);
  std::vector<unsigned char> mine;
  std::exception_ptr error;
  try {
    for (const optim::RobustnessSample& s :
         optim::RunRobustnessSamples(o, slice.begin, slice.end)) {
      Pack(s, mine);
    }
  } catch (...) {
    error = std::current_exception();
  }
  int failed = error ? 1 : 0, any_failed = 0;
  const Transport& mpi = LoadedTransport();
  Check(mpi.max(failed, &any_failed), "MPI_Allreduce");
  if (error) std::rethrow_exception(error);
  if (any_failed) throw std::runtime_error("robustness: another MPI rank failed");

  const int bytes = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size_)), offsets(counts.size());
  Check(mpi.gather_count(bytes, counts.data()), "MPI_Gather");
  std::vector<unsigned char> all;
  if (root()) {
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      offsets[r] = static_cast<int>(total);
      total += static_cast<std::size_t>(counts[r]);
    }
    all.resize(total);
  }
  Check(mpi.gather_bytes(mine.data(), bytes, all.data(), counts.data(), offsets.data()),
        "MPI_Gatherv");
  if (!root()) return std::nullopt;
  const std::size_t parameters = optim::SampledParameterNames(o).size();
  const std::size_t peaks = optim::StudiedSwitches(o.scenario).size();
  const std::size_t record = 8 * (4 + parameters + 2 * peaks);  // peaks and floors
  std::vector<optim::RobustnessSample> samples;
  samples.reserve(o.samples);
  for (std::size_t at = 0; at + record <= all.size(); at += record) {
    samples.push_back(Unpack(all.data() + at, parameters, peaks));
  }
  return samples;
}

}  // namespace bumpless::app
