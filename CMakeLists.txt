cmake_minimum_required(VERSION 3.22)
project(hmesh VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HMESH_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HMESH_BUILD_PERF "Build the Google Benchmark suite" ON)
option(HMESH_BUILD_CLI "Build the hmesh command" ON)
option(HMESH_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(HMESH_NATIVE "Compile with -march=native" OFF)
option(HMESH_ENABLE_ASSERTS "Keep HMESH_ASSERT checks in release builds" OFF)
set(HMESH_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the shared test meshes (tests skip where it is absent)")

include(GNUInstallDirs)

# Dependencies from Debian packages. TBB first: OpenVDB's module path ships its
# own FindTBB.cmake, which must not shadow oneTBB's config.
find_package(TBB CONFIG REQUIRED)
find_package(Eigen3 3.3 CONFIG REQUIRED)
find_package(Threads REQUIRED)

# Build-only interface target that carries warnings and sanitizer flags.
add_library(hmesh_warnings INTERFACE)
target_compile_options(hmesh_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
if(HMESH_NATIVE)
  target_compile_options(hmesh_warnings INTERFACE -march=native)
endif()
if(HMESH_ENABLE_ASSERTS)
  target_compile_definitions(hmesh_warnings INTERFACE HMESH_ENABLE_ASSERTS=1)
endif()
if(HMESH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(kernel)
# The public headers need C++20 (<span>, <=>); PUBLIC so that users of the
# installed package get it too (the consumer test in tests/install.cmake checks).
target_compile_features(hmesh_kernel PUBLIC cxx_std_20)
add_subdirectory(parallel)
add_subdirectory(accel)
add_subdirectory(volume)

# hmesh::hmesh: every component that exists so far.
add_library(hmesh_all INTERFACE)
set_target_properties(hmesh_all PROPERTIES EXPORT_NAME hmesh)
target_link_libraries(hmesh_all INTERFACE hmesh_kernel hmesh_parallel hmesh_accel hmesh_volume)
add_library(hmesh::hmesh ALIAS hmesh_all)

if(HMESH_BUILD_CLI)
  add_subdirectory(cli)
endif()
if(HMESH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HMESH_BUILD_PERF)
  find_package(benchmark CONFIG)
  if(benchmark_FOUND)
    add_subdirectory(perf)
  else()
    message(STATUS "Google Benchmark not found: perf/ is skipped")
  endif()
endif()

# Installation and the CMake package.
include(CMakePackageConfigHelpers)
install(TARGETS hmesh_kernel hmesh_parallel hmesh_all EXPORT hmeshTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY kernel/include/hmesh parallel/include/hmesh DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# accel (issue 5)
install(TARGETS hmesh_accel EXPORT hmeshTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY accel/include/hmesh DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The volume component (its static library needs OpenVDB at the consumer's link).
install(TARGETS hmesh_volume EXPORT hmeshTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY volume/include/hmesh DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT hmeshTargets NAMESPACE hmesh:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hmesh)
configure_package_config_file(cmake/hmeshConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/hmeshConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hmesh)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/hmeshConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hmeshConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/hmeshConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hmesh)
