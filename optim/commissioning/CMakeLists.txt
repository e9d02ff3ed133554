# bumpless_commissioning: the commissioning pipeline (identify -> tune -> verify -> simulate ->
# compare), the specification check and the verification boxes around an identified bench.
# Depends on core, optim and identification; reads no file, never prints (apps/ does both).
add_library(bumpless_commissioning
  src/commissioning.cc
  src/verification.cc
  src/boxes.cc
)
add_library(bumpless::commissioning ALIAS bumpless_commissioning)
target_include_directories(bumpless_commissioning PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_commissioning
  PUBLIC bumpless::core bumpless::optim bumpless::identification
  PRIVATE Threads::Threads fmt::fmt $<BUILD_INTERFACE:bumpless_warnings>)
bumpless_install_module(bumpless_commissioning commissioning)
