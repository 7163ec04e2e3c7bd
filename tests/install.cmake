# cmake --install into a temporary prefix, then configure, build and run the
# consumer project tests/consumer/ against it with find_package(hmesh).
# Sanitizer builds pass the same flags on, since the installed static library
# needs the sanitizer runtime at link time.
set(_hmesh_consumer_flags "")
if(HMESH_SANITIZE)
  set(_hmesh_consumer_flags "-fsanitize=address,undefined -fno-omit-frame-pointer")
endif()
add_test(NAME install_find_package
         COMMAND ${CMAKE_COMMAND}
                 -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_work
                 -DCONSUMER_SRC=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DCXX=${CMAKE_CXX_COMPILER}
                 -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                 -DGENERATOR=${CMAKE_GENERATOR}
                 "-DEXTRA_FLAGS=${_hmesh_consumer_flags}"
                 -DSAMPLE=${PROJECT_SOURCE_DIR}/data/sample/gel-torus.obj
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(install_find_package PROPERTIES LABELS install TIMEOUT 900)
