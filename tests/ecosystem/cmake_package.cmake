# `cmake --install` of this build into a temporary prefix, then the consumer project
# (tests/ecosystem/consumer) configured with find_package(Tremor CONFIG) against it, built
# and run. Run as
#   cmake -DBUILD_DIR=... -DWORK_DIR=... -DSOURCE_DIR=... -DGENERATOR=... -DCXX_COMPILER=...
#         -DBUILD_TYPE=... -P cmake_package.cmake
foreach(_var BUILD_DIR WORK_DIR SOURCE_DIR GENERATOR CXX_COMPILER BUILD_TYPE)
  if(NOT DEFINED ${_var})
    message(FATAL_ERROR "cmake_package.cmake: -D${_var}= is required")
  endif()
endforeach()
file(REMOVE_RECURSE "${WORK_DIR}")
set(_prefix "${WORK_DIR}/prefix")

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE _status OUTPUT_VARIABLE _out ERROR_VARIABLE _err)
  if(NOT _status EQUAL 0)
    message(FATAL_ERROR "${what} failed (${_status}):\n${_out}\n${_err}")
  endif()
  message(STATUS "${what}: ok")
  set(step_output "${_out}" PARENT_SCOPE)
endfunction()

run_step("cmake --install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${_prefix}")
foreach(_file bin/tremor lib/cmake/Tremor/TremorConfig.cmake lib/cmake/Tremor/TremorConfigVersion.cmake
              lib/cmake/Tremor/TremorTargets.cmake include/tremor/src/engine/engine.hpp
              include/tremor/kernels/step.hpp include/tremor/tremor/version.hpp share/tremor/plot_profiles.py
              share/tremor/figure_style.py share/tremor/python/tremor_io/__init__.py)
  if(NOT EXISTS "${_prefix}/${_file}")
    message(FATAL_ERROR "cmake --install did not install ${_file}")
  endif()
endforeach()
file(GLOB_RECURSE _cli_headers "${_prefix}/include/*_cli.hpp")
if(_cli_headers)
  message(FATAL_ERROR "the command line's headers were installed: ${_cli_headers}")
endif()

# The consumer finds Tremor only through the prefix (no Tremor_DIR, no source tree).
run_step("configure the consumer" "${CMAKE_COMMAND}" -S "${SOURCE_DIR}/tests/ecosystem/consumer"
         -B "${WORK_DIR}/consumer" -G "${GENERATOR}" "-DCMAKE_CXX_COMPILER=${CXX_COMPILER}"
         "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}" "-DCMAKE_PREFIX_PATH=${_prefix}")
if(NOT step_output MATCHES "consumer: Tremor [0-9.]+ from ${_prefix}/lib/cmake/Tremor")
  message(FATAL_ERROR "the consumer did not find the installed Tremor:\n${step_output}")
endif()
run_step("build the consumer" "${CMAKE_COMMAND}" --build "${WORK_DIR}/consumer")
run_step("run the consumer" "${WORK_DIR}/consumer/consumer" "${SOURCE_DIR}/inputs/quick.toml" "${WORK_DIR}/run"
         grains.count=40 cell.L=5.0 time.steps=100 prepare.ke_tolerance=1e-5 prepare.wall_speed_tolerance=1e-3)
message(STATUS "${step_output}")
if(NOT step_output MATCHES "100 shear steps of 90 grains, status 0" OR NOT EXISTS "${WORK_DIR}/run/final.h5")
  message(FATAL_ERROR "the consumer's run did not finish: ${step_output}")
endif()
# The installed executable runs too, and finds its version.
run_step("installed tremor --version" "${_prefix}/bin/tremor" --version)
file(REMOVE_RECURSE "${WORK_DIR}")
