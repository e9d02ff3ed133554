# bumpless_optim: the tuner (NLopt), the verifier (Ipopt) and the robustness study (issue 18).
# Depends on core.
bumpless_add_module(bumpless_optim optim
  SOURCES
    src/problem.cc
    src/solvers.cc
    src/tuner.cc
    src/ipopt_adapter.cc
    src/verifier.cc
    src/verifier_bounds.cc
    src/bounds_under_test.cc
    src/verifier_boxes.cc
    src/verifier_friction.cc
    src/verifier_peak_gains.cc
    src/verifier_residual.cc
    src/simulation_check.cc
    src/robustness.cc
  PUBLIC bumpless::core
  PRIVATE Threads::Threads NLopt::nlopt_cxx PkgConfig::IPOPT)
