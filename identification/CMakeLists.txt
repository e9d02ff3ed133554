# bumpless_identification: parameter estimation from recorded runs (Ceres). Depends on core; its
# log files are read by bumpless_io (apps/io).
add_library(bumpless_identification
  src/solver_info.cc
  src/log.cc
  src/differentiator.cc
  src/uncertainty.cc
  src/residuals.cc
  src/equation_error.cc
  src/sampled_force.cc
  src/shooting.cc
  src/checks.cc
)
add_library(bumpless::identification ALIAS bumpless_identification)
target_include_directories(bumpless_identification PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_identification
  PUBLIC bumpless::core
  PRIVATE Ceres::ceres fmt::fmt $<BUILD_INTERFACE:Boost::headers>
          $<BUILD_INTERFACE:bumpless_warnings>)
bumpless_install_module(bumpless_identification identification)
