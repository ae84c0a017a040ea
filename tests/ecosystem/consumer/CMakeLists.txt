# A project outside Tremor that uses the installed package: find_package(Tremor CONFIG) with
# CMAKE_PREFIX_PATH at the install prefix (tests/ecosystem/cmake_package.cmake builds it).
cmake_minimum_required(VERSION 3.25)
project(tremor_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(Tremor 0.1 CONFIG REQUIRED)
message(STATUS "consumer: Tremor ${Tremor_VERSION} from ${Tremor_DIR}, Kokkos devices ${Tremor_KOKKOS_DEVICES}")
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE Tremor::core)
