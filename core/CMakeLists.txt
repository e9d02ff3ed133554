# bumpless_core: the plant, the control laws, trajectories, residual analysis, the switching
# supervisor, the simulator, the metrics and the thread pool. Depends on Eigen only (Boost.Math's
# header-only Lambert W is used privately inside residual.cc; the thread pool uses the standard
# library's threads), so the control laws can run in a real-time loop.
# Boost.Math is header-only and used inside residual.cc alone: a build dependency, not one of the
# installed package.
bumpless_add_module(bumpless_core core
  SOURCES
    src/params.cc
    src/plant_fields.cc
    src/validation.cc
    src/bounded_read.cc
    src/plant.cc
    src/controllers.cc
    src/dead_zone.cc
    src/friction.cc
    src/metrics.cc
    src/policy_comparison.cc
    src/switch_floor.cc
    src/switch_trace.cc
    src/program.cc
    src/residual.cc
    src/sampled_model.cc
    src/model_margin.cc
    src/simulator.cc
    src/supervisor.cc
    src/thread_pool.cc
    src/time_series.cc
    src/trajectory.cc
    src/units.cc
  PUBLIC Eigen3::Eigen
  PRIVATE Threads::Threads $<BUILD_INTERFACE:Boost::headers>)
# bumpless/version.h is generated into the build tree.
target_include_directories(bumpless_core PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)
target_compile_features(bumpless_core PUBLIC cxx_std_20)
