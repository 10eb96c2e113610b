cmake_minimum_required(VERSION 3.18)
project(dtsim VERSION 0.1.0 LANGUAGES C)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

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

# ---- libdtsim ----------------------------------------------------------------
# One set of objects (position independent) makes both libraries: the static
# dtsim_lib (libdtsim.a) that dtsim, the tests and the benchmarks link (a test
# may wrap its calls, e.g. -Wl,--wrap=malloc), and the shared, installed
# libdtsim.so with its SONAME.  Before 1.0 a minor release may change the
# ABI, so the SONAME carries MAJOR.MINOR (libdtsim.so.0.1); from 1.0 MAJOR.
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(DT_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(DT_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()
# dtsim/version.h and dt_version() from project(VERSION)
configure_file(${CMAKE_SOURCE_DIR}/include/dtsim/version.h.in ${CMAKE_BINARY_DIR}/include/dtsim/version.h @ONLY)
configure_file(${CMAKE_SOURCE_DIR}/cmake/dt_version.c.in ${CMAKE_BINARY_DIR}/dt_version.c @ONLY)

file(GLOB DT_LIB_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/core/*.c ${CMAKE_SOURCE_DIR}/elements/*.c
  ${CMAKE_SOURCE_DIR}/models/*.c ${CMAKE_SOURCE_DIR}/solver/*.c
  ${CMAKE_SOURCE_DIR}/analysis/*.c)
# MPI studies (analysis/dt_study_mpi.c) go into the dtsim program only: the
# library does not depend on MPI
list(REMOVE_ITEM DT_LIB_SOURCES ${CMAKE_SOURCE_DIR}/analysis/dt_study_mpi.c)
set(DT_BUILD_INCLUDES ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/core ${CMAKE_SOURCE_DIR}/include
  ${CMAKE_BINARY_DIR}/include)

# what compiling and linking the library needs (not installed: the shared
# library links these privately, its public headers include none of them)
add_library(dtsim_deps INTERFACE)
target_include_directories(dtsim_deps INTERFACE ${KLU_INCLUDE} ${UDUNITS_INCLUDE}
  ${YAML_INCLUDE_DIRS} ${CJSON_INCLUDE_DIRS} ${PLPLOT_INCLUDE_DIRS} ${CMINPACK_INCLUDE_DIRS} ${GSL_INCLUDE_DIRS})
target_link_libraries(dtsim_deps INTERFACE
  ${SUNDIALS_CVODE} ${SUNDIALS_SUNLINSOLKLU} ${SUNDIALS_SUNMATSPARSE}
  ${SUNDIALS_SUNLINSOLDENSE} ${SUNDIALS_SUNMATDENSE} ${SUNDIALS_NVEC}
  ${KLU_LIB} ${UDUNITS_LIB} ${LAPACKE_LIB}
  ${YAML_LIBRARIES} ${CJSON_LIBRARIES} ${PLPLOT_LIBRARIES} ${CMINPACK_LIBRARIES} ${GSL_LIBRARIES} m)

add_library(dtsim_obj OBJECT ${DT_LIB_SOURCES} ${CMAKE_BINARY_DIR}/dt_version.c)
set_target_properties(dtsim_obj PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(dtsim_obj PRIVATE ${DT_BUILD_INCLUDES})
target_link_libraries(dtsim_obj PRIVATE dtsim_deps)
if(CMAKE_C_COMPILER_ID STREQUAL "GNU")
  # calls inside the shared library stay direct (no interposition through the PLT)
  target_compile_options(dtsim_obj PRIVATE -fno-semantic-interposition)
endif()

add_library(dtsim_lib STATIC $<TARGET_OBJECTS:dtsim_obj>)
set_target_properties(dtsim_lib PROPERTIES OUTPUT_NAME dtsim)
target_include_directories(dtsim_lib PUBLIC ${DT_BUILD_INCLUDES})
target_link_libraries(dtsim_lib PUBLIC dtsim_deps)

add_library(dtsim_shared SHARED $<TARGET_OBJECTS:dtsim_obj>)
add_library(dtsim::dtsim ALIAS dtsim_shared)
set_target_properties(dtsim_shared PROPERTIES OUTPUT_NAME dtsim EXPORT_NAME dtsim
  VERSION ${PROJECT_VERSION} SOVERSION ${DT_SOVERSION})
target_include_directories(dtsim_shared INTERFACE
  "$<BUILD_INTERFACE:${DT_BUILD_INCLUDES}>" $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dtsim_shared PRIVATE dtsim_deps)
target_link_options(dtsim_shared PRIVATE -Wl,--no-undefined)

file(GLOB DT_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/*.c)
add_executable(dtsim ${DT_CLI_SOURCES} ${CMAKE_SOURCE_DIR}/analysis/dt_study_mpi.c)
target_link_libraries(dtsim PRIVATE dtsim_lib)
# `mpirun -n N dtsim study ...`: on when MPI is found (Debian: libopenmpi-dev)
option(DT_MPI "Build dtsim study with MPI when MPI is found" ON)
if(DT_MPI)
  find_package(MPI COMPONENTS C QUIET)
endif()
if(DT_MPI AND MPI_C_FOUND)
  target_compile_definitions(dtsim PRIVATE DT_HAVE_MPI=1)
  target_link_libraries(dtsim PRIVATE MPI::MPI_C)
  message(STATUS "dtsim study: MPI ${MPI_C_VERSION}")
else()
  message(STATUS "dtsim study: threads only (no MPI)")
endif()

# ---- install: dtsim, libdtsim.so, the public headers, CMake package, pkg-config ----
# The public headers are the ones include/dtsim/dtsim.h includes and, in turn,
# every header they include, installed in the source layout under
# include/dtsim/ (their relative includes then work); none may be private.
set(DT_PUBLIC_HEADERS "")
set(todo ${CMAKE_SOURCE_DIR}/include/dtsim/dtsim.h)
while(todo)
  list(POP_FRONT todo f)
  get_filename_component(base ${f} DIRECTORY)
  if(f STREQUAL ${CMAKE_SOURCE_DIR}/include/dtsim/dtsim.h)
    set(base ${CMAKE_SOURCE_DIR}) # the umbrella names them from the root ("core/dt_error.h")
  endif()
  file(STRINGS ${f} incs REGEX "^[ \t]*#[ \t]*include[ \t]+\"")
  foreach(line ${incs})
    string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]+\"([^\"]+)\".*" "\\1" inc "${line}")
    get_filename_component(abs ${inc} ABSOLUTE BASE_DIR ${base})
    if(EXISTS ${abs} AND NOT abs IN_LIST DT_PUBLIC_HEADERS)
      file(STRINGS ${abs} private LIMIT_COUNT 1 REGEX "Private to")
      if(private)
        message(FATAL_ERROR "public header ${abs} is private: ${private}")
      endif()
      list(APPEND DT_PUBLIC_HEADERS ${abs})
      list(APPEND todo ${abs})
    endif()
  endforeach()
endwhile()
foreach(h ${DT_PUBLIC_HEADERS})
  file(RELATIVE_PATH rel ${CMAKE_SOURCE_DIR} ${h})
  get_filename_component(dir ${rel} DIRECTORY)
  install(FILES ${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dtsim/${dir})
endforeach()
install(FILES ${CMAKE_SOURCE_DIR}/include/dtsim/dtsim.h ${CMAKE_BINARY_DIR}/include/dtsim/version.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dtsim)
install(TARGETS dtsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS dtsim_shared EXPORT dtsimTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT dtsimTargets NAMESPACE dtsim:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dtsim)
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/dtsimConfig.cmake.in
  ${CMAKE_BINARY_DIR}/dtsimConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dtsim)
# 0.x: only the same MAJOR.MINOR is compatible (as the SONAME says)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/dtsimConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/dtsimConfig.cmake ${CMAKE_BINARY_DIR}/dtsimConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dtsim)
# pkg-config: prefix relative to the .pc file (relocatable)
file(RELATIVE_PATH DT_PC_UP /x/${CMAKE_INSTALL_LIBDIR}/pkgconfig /x)
configure_file(${CMAKE_SOURCE_DIR}/cmake/dtsim.pc.in ${CMAKE_BINARY_DIR}/dtsim.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/dtsim.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

# Benchmarks (built, not run by the tests)
file(GLOB DT_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.c)
foreach(src ${DT_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE dtsim_lib)
endforeach()

enable_testing()
add_subdirectory(tests)
