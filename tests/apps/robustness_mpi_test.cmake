# `mpirun -n 2 bumpless robustness ...` against the threaded run, byte for byte (issue 18),
# with the robust width search (--target) and the per-sample control delay (--delay-probability)
# in the JSON.
# -DBUMPLESS=<exe> -DMPIEXEC=<mpiexec> -DSCENARIO=<toml> -DDIR=<scratch directory>
file(MAKE_DIRECTORY "${DIR}")
set(study robustness "${SCENARIO}" --vary k=995:1005 --vary b=50:200 --vary M=5.88:5.92
  --samples 12 --seed 9 --target 0.4 --delay-probability 0.5 --quiet)
execute_process(COMMAND "${BUMPLESS}" ${study} --threads 2 --json "${DIR}/threaded.json"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "threaded run: exit ${rc}: ${err}")
endif()
execute_process(COMMAND "${MPIEXEC}" --allow-run-as-root --oversubscribe -n 2 "${BUMPLESS}"
  ${study} --threads 1 --json "${DIR}/mpi.json"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mpirun -n 2: exit ${rc}: ${out} ${err}")
endif()
if(NOT out MATCHES "2 rank\\(s\\)")
  message(FATAL_ERROR "mpirun -n 2 did not run 2 ranks: ${out}")
endif()
file(READ "${DIR}/threaded.json" threaded)
file(READ "${DIR}/mpi.json" mpi)
if(NOT threaded STREQUAL mpi)
  message(FATAL_ERROR "the MPI result differs from the threaded one:\n${mpi}\n---\n${threaded}")
endif()
if(NOT mpi MATCHES "\"robust_dead_zone\"")
  message(FATAL_ERROR "no robust_dead_zone in the MPI result:\n${mpi}")
endif()
message(STATUS "2 MPI ranks and 2 threads: the same JSON, robust dead zone included, byte for byte")
