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
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}")
endfunction()

tremor_add_test(test_contact_law test_contact_law.cpp KOKKOS)
tremor_add_test(test_run_file test_run_file.cpp)
target_link_libraries(test_run_file PRIVATE hdf5::hdf5)
