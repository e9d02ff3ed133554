# bumpless_commissioning: the commissioning pipeline (identify -> tune -> verify -> simulate ->
# compare), the specification check and the verification boxes around an identified bench.
# Depends on core, optim and identification; reads no file, never prints (apps/ does both).
bumpless_add_module(bumpless_commissioning commissioning
  SOURCES
    src/commissioning.cc
    src/verification.cc
    src/boxes.cc
  PUBLIC bumpless::core bumpless::optim bumpless::identification
  PRIVATE Threads::Threads fmt::fmt)
