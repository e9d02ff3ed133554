# bumpless_report: the report kit of the apps layer. SVG line charts written by the project, a
# self-contained HTML document builder and an atomic file writer. Knows nothing of the control
# code; depends on the standard library only (POSIX for fsync/rename).
add_library(bumpless_report STATIC
  src/escape.cc
  src/html.cc
  src/plot_scale.cc
  src/svg_plot.cc
)
add_library(bumpless::report ALIAS bumpless_report)
target_include_directories(bumpless_report PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_report PRIVATE bumpless_warnings)
target_compile_features(bumpless_report PUBLIC cxx_std_20)
