cmake_minimum_required(VERSION 3.18)
project(dtsim VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(DT_WERROR "Treat warnings as errors" ON)
option(DT_SANITIZE "Build with -fsanitize=address,undefined" OFF)
add_compile_options(-Wall -Wextra)
if(DT_WERROR)
  add_compile_options(-Werror)
endif()
if(DT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_definitions(_POSIX_C_SOURCE=200809L _DEFAULT_SOURCE)

find_package(PkgConfig REQUIRED)
pkg_check_modules(YAML REQUIRED yaml-0.1)
pkg_check_modules(CJSON REQUIRED libcjson)
pkg_check_modules(CMOCKA REQUIRED cmocka)
pkg_check_modules(PLPLOT REQUIRED plplot)
pkg_check_modules(CMINPACK REQUIRED cminpack)
pkg_check_modules(GSL REQUIRED gsl)

find_library(SUNDIALS_CVODE sundials_cvode REQUIRED)
find_library(SUNDIALS_NVEC sundials_nvecserial REQUIRED)
find_library(SUNDIALS_SUNMATSPARSE sundials_sunmatrixsparse REQUIRED)
find_library(SUNDIALS_SUNLINSOLKLU sundials_sunlinsolklu REQUIRED)
find_library(SUNDIALS_SUNMATDENSE sundials_sunmatrixdense REQUIRED)
find_library(SUNDIALS_SUNLINSOLDENSE sundials_sunlinsoldense REQUIRED)
find_library(KLU_LIB klu REQUIRED)
find_library(UDUNITS_LIB udunits2 REQUIRED)
find_library(LAPACKE_LIB lapacke REQUIRED)
find_path(KLU_INCLUDE klu.h PATH_SUFFIXES suitesparse REQUIRED)
find_path(UDUNITS_INCLUDE udunits2.h PATH_SUFFIXES udunits2 REQUIRED)

file(GLOB DT_LIB_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/core/*.c ${CMAKE_SOURCE_DIR}/elements/*.c
  ${CMAKE_SOURCE_DIR}/models/*.c ${CMAKE_SOURCE_DIR}/solver/*.c
  ${CMAKE_SOURCE_DIR}/analysis/*.c)
add_library(dtsim_lib STATIC ${DT_LIB_SOURCES})
set_target_properties(dtsim_lib PROPERTIES OUTPUT_NAME dtsim)
target_include_directories(dtsim_lib PUBLIC
  ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/core ${KLU_INCLUDE} ${UDUNITS_INCLUDE}
  ${YAML_INCLUDE_DIRS} ${CJSON_INCLUDE_DIRS} ${PLPLOT_INCLUDE_DIRS} ${CMINPACK_INCLUDE_DIRS} ${GSL_INCLUDE_DIRS})
target_link_libraries(dtsim_lib PUBLIC
  ${SUNDIALS_CVODE} ${SUNDIALS_SUNLINSOLKLU} ${SUNDIALS_SUNMATSPARSE}
  ${SUNDIALS_SUNLINSOLDENSE} ${SUNDIALS_SUNMATDENSE} ${SUNDIALS_NVEC}
  ${KLU_LIB} ${UDUNITS_LIB} ${LAPACKE_LIB}
  ${YAML_LIBRARIES} ${CJSON_LIBRARIES} ${PLPLOT_LIBRARIES} ${CMINPACK_LIBRARIES} ${GSL_LIBRARIES} m)

file(GLOB DT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/*.c)
add_executable(dtsim ${DT_CLI_SOURCES})
target_link_libraries(dtsim PRIVATE dtsim_lib)

# Benchmarks (built, not run by the tests)
file(GLOB DT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.c)
foreach(src ${DT_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dtsim_lib)
endforeach()

enable_testing()
add_subdirectory(tests)
