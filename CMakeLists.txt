cmake_minimum_required(VERSION 3.25)
project(Tremor VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "GPU-portable DEM for sheared, vibrated dense granular flows")

set(CMAKE_CXX_STANDARD 17 CACHE STRING "C++ standard (17 or 20)")
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TREMOR_ENABLE_TESTS "Build the GoogleTest suite" ON)
option(TREMOR_ENABLE_BENCH "Build the Google Benchmark programs" ON)
option(TREMOR_ENABLE_SANITIZERS "Build with AddressSanitizer and UBSan" OFF)

# Kokkos: a user's own via Kokkos_ROOT, else the one scripts/setup.sh caches.
if(NOT Kokkos_ROOT AND NOT DEFINED ENV{Kokkos_ROOT})
  if(DEFINED ENV{TREMOR_DEPS})
    set(_deps "$ENV{TREMOR_DEPS}")
  else()
    set(_deps "$ENV{HOME}/.cache/tremor")
  endif()
  list(APPEND CMAKE_PREFIX_PATH "${_deps}/kokkos-3.4.1-openmp")
endif()
find_package(Kokkos CONFIG REQUIRED)
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(fmt CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(tomlplusplus CONFIG REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of a run's scene (src/io/checkpoint.cpp)
message(STATUS "Tremor: Kokkos ${Kokkos_VERSION} devices: ${Kokkos_DEVICES}")
# fmt 9 turns its constexpr off under nvcc (every source goes through Kokkos' nvcc_wrapper
# in a CUDA build) but keeps its C++20 consteval format-string check, which then cannot be
# evaluated; nvcc 12+ handles fmt's constexpr code, so turn it back on.
if("CUDA" IN_LIST Kokkos_DEVICES)
  set(TREMOR_CUDA_DEFINITIONS FMT_USE_CONSTEXPR=1)
endif()

add_library(tremor_warnings INTERFACE)
target_compile_options(tremor_warnings INTERFACE
  $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion>)
if(TREMOR_ENABLE_SANITIZERS)
  target_compile_options(tremor_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(tremor_warnings INTERFACE -fsanitize=address,undefined)
endif()

# The kernels' floating-point rules, for every target that compiles them: no contraction
# into FMA, so that the host pair kernel's AVX-512, AVX2 and baseline clones give the same
# bits (kernels/contact/detail/pair_batch.hpp); and sqrt and division without errno or trap
# semantics, which lets GCC vectorise the contact law's selects. Neither changes a value.
# (A CUDA build leaves nvcc's defaults: the device does not run the host batches.)
add_library(tremor_fp_model INTERFACE)
if(NOT "CUDA" IN_LIST Kokkos_DEVICES)
  target_compile_options(tremor_fp_model INTERFACE
    $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:-ffp-contract=off -fno-math-errno -fno-trapping-math>)
endif()

configure_file(src/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/tremor/version.hpp @ONLY)

# Host code that includes no Kokkos header (configuration, scenes, observables, the run files,
# analysis, campaigns, the closure model and the collapse): a library of its own that does not
# link Kokkos, so that in a CUDA build only tremor_core's sources go through nvcc (Kokkos'
# launch compiler redirects the targets that link Kokkos) and the rest, e.g. toml++'s
# templates, stay with the host compiler. It gets no Kokkos include directory, and
# scripts/module_graph.py checks that none of its files reaches a Kokkos header. The
# kernels' floating-point rules apply here too: the scene builder and the observables
# compute with the same rules as the code they feed.
set(TREMOR_HOST_SOURCES
  src/config/config.cpp
  src/config/scene_keys.cpp
  src/scene/scene.cpp
  src/observables/layer_profile.cpp
  src/io/run_file.cpp
  src/io/packing_file.cpp
  src/io/checkpoint.cpp
  src/io/particle_snapshots.cpp
  src/io/observables_file.cpp
  src/analysis/run_data.cpp
  src/analysis/statistics.cpp
  src/analysis/profiles.cpp
  src/analysis/report.cpp
  src/files/csv.cpp
  src/sweep/campaign.cpp
  src/sweep/index.cpp
  src/sweep/sweep.cpp
  src/model/calibration.cpp
  src/model/friction_law.cpp
  src/model/closure_solver.cpp
  src/model/model_command.cpp
  src/model_validation/validation.cpp
  src/collapse/campaign.cpp
  src/collapse/fits.cpp
  src/collapse/collapse.cpp
  src/collapse/collapse_report.cpp
  src/io/h5md.cpp
  src/io/run_warnings.cpp
  src/io/run_log.cpp
  src/io/contact_snapshots.cpp
)
add_library(tremor_host ${TREMOR_HOST_SOURCES})
target_include_directories(tremor_host PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_link_libraries(tremor_host
  PUBLIC fmt::fmt
  PRIVATE tremor_warnings tremor_fp_model tomlplusplus::tomlplusplus hdf5::hdf5 Eigen3::Eigen OpenSSL::Crypto)
# Where the plot scripts are found first (src/analysis/report.cpp, find_script): __FILE__ is
# relative under a compiler launcher that rewrites paths (ccache's base_dir).
target_compile_definitions(tremor_host PRIVATE TREMOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(tremor_host SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})

# The engine: kernels, the step, the runs and batches (Kokkos).
add_library(tremor_core
  src/engine/batch_run.cpp
  src/engine/ensemble.cpp
  src/engine/health.cpp
  src/engine/loaded_packing.cpp
  src/engine/point_run.cpp
  src/engine/preparation.cpp
  src/engine/run_directory.cpp
  src/engine/run_messages.cpp
  src/engine/run_progress.cpp
  src/engine/run_scene.cpp
  src/engine/run_signals.cpp
  src/engine/run_system.cpp
  src/engine/run_threads.cpp
  src/engine/shear_loop.cpp
  src/engine/simulation.cpp
  src/engine/simulation_batch.cpp
  src/engine/state_transfer.cpp
)
add_library(Tremor::core ALIAS tremor_core)
target_include_directories(tremor_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_compile_definitions(tremor_core PUBLIC ${TREMOR_CUDA_DEFINITIONS})
target_link_libraries(tremor_core
  PUBLIC tremor_host Kokkos::kokkos fmt::fmt tremor_fp_model
  PRIVATE tremor_warnings tomlplusplus::tomlplusplus hdf5::hdf5 Eigen3::Eigen)
target_include_directories(tremor_core SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})

add_executable(tremor src/cli/main.cpp)
target_link_libraries(tremor PRIVATE tremor_core tremor_warnings CLI11::CLI11)

if(TREMOR_ENABLE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TREMOR_ENABLE_BENCH)
  add_subdirectory(bench)
endif()

# ---- For other tools: export (docs/export.md), install and the CMake package (docs/install.md)
# `tremor export` and the shards' progress files of `tremor sweep --status` are host code.
target_sources(tremor_host PRIVATE src/io/export.cpp src/sweep/progress.cpp)

# `cmake --install` puts the executable in bin/, the libraries in lib/, the headers under
# include/tremor/ (keeping the src/ and kernels/ paths they include each other by), the plot
# scripts and the tremor_io package they use in share/tremor/ (where `tremor analyze --plot`
# looks next to the executable), and TremorConfig.cmake with the targets Tremor::core,
# Tremor::host and Tremor::tremor.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(TREMOR_INSTALL_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}/tremor")
set(TREMOR_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/Tremor")
foreach(_target tremor_host tremor_core)
  target_include_directories(${_target} PUBLIC $<INSTALL_INTERFACE:${TREMOR_INSTALL_INCLUDEDIR}>)
endforeach()
set_target_properties(tremor_host PROPERTIES EXPORT_NAME host)
set_target_properties(tremor_core PROPERTIES EXPORT_NAME core)
set_target_properties(tremor_warnings PROPERTIES EXPORT_NAME warnings)
set_target_properties(tremor_fp_model PROPERTIES EXPORT_NAME fp_model)
add_library(Tremor::host ALIAS tremor_host)
install(TARGETS tremor tremor_host tremor_core tremor_warnings tremor_fp_model
        EXPORT TremorTargets
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The *_cli.hpp headers are the command line's (CLI11) and stay out.
foreach(_dir src kernels)
  install(DIRECTORY ${_dir}/ DESTINATION ${TREMOR_INSTALL_INCLUDEDIR}/${_dir}
          FILES_MATCHING PATTERN "*.hpp" PATTERN "*_cli.hpp" EXCLUDE)
endforeach()
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/tremor/version.hpp DESTINATION ${TREMOR_INSTALL_INCLUDEDIR}/tremor)
install(PROGRAMS scripts/plot_profiles.py scripts/plot_collapse.py scripts/plot_validation.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/tremor)
# Their shared look (mathtext symbols, log ticks) and their way to tremor_io, imported from their own directory.
install(FILES scripts/figure_style.py scripts/tremor_io_path.py DESTINATION ${CMAKE_INSTALL_DATADIR}/tremor)
# The plot scripts read through tremor_io, which they look for next to themselves.
install(DIRECTORY python/tremor_io DESTINATION ${CMAKE_INSTALL_DATADIR}/tremor/python FILES_MATCHING PATTERN "*.py")
install(EXPORT TremorTargets NAMESPACE Tremor:: DESTINATION ${TREMOR_INSTALL_CMAKEDIR})
set(TREMOR_HDF5_LINK_LIBRARIES ${HDF5_C_LIBRARIES})
set(TREMOR_HDF5_INCLUDE_DIRS ${HDF5_C_INCLUDE_DIRS})
configure_package_config_file(cmake/TremorConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/TremorConfig.cmake
                              INSTALL_DESTINATION ${TREMOR_INSTALL_CMAKEDIR})
# 0.x: a new minor version may change the API, so only the same minor version is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/TremorConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/TremorConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/TremorConfigVersion.cmake
        DESTINATION ${TREMOR_INSTALL_CMAKEDIR})
if(TREMOR_ENABLE_TESTS)
  add_subdirectory(tests/ecosystem)
endif()
