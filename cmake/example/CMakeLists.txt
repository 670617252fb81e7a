# A C++17 host consuming an installed kps through its CMake package:
#   cmake -S cmake/example -B build/cmake-example -DCMAKE_PREFIX_PATH=/usr/local
#   cmake --build build/cmake-example && build/cmake-example/kps_cpp_deploy designs/disk-cross.json
# -DKPS_STATIC=ON links kps::kps_static (libkps.a) instead of the shared kps::kps.
cmake_minimum_required(VERSION 3.12)
project(kps_cpp_example LANGUAGES C CXX)

option(KPS_STATIC "link the static library kps::kps_static" OFF)
find_package(kps 0.1 REQUIRED)
message(STATUS "kps ${kps_VERSION} from ${kps_DIR}")

add_executable(kps_cpp_deploy deploy.cpp)
set_target_properties(kps_cpp_deploy PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON CXX_EXTENSIONS OFF)
target_compile_options(kps_cpp_deploy PRIVATE -Wall -Wextra -Werror)
if(KPS_STATIC)
  target_link_libraries(kps_cpp_deploy PRIVATE kps::kps_static)
else()
  target_link_libraries(kps_cpp_deploy PRIVATE kps::kps)
endif()
