# bumpless_identification: parameter estimation from recorded runs (Ceres). Depends on core; its
# log files are read by bumpless_io (apps/io).
bumpless_add_module(bumpless_identification identification
  SOURCES
    src/solver_info.cc
    src/log.cc
    src/differentiator.cc
    src/uncertainty.cc
    src/residuals.cc
    src/equation_error.cc
    src/past_instruments.cc
    src/sampled_force.cc
    src/segment_solver.cc
    src/shooting.cc
    src/checks.cc
    src/identify.cc
  PUBLIC bumpless::core
  PRIVATE Ceres::ceres fmt::fmt $<BUILD_INTERFACE:Boost::headers>)
