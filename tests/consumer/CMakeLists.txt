# A project that uses an installed hmesh the way a user would. It sets no C++
# standard of its own: the package must carry its requirements.
cmake_minimum_required(VERSION 3.22)
project(hmesh_consumer LANGUAGES CXX)
find_package(hmesh CONFIG REQUIRED)
add_executable(app main.cpp)
target_link_libraries(app PRIVATE hmesh::hmesh)
