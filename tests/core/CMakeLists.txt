bumpless_add_test(core_test
  SOURCES plant_test.cc controllers_test.cc simulator_test.cc trajectory_test.cc units_test.cc
          metrics_test.cc
  LIBRARIES bumpless::core)

# The one thread pool (tune, compare, commission) and the time series.
bumpless_add_test(core_support_test
  SOURCES thread_pool_test.cc time_series_test.cc
  LIBRARIES bumpless::core)

# Issue 18: the optional one-sample control delay.
bumpless_add_test(control_delay_test
  SOURCES control_delay_test.cc
  LIBRARIES bumpless::core)

bumpless_add_test(valve_test
  SOURCES valve_test.cc
  LIBRARIES bumpless::core)

bumpless_add_test(sampled_loop_test
  SOURCES sampled_loop_test.cc
  LIBRARIES bumpless::core
  STACK_USE_AFTER_RETURN)

bumpless_add_test(residual_test
  SOURCES residual_test.cc
  LIBRARIES bumpless::core)

# Boost.Multiprecision (header-only): the 100-digit reference of the conditioning sweep.
bumpless_add_test(sampled_model_test
  SOURCES sampled_model_test.cc
  LIBRARIES bumpless::core Boost::headers
  STACK_USE_AFTER_RETURN)

bumpless_add_test(switching_test
  SOURCES switching_test.cc
  LIBRARIES bumpless::core)

bumpless_add_test(switching_sweep_test
  SOURCES switching_sweep_test.cc
  LIBRARIES bumpless::core
  LABELS slow)

# The residual analysis' position error system against the law and the plant it describes.
bumpless_add_test(position_error_test
  SOURCES position_error_test.cc
  LIBRARIES bumpless::core
  STACK_USE_AFTER_RETURN)

bumpless_add_test(friction_test
  SOURCES friction_test.cc
  LIBRARIES bumpless::core)

bumpless_add_test(friction_bound_test
  SOURCES friction_bound_test.cc
  LIBRARIES bumpless::core
  LABELS slow)

bumpless_add_test(reinit_test
  SOURCES reinit_test.cc
  LIBRARIES bumpless::core
  LABELS slow)

bumpless_add_test(friction_sweep_test
  SOURCES friction_sweep_test.cc
  LIBRARIES bumpless::core
  LABELS slow)

# The one exact step of the residual model (residual analysis and verifier).
bumpless_add_test(residual_step_test
  SOURCES residual_step_test.cc
  LIBRARIES bumpless::core
  STACK_USE_AFTER_RETURN)

# No chattering at rest (issue 14, point 5): the laws' friction terms with a noisy velocity.
bumpless_add_test(friction_rest_test
  SOURCES friction_rest_test.cc
  LIBRARIES bumpless::core)

# Issue 14, deliver 6: the control-sample traces around the switches (the report's zooms).
bumpless_add_test(switch_trace_test
  SOURCES switch_trace_test.cc
  LIBRARIES bumpless::core)

# The friction analyses under the sampled-data force law (issue 14; friction.h point 5).
bumpless_add_test(sampled_law_friction_test
  SOURCES sampled_law_friction_test.cc
  LIBRARIES bumpless::core
  STACK_USE_AFTER_RETURN)

# Issue 14: the force loop's margin against model error, against the simulated repro.
bumpless_add_test(model_margin_test
  SOURCES model_margin_test.cc
  LIBRARIES bumpless::core
  STACK_USE_AFTER_RETURN)
