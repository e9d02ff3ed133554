// A small verification box file for tests that run the verifier (few Ipopt iterations per
// start): one complex-root box for the sampled model, and the peak gains. The verify command's
// tests (tests/apps) and the set verification's (tests/optim) share it.
#pragma once

namespace bumpless::testing {

inline constexpr const char* kSmallBoxes = R"(# small
[[box]]
name = "small"
models = ["sampled"]
k = ["1 N/mm", "2 N/mm"]
y0 = ["-1 mm", "1 mm"]
v0 = ["-10 mm/s", "10 mm/s"]
eps_F = "0.01 N"

[peak_gains]
k = "1 N/mm"
y = "1 mm"
v = "10 mm/s"
e_F = "1 N"
)";

}  // namespace bumpless::testing
