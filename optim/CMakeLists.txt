# bumpless_optim: the tuner (NLopt) and the verifier (Ipopt). Depends on core.
add_library(bumpless_optim
  src/problem.cc
  src/solvers.cc
  src/tuner.cc
  src/ipopt_adapter.cc
  src/verifier.cc
  src/verifier_bounds.cc
  src/verifier_boxes.cc
  src/verifier_peak_gains.cc
  src/verifier_residual.cc
  src/simulation_check.cc
)
add_library(bumpless::optim ALIAS bumpless_optim)
target_include_directories(bumpless_optim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_optim
  PUBLIC bumpless::core
  PRIVATE Threads::Threads NLopt::nlopt_cxx PkgConfig::IPOPT $<BUILD_INTERFACE:bumpless_warnings>)
bumpless_install_module(bumpless_optim optim)
