find_package(GTest REQUIRED)
include(GoogleTest)

add_library(tremor_kokkos_test_main OBJECT kokkos_test_main.cpp)
target_link_libraries(tremor_kokkos_test_main PUBLIC GTest::gtest Kokkos::kokkos)

# tremor_add_test(name source [KOKKOS]): a GoogleTest executable registered with ctest.
# KOKKOS tests get a main() that initialises Kokkos (threads from TREMOR_TEST_THREADS).
function(tremor_add_test name source)
  cmake_parse_arguments(ARG "KOKKOS" "" "LABELS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE tremor_core tremor_warnings GTest::gtest)
  if(ARG_KOKKOS)
    target_link_libraries(${name} PRIVATE tremor_kokkos_test_main)
  else()
    target_link_libraries(${name} PRIVATE GTest::gtest_main)
  endif()
  target_compile_definitions(${name} PRIVATE TREMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # PRE_TEST: the test binaries are listed when ctest runs, not when they are built, so a
  # CUDA build links on a machine without a GPU driver (the binaries then cannot start).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

tremor_add_test(test_contact_law test_contact_law.cpp KOKKOS)
tremor_add_test(test_run_file test_run_file.cpp)
target_link_libraries(test_run_file PRIVATE hdf5::hdf5)
tremor_add_test(test_neighbor_list test_neighbor_list.cpp KOKKOS)
tremor_add_test(test_ensemble test_ensemble.cpp KOKKOS)
# Batches of whole runs (run_batch) against lone runs, file for file.
tremor_add_test(test_batch_run test_batch_run.cpp KOKKOS)
target_link_libraries(test_batch_run PRIVATE hdf5::hdf5)
# Again with 2 threads: the host layout then steps two points at once.
add_test(NAME batch_run_2_threads COMMAND test_batch_run)
set_tests_properties(batch_run_2_threads PROPERTIES
  RUN_SERIAL TRUE ENVIRONMENT "TREMOR_TEST_THREADS=2;OMP_PROC_BIND=false")
# The host batch again with 2 threads, so that two systems step at once in one launch.
add_test(NAME simulation_batch_2_threads COMMAND test_ensemble --gtest_filter=SimulationBatch.*:InlineLaunches.*)
set_tests_properties(simulation_batch_2_threads PROPERTIES
  RUN_SERIAL TRUE ENVIRONMENT "TREMOR_TEST_THREADS=2;OMP_PROC_BIND=false")
tremor_add_test(test_pair_scatter test_pair_scatter.cpp KOKKOS)
tremor_add_test(test_near_pairs test_near_pairs.cpp KOKKOS)
# Again with 2 threads: two slabs of a phase find and walk their near pairs at once.
add_test(NAME near_pairs_2_threads COMMAND test_near_pairs)
set_tests_properties(near_pairs_2_threads PROPERTIES
  RUN_SERIAL TRUE ENVIRONMENT "TREMOR_TEST_THREADS=2;OMP_PROC_BIND=false")

# Backend agreement: the same run with every kernel on Kokkos::Serial and on the default
# space (OpenMP, 2 threads); a third test compares the two final states.
get_target_property(_core_sources tremor_core SOURCES)
list(TRANSFORM _core_sources PREPEND "${PROJECT_SOURCE_DIR}/")
add_library(tremor_core_serial STATIC ${_core_sources})
target_compile_definitions(tremor_core_serial PUBLIC TREMOR_SERIAL_ONLY ${TREMOR_CUDA_DEFINITIONS})
target_include_directories(tremor_core_serial PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(tremor_core_serial PUBLIC tremor_host Kokkos::kokkos fmt::fmt tremor_fp_model
  PRIVATE tremor_warnings tomlplusplus::tomlplusplus hdf5::hdf5 Eigen3::Eigen OpenSSL::Crypto)
foreach(_backend default serial)
  add_executable(backend_trajectory_${_backend} backend_trajectory_fixture.cpp)
  if(_backend STREQUAL "serial")
    target_link_libraries(backend_trajectory_${_backend} PRIVATE tremor_core_serial tremor_warnings)
  else()
    target_link_libraries(backend_trajectory_${_backend} PRIVATE tremor_core tremor_warnings)
  endif()
  add_test(NAME backend_trajectory_${_backend}
           COMMAND backend_trajectory_${_backend} ${CMAKE_CURRENT_BINARY_DIR}/trajectory_${_backend}.bin)
  set_tests_properties(backend_trajectory_${_backend} PROPERTIES
    FIXTURES_SETUP backend_trajectories RUN_SERIAL TRUE ENVIRONMENT "OMP_NUM_THREADS=2;OMP_PROC_BIND=false")
endforeach()
add_executable(test_backend_agreement test_backend_agreement.cpp)
target_link_libraries(test_backend_agreement PRIVATE GTest::gtest_main tremor_warnings)
target_compile_definitions(test_backend_agreement PRIVATE
  TRAJECTORY_A="${CMAKE_CURRENT_BINARY_DIR}/trajectory_default.bin"
  TRAJECTORY_B="${CMAKE_CURRENT_BINARY_DIR}/trajectory_serial.bin")
add_test(NAME test_backend_agreement COMMAND test_backend_agreement)
set_tests_properties(test_backend_agreement PROPERTIES FIXTURES_REQUIRED backend_trajectories)
tremor_add_test(test_config test_config.cpp)
tremor_add_test(test_layers test_layers.cpp KOKKOS)
tremor_add_test(test_packing_file test_packing_file.cpp KOKKOS)
target_link_libraries(test_packing_file PRIVATE hdf5::hdf5)
tremor_add_test(test_friction test_friction.cpp KOKKOS)
tremor_add_test(test_energy test_energy.cpp KOKKOS)
tremor_add_test(test_walls test_walls.cpp KOKKOS)
# Kernel variants against the forced general kernels (kernels/contact/variant.hpp).
tremor_add_test(test_variants test_variants.cpp KOKKOS)
tremor_add_test(test_shear_run test_shear_run.cpp KOKKOS)
target_link_libraries(test_shear_run PRIVATE hdf5::hdf5)
tremor_add_test(test_observables_file test_observables_file.cpp KOKKOS)
target_link_libraries(test_observables_file PRIVATE hdf5::hdf5)
tremor_add_test(test_analysis test_analysis.cpp)
target_link_libraries(test_analysis PRIVATE hdf5::hdf5 Eigen3::Eigen)
tremor_add_test(test_particle_snapshots test_particle_snapshots.cpp)
target_link_libraries(test_particle_snapshots PRIVATE hdf5::hdf5)
tremor_add_test(test_resume test_resume.cpp KOKKOS)
target_link_libraries(test_resume PRIVATE hdf5::hdf5)
# The sweep runner starts the tremor executable as child processes.
tremor_add_test(test_sweep test_sweep.cpp KOKKOS)
target_compile_definitions(test_sweep PRIVATE TREMOR_EXECUTABLE="$<TARGET_FILE:tremor>")
target_link_libraries(test_sweep PRIVATE hdf5::hdf5)
add_dependencies(test_sweep tremor)
tremor_add_test(test_model test_model.cpp)
target_link_libraries(test_model PRIVATE hdf5::hdf5)
tremor_add_test(test_collapse test_collapse.cpp)
target_link_libraries(test_collapse PRIVATE hdf5::hdf5 tomlplusplus::tomlplusplus)
tremor_add_test(test_model_validation test_model_validation.cpp)
target_link_libraries(test_model_validation PRIVATE hdf5::hdf5)
# The health check, blow-ups, --overwrite, loaded packings and SIGTERM (the last one starts
# the tremor executable).
tremor_add_test(test_robustness test_robustness.cpp KOKKOS)
target_link_libraries(test_robustness PRIVATE hdf5::hdf5)
target_compile_definitions(test_robustness PRIVATE TREMOR_EXECUTABLE="$<TARGET_FILE:tremor>")
add_dependencies(test_robustness tremor)
# Long stress tests (a dt sweep past the stability limit, extreme scenes): label `stress`;
# `ctest -LE stress` leaves them out.
tremor_add_test(test_stress test_stress.cpp KOKKOS LABELS stress)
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
