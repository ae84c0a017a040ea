find_package(GTest REQUIRED)
include(GoogleTest)
# A device backend (CUDA): the state lives in device memory and only the portable kernels run.
if("CUDA" IN_LIST Kokkos_DEVICES)
  set(TREMOR_DEVICE_BUILD ON)
endif()

add_library(tremor_kokkos_test_main OBJECT kokkos_test_main.cpp)
target_link_libraries(tremor_kokkos_test_main PUBLIC GTest::gtest Kokkos::kokkos)

# tremor_add_test(name source [KOKKOS] [PORTABLE] [PORTABLE_FILTER pattern] [HOST_COMPILER] [LABELS ...]): a
# GoogleTest executable registered with ctest. KOKKOS tests get a main() that initialises
# Kokkos (threads from TREMOR_TEST_THREADS). PORTABLE: the physics and engine tests, written
# once (tests/support/kernel_sets.hpp), are registered once more per backend for the
# portable kernels (TREMOR_TEST_KERNELS=portable): on one thread (Kokkos::Serial), as
# NAME.portable, and on two (Kokkos::OpenMP, atomic scatter), as NAME.portable_2_threads;
# both carry the label `portable`. PORTABLE_FILTER: a gtest
# filter of the tests that are registered so (default: all; the host-tuned kernels' own
# tests are left out).
function(tremor_add_test name source)
  cmake_parse_arguments(ARG "KOKKOS;PORTABLE;HOST_COMPILER" "PORTABLE_FILTER" "LABELS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE tremor_warnings GTest::gtest)
  if(ARG_HOST_COMPILER)
    # Linked with the engine but compiled without its Kokkos usage requirements, so that in a
    # CUDA build the source stays with the host compiler (e.g. toml++, which nvcc rejects); it
    # includes no Kokkos header.
    target_link_libraries(${name} PRIVATE tremor_host $<LINK_ONLY:tremor_core>)
  else()
    target_link_libraries(${name} PRIVATE tremor_core)
  endif()
  if(ARG_KOKKOS)
    target_link_libraries(${name} PRIVATE tremor_kokkos_test_main)
  else()
    target_link_libraries(${name} PRIVATE GTest::gtest_main)
  endif()
  target_compile_definitions(${name} PRIVATE TREMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # PRE_TEST: the test binaries are listed when ctest runs, not when they are built, so a
  # CUDA build links on a machine without a GPU driver (the binaries then cannot start).
  # A device build has the portable kernels only: its tests are theirs, registered once.
  if(TREMOR_DEVICE_BUILD AND ARG_PORTABLE AND NOT ARG_LABELS)
    set(ARG_LABELS portable)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "${ARG_LABELS}")
  if(ARG_PORTABLE AND NOT TREMOR_DEVICE_BUILD)
    if(NOT ARG_PORTABLE_FILTER)
      set(ARG_PORTABLE_FILTER "*")
    endif()
    # One value per property: gtest_discover_tests splits a list value into separate
    # arguments of set_tests_properties. So the label is `portable` alone (a LABELS test
    # keeps its label on the default registration only), the thread count goes on the
    # command line and OMP_WAIT_POLICY through ENVIRONMENT_MODIFICATION.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST TEST_SUFFIX ".portable"
      TEST_FILTER "${ARG_PORTABLE_FILTER}" PROPERTIES LABELS portable ENVIRONMENT "TREMOR_TEST_KERNELS=portable")
    # Two threads: passive waits, so that a barrier does not spin while another test holds
    # the other core.
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST TEST_SUFFIX ".portable_2_threads"
      TEST_FILTER "${ARG_PORTABLE_FILTER}" EXTRA_ARGS "--tremor-test-threads=2"
      PROPERTIES LABELS portable RUN_SERIAL TRUE ENVIRONMENT "TREMOR_TEST_KERNELS=portable"
      ENVIRONMENT_MODIFICATION "OMP_WAIT_POLICY=set:passive")
  endif()
endfunction()

tremor_add_test(test_contact_law test_contact_law.cpp KOKKOS PORTABLE)
tremor_add_test(test_run_file test_run_file.cpp HOST_COMPILER)
target_link_libraries(test_run_file PRIVATE hdf5::hdf5)
tremor_add_test(test_neighbor_list test_neighbor_list.cpp KOKKOS PORTABLE)
# SimulationBatch, InlineLaunches and the row schedule are the host-tuned kernels' own.
tremor_add_test(test_ensemble test_ensemble.cpp KOKKOS PORTABLE
  PORTABLE_FILTER "-SimulationBatch.*:InlineLaunches.*:Ensemble.TallSystemKeepsItsLoneRowSchedule*")
# Batches of whole runs (run_batch) against lone runs, file for file.
tremor_add_test(test_batch_run test_batch_run.cpp KOKKOS PORTABLE)
target_link_libraries(test_batch_run PRIVATE hdf5::hdf5)
# Again with 2 threads: the host layout then steps two points at once.
add_test(NAME batch_run_2_threads COMMAND test_batch_run)
set_tests_properties(batch_run_2_threads PROPERTIES
  RUN_SERIAL TRUE ENVIRONMENT "TREMOR_TEST_THREADS=2;OMP_PROC_BIND=false;OMP_WAIT_POLICY=passive")
# The host batch again with 2 threads, so that two systems step at once in one launch.
add_test(NAME simulation_batch_2_threads COMMAND test_ensemble --gtest_filter=SimulationBatch.*:InlineLaunches.*)
set_tests_properties(simulation_batch_2_threads PROPERTIES
  RUN_SERIAL TRUE ENVIRONMENT "TREMOR_TEST_THREADS=2;OMP_PROC_BIND=false;OMP_WAIT_POLICY=passive")
# The host-tuned kernels' own parts (row schedule, SIMD batches, near pairs): host builds only.
if(NOT TREMOR_DEVICE_BUILD)
tremor_add_test(test_pair_scatter test_pair_scatter.cpp KOKKOS)
tremor_add_test(test_near_pairs test_near_pairs.cpp KOKKOS)
# Again with 2 threads: two slabs of a phase find and walk their near pairs at once.
add_test(NAME near_pairs_2_threads COMMAND test_near_pairs)
set_tests_properties(near_pairs_2_threads PROPERTIES
  RUN_SERIAL TRUE ENVIRONMENT "TREMOR_TEST_THREADS=2;OMP_PROC_BIND=false;OMP_WAIT_POLICY=passive")
endif()

# Host builds only: these compare the kernel sets and the host thread counts.
if(NOT TREMOR_DEVICE_BUILD)
# Backend agreement: the same run on one thread (Kokkos::Serial launches) and on two
# (Kokkos::OpenMP), for each kernel set, in separate processes (a process has one thread
# pool); test_backend_agreement compares the final states.
add_executable(backend_trajectory backend_trajectory_fixture.cpp)
target_link_libraries(backend_trajectory PRIVATE tremor_core tremor_warnings)
foreach(_kernels host portable)
  foreach(_threads 1 2)
    set(_run ${_kernels}_${_threads})
    add_test(NAME backend_trajectory_${_run}
             COMMAND backend_trajectory ${CMAKE_CURRENT_BINARY_DIR}/trajectory_${_run}.bin ${_kernels})
    set_tests_properties(backend_trajectory_${_run} PROPERTIES
      FIXTURES_SETUP backend_trajectories RUN_SERIAL TRUE
      ENVIRONMENT "OMP_NUM_THREADS=${_threads};OMP_PROC_BIND=false;OMP_WAIT_POLICY=passive")
  endforeach()
endforeach()
add_executable(test_backend_agreement test_backend_agreement.cpp)
target_link_libraries(test_backend_agreement PRIVATE GTest::gtest_main tremor_warnings)
target_compile_definitions(test_backend_agreement PRIVATE TRAJECTORY_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_test(NAME test_backend_agreement COMMAND test_backend_agreement)
set_tests_properties(test_backend_agreement PROPERTIES FIXTURES_REQUIRED backend_trajectories)
# The portable kernels against the host-tuned ones from the same states, in one process;
# again with two threads (the portable kernels then run on OpenMP with atomics). The 1e6-step
# comparison of the vibrated paper scene has the label `long` (minutes: not in the
# sanitizer run).
add_executable(test_kernel_agreement test_kernel_agreement.cpp)
target_link_libraries(test_kernel_agreement PRIVATE tremor_core tremor_warnings GTest::gtest tremor_kokkos_test_main
                                                    hdf5::hdf5)
target_compile_definitions(test_kernel_agreement PRIVATE TREMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_kernel_agreement DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST TEST_FILTER "KernelAgreement.*"
  PROPERTIES LABELS "portable")
gtest_discover_tests(test_kernel_agreement DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST TEST_FILTER "KernelAgreement.*"
  TEST_SUFFIX ".2_threads" EXTRA_ARGS "--tremor-test-threads=2" PROPERTIES LABELS portable RUN_SERIAL TRUE
  ENVIRONMENT_MODIFICATION "OMP_WAIT_POLICY=set:passive")
gtest_discover_tests(test_kernel_agreement DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST
  TEST_FILTER "KernelAgreementLong.*" PROPERTIES LABELS long)
endif()
tremor_add_test(test_config test_config.cpp HOST_COMPILER)
tremor_add_test(test_layers test_layers.cpp KOKKOS PORTABLE)
tremor_add_test(test_packing_file test_packing_file.cpp KOKKOS PORTABLE)
target_link_libraries(test_packing_file PRIVATE hdf5::hdf5)
tremor_add_test(test_friction test_friction.cpp KOKKOS PORTABLE)
tremor_add_test(test_energy test_energy.cpp KOKKOS PORTABLE)
tremor_add_test(test_walls test_walls.cpp KOKKOS PORTABLE)
# Kernel variants against the forced general kernels (kernels/contact/variant.hpp).
tremor_add_test(test_variants test_variants.cpp KOKKOS PORTABLE)
tremor_add_test(test_shear_run test_shear_run.cpp KOKKOS PORTABLE)
target_link_libraries(test_shear_run PRIVATE hdf5::hdf5)
tremor_add_test(test_observables_file test_observables_file.cpp KOKKOS PORTABLE)
target_link_libraries(test_observables_file PRIVATE hdf5::hdf5)
tremor_add_test(test_analysis test_analysis.cpp HOST_COMPILER)
target_link_libraries(test_analysis PRIVATE hdf5::hdf5 Eigen3::Eigen)
tremor_add_test(test_particle_snapshots test_particle_snapshots.cpp)
target_link_libraries(test_particle_snapshots PRIVATE hdf5::hdf5)
tremor_add_test(test_resume test_resume.cpp KOKKOS PORTABLE)
target_link_libraries(test_resume PRIVATE hdf5::hdf5)
# One step and one clock in run.h5; a format-1 file (tests/fixtures/run_format1) still read.
tremor_add_test(test_run_clock test_run_clock.cpp KOKKOS)
target_link_libraries(test_run_clock PRIVATE hdf5::hdf5)
# run.h5 as H5MD 1.1 with the units module; units and components on every file's datasets.
tremor_add_test(test_h5md_units test_h5md_units.cpp KOKKOS)
target_link_libraries(test_h5md_units PRIVATE hdf5::hdf5)
# Per-contact frames: branch x force over the contacts is the sampled contact stress; export
# --contacts (dump local); both kernel sets.
tremor_add_test(test_contacts test_contacts.cpp KOKKOS PORTABLE)
target_link_libraries(test_contacts PRIVATE hdf5::hdf5)
# DIR/run.log and /warnings: header, warnings, progress, the end; a resume appends; a log on a
# full disk loses nothing of the run (one test runs the executable).
tremor_add_test(test_run_log test_run_log.cpp KOKKOS)
target_link_libraries(test_run_log PRIVATE hdf5::hdf5)
target_compile_definitions(test_run_log PRIVATE TREMOR_EXECUTABLE="$<TARGET_FILE:tremor>")
add_dependencies(test_run_log tremor)
# The sweep runner starts the tremor executable as child processes.
tremor_add_test(test_sweep test_sweep.cpp KOKKOS)
target_compile_definitions(test_sweep PRIVATE TREMOR_EXECUTABLE="$<TARGET_FILE:tremor>")
target_link_libraries(test_sweep PRIVATE hdf5::hdf5)
add_dependencies(test_sweep tremor)
tremor_add_test(test_model test_model.cpp HOST_COMPILER)
target_link_libraries(test_model PRIVATE hdf5::hdf5)
tremor_add_test(test_collapse test_collapse.cpp HOST_COMPILER)
target_link_libraries(test_collapse PRIVATE hdf5::hdf5 tomlplusplus::tomlplusplus)
tremor_add_test(test_model_validation test_model_validation.cpp HOST_COMPILER)
target_link_libraries(test_model_validation PRIVATE hdf5::hdf5)
# The health check, blow-ups, --overwrite, loaded packings and SIGTERM (the last one starts
# the tremor executable).
tremor_add_test(test_robustness test_robustness.cpp KOKKOS PORTABLE)
target_link_libraries(test_robustness PRIVATE hdf5::hdf5)
target_compile_definitions(test_robustness PRIVATE TREMOR_EXECUTABLE="$<TARGET_FILE:tremor>")
add_dependencies(test_robustness tremor)
# Long stress tests (a dt sweep past the stability limit, extreme scenes): label `stress`;
# `ctest -LE stress` leaves them out.
tremor_add_test(test_stress test_stress.cpp KOKKOS PORTABLE LABELS stress)
target_link_libraries(test_stress PRIVATE hdf5::hdf5)
# The LAMMPS input writer of bench/vs_lammps (Python, Debian's numpy/h5py); its LAMMPS runs are
# skipped where LAMMPS is not installed (scripts/setup_lammps.sh).
if(EXISTS /usr/bin/python3)
  add_test(NAME lammps_input_writer
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/vs_lammps/test_tremor_to_lammps.py)
  # Layer binning and batch-mean errors of bench/vs_lammps/profiles.py on synthetic data.
  add_test(NAME lammps_profiles
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/vs_lammps/test_profiles.py)
endif()
# Hostile input (issue 4): damaged, huge, nested, mistyped scene files and HDF5 inputs.
tremor_add_test(test_hostile_input test_hostile_input.cpp)
target_link_libraries(test_hostile_input PRIVATE hdf5::hdf5)
# Faults of accepted input that used to crash or hang `tremor run` (thread counts, huge drive
# values, signals and limits tied to output events, argument checks); runs the executable.
tremor_add_test(test_run_faults test_run_faults.cpp)
target_compile_definitions(test_run_faults PRIVATE TREMOR_EXECUTABLE="$<TARGET_FILE:tremor>")
target_link_libraries(test_run_faults PRIVATE hdf5::hdf5)
add_dependencies(test_run_faults tremor)
# The module graph from the includes (scripts/module_graph.py): no include cycle between
# modules, no file of the host library's modules reaching a Kokkos header, kernels/ including
# nothing of src/, nothing including src/cli, and docs/architecture.md showing this graph; and
# the script's own rules on made-up trees.
if(EXISTS /usr/bin/python3)
  add_test(NAME module_graph COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/module_graph.py --check
           --doc ${PROJECT_SOURCE_DIR}/docs/architecture.md)
  add_test(NAME module_graph_rules COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_module_graph.py)
  # docs/scene.md's key tables are the declared keys' (`tremor check --keys`, scripts/scene_doc.py).
  add_test(NAME scene_doc COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/scene_doc.py --check
           --tremor $<TARGET_FILE:tremor> ${PROJECT_SOURCE_DIR}/docs/scene.md)
  add_test(NAME scene_doc_rules COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_scene_doc.py)
endif()
# scripts/check_format.sh on made-up files (skipped without clang-format 14).
add_test(NAME check_format_rules COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_check_format.sh)
set_tests_properties(check_format_rules PROPERTIES SKIP_RETURN_CODE 77)
