# examples/embed against an installed libdtsim through its CMake package:
#   cmake -S examples/embed -B build-embed -DCMAKE_PREFIX_PATH=PREFIX
#   cmake --build build-embed && (cd examples/embed && ../../build-embed/embed)
cmake_minimum_required(VERSION 3.18)
project(dtsim_embed LANGUAGES C)

find_package(dtsim 0.1 REQUIRED)

add_executable(embed embed.c)
set_target_properties(embed PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(embed PRIVATE -Wall -Wextra)
target_link_libraries(embed PRIVATE dtsim::dtsim m)
