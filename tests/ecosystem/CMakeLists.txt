# Tremor in other tools' hands: `tremor export` read back by ASE and LAMMPS, the
# tremor_io Python package (pytest, pip install), the installed CMake package
# (find_package(Tremor CONFIG)) and campaigns on a real one-node Slurm cluster.
find_package(GTest REQUIRED)
include(GoogleTest)

tremor_add_test(test_export test_export.cpp)
target_link_libraries(test_export PRIVATE hdf5::hdf5)

# The Python side runs with Debian's interpreter, which has numpy, h5py, ASE and pytest.
set(TREMOR_PYTHON /usr/bin/python3)
set(_tiny ${CMAKE_CURRENT_BINARY_DIR}/tiny_campaign)
set(_env "TREMOR_EXECUTABLE=$<TARGET_FILE:tremor>;TREMOR_TINY_CAMPAIGN=${_tiny};TREMOR_VERSION=${PROJECT_VERSION}")
set(_env "${_env};OMP_PROC_BIND=false;PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHON=${TREMOR_PYTHON}")
set(_pytest ${TREMOR_PYTHON} -m pytest -q -p no:cacheprovider)
if(EXISTS ${TREMOR_PYTHON})
  # Fixture: a two-point campaign with particle snapshots (tiny_campaign.toml, about a second).
  add_test(NAME eco_tiny_campaign
           COMMAND /bin/sh -c "rm -rf '${_tiny}' && exec '$<TARGET_FILE:tremor>' sweep '${CMAKE_CURRENT_SOURCE_DIR}/tiny_campaign.toml' --out '${_tiny}' --quiet")
  set_tests_properties(eco_tiny_campaign PROPERTIES FIXTURES_SETUP eco_tiny ENVIRONMENT "OMP_PROC_BIND=false")
  # tremor export read back by ASE (extxyz) and by LAMMPS read_dump (lammps-dump); each is
  # reported as skipped where its reader is not installed.
  add_test(NAME export_ase COMMAND ${_pytest} -k "ase or final_state" ${CMAKE_CURRENT_SOURCE_DIR}/test_export_readers.py)
  add_test(NAME export_lammps COMMAND ${_pytest} -k lammps ${CMAKE_CURRENT_SOURCE_DIR}/test_export_readers.py)
  # tremor export --contacts (a LAMMPS dump local file) read back by tremor_io's reader.
  add_test(NAME export_contacts COMMAND ${_pytest} -k contacts ${CMAKE_CURRENT_SOURCE_DIR}/test_export_readers.py)
  set_tests_properties(export_ase export_lammps export_contacts PROPERTIES FIXTURES_REQUIRED eco_tiny ENVIRONMENT "${_env}"
                                                           SKIP_REGULAR_EXPRESSION "[0-9]+ skipped")
endif()

if(EXISTS ${TREMOR_PYTHON})
  # The tremor_io package from the source tree, and installed by pip into a fresh venv; the
  # plot scripts, which read through it.
  add_test(NAME tremor_io_pytest COMMAND ${_pytest} ${PROJECT_SOURCE_DIR}/python/tests)
  add_test(NAME tremor_io_pip_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/pip_install.sh ${PROJECT_SOURCE_DIR} ${_tiny})
  add_test(NAME plot_scripts COMMAND ${_pytest} ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_scripts.py)
  set_tests_properties(tremor_io_pytest tremor_io_pip_install plot_scripts PROPERTIES
                       FIXTURES_REQUIRED eco_tiny ENVIRONMENT "${_env}")
endif()

# The installed package: cmake --install into a temporary prefix, then a project outside the
# tree configured with find_package(Tremor CONFIG) against it, built and run.
add_test(NAME cmake_package
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/cmake_package
                 -DSOURCE_DIR=${PROJECT_SOURCE_DIR} "-DGENERATOR=${CMAKE_GENERATOR}"
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake_package.cmake)
set_tests_properties(cmake_package PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OMP_PROC_BIND=false")

# `tremor sweep --status`: progress files and the report, on a campaign directory made by hand.
tremor_add_test(test_sweep_status test_sweep_status.cpp)
target_link_libraries(test_sweep_status PRIVATE hdf5::hdf5)

# scripts/slurm/sweep.sbatch on a one-node Slurm cluster that the test starts and stops
# (munged, slurmctld, slurmd as root); skipped (status 77) without slurm-wlm and munge. Points
# of a few seconds each, so that the SIGTERM reaches one between its checkpoints: fewer steps
# in the sanitizer build, which runs about 25 times slower.
if(EXISTS ${TREMOR_PYTHON})
  set(_slurm_steps 400000)
  if(CMAKE_BUILD_TYPE STREQUAL "Debug")
    set(_slurm_steps 20000)
  endif()
  add_test(NAME slurm_sweep COMMAND ${TREMOR_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_slurm_sweep.py
                                    $<TARGET_FILE:tremor> ${PROJECT_SOURCE_DIR} --steps ${_slurm_steps})
  set_tests_properties(slurm_sweep PROPERTIES SKIP_RETURN_CODE 77 RUN_SERIAL TRUE TIMEOUT 900
                                              ENVIRONMENT "OMP_PROC_BIND=false")
endif()
