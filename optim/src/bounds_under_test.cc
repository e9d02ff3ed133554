#include "bumpless/optim/bounds_under_test.h"

#include <atomic>
#include <memory>
#include <stdexcept>
#include <utility>

namespace bumpless::optim {

std::vector<NamedConvergenceBound> ConvergenceBoundsUnderTest(bool mutations) {
  std::vector<NamedConvergenceBound> out;
  out.push_back({"closed form (ComputeAnalyticDeadZone)", CorrectedClosedFormBound(), true, {}});
  if (mutations) {
    // PaperPrintedCaseOneBound: the corrected closed form for every root case but complex.
    out.push_back(
        {"mutation: paper eq. 40/41 as printed", PaperPrintedCaseOneBound(), false,
         [](const ResidualLoad& load) { return ClassifyRoots(load) != RootCase::kComplex; }});
    out.push_back({"mutation: closed form / 1.5",
                   ScaledBound(CorrectedClosedFormBound(), 1.0 / 1.5),
                   false,
                   {}});
  }
  return out;
}

std::vector<NamedFrictionBound> FrictionBoundsUnderTest(bool mutations) {
  std::vector<NamedFrictionBound> out;
  out.push_back({"time to rest band (TimeToRestBand)", TimeToRestBandBound(), true});
  if (mutations) {
    out.push_back({"mutation: time to rest band / 3",
                   ScaledFrictionBound(TimeToRestBandBound(), 1.0 / 3.0), false});
  }
  return out;
}

ConvergenceVerifications VerifyConvergenceBounds(const ResidualBox& box,
                                                 const std::vector<NamedConvergenceBound>& bounds,
                                                 const VerifierOptions& options) {
  ConvergenceVerifications out;
  if (bounds.empty()) return out;
  // While the first bound is verified: whether bound i's equals_first_at held at every load the
  // verifier evaluated it at (the bound must be callable concurrently: atomics).
  const size_t n = bounds.size();
  const auto agrees = std::make_shared<std::vector<std::atomic<bool>>>(n);
  for (size_t i = 0; i < n; ++i) (*agrees)[i] = static_cast<bool>(bounds[i].equals_first_at);
  const ConvergenceBound& first = bounds[0].bound;
  if (!first)
    throw std::invalid_argument("bounds[0].bound: must be callable (got an empty function)");
  const ConvergenceBound recording = [&first, &bounds, agrees](const ResidualLoad& load,
                                                               const ResidualTolerances& tol,
                                                               const ResidualState& x0) {
    for (size_t i = 1; i < bounds.size(); ++i) {
      if (!(*agrees)[i].load(std::memory_order_relaxed)) continue;
      bool same = false;
      try {
        same = bounds[i].equals_first_at(load);
      } catch (...) {
        same = false;  // never changes the first bound's value
      }
      if (!same) (*agrees)[i].store(false, std::memory_order_relaxed);
    }
    return first(load, tol, x0);
  };
  out.results.push_back(VerifyConvergenceBound(box, recording, options));
  out.reused.push_back(false);
  for (size_t i = 1; i < n; ++i) {
    const bool reuse = (*agrees)[i].load();
    out.results.push_back(reuse ? out.results.front()
                                : VerifyConvergenceBound(box, bounds[i].bound, options));
    out.reused.push_back(reuse);
  }
  return out;
}

void Validate(const VerificationSetOptions& o) {
  Validate(o.options, "verify.options");
}

bool VerificationSetResult::ok() const {
  bool holds = true;
  const size_t boxes = bounds.empty() ? 0 : residual.size() / bounds.size();
  for (size_t i = 0; i < residual.size(); ++i) {
    if (bounds[i / boxes].corrected) holds = holds && residual[i].ok();
  }
  const size_t friction_boxes =
      friction_bounds.empty() ? 0 : friction.size() / friction_bounds.size();
  for (size_t i = 0; i < friction.size(); ++i) {
    if (friction_bounds[i / friction_boxes].corrected) holds = holds && friction[i].ok();
  }
  if (peak_gains) holds = holds && peak_gains->ok();
  return holds;
}

VerificationSetResult VerifySet(const VerificationSetOptions& o) {
  Validate(o);
  VerificationSetResult out;
  out.bounds = ConvergenceBoundsUnderTest(o.mutations);
  const size_t boxes = o.residual.size();
  out.residual.resize(out.bounds.size() * boxes);
  for (size_t c = 0; c < boxes; ++c) {
    ConvergenceVerifications v = VerifyConvergenceBounds(o.residual[c], out.bounds, o.options);
    for (size_t b = 0; b < out.bounds.size(); ++b) {
      out.residual[b * boxes + c] = std::move(v.results[b]);
    }
  }
  out.friction_bounds = FrictionBoundsUnderTest(o.mutations);
  for (const NamedFrictionBound& b : out.friction_bounds) {
    for (const FrictionCheck& c : o.friction) {
      FrictionVerifierOptions fo = c.options;
      fo.starts = o.options.starts;
      fo.seed = o.options.seed;
      out.friction.push_back(VerifyFrictionRestBound(c.box, b.bound, fo));
    }
  }
  if (o.peak_gains) {
    out.peak_gains = VerifyPeakGains(*o.peak_gains, ComputedPeakGainBound(), o.options);
  }
  if (o.simulation) out.simulation = CheckAgainstSimulation(*o.simulation);
  out.message =
      out.ok() ? "every corrected bound holds" : "a corrected bound is falsified or inconclusive";
  return out;
}

}  // namespace bumpless::optim
