# Unit tests: one cmocka executable per tests/test_*.c, each a ctest test.
file(GLOB DT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${DT_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_include_directories(${name} PRIVATE ${CMOCKA_INCLUDE_DIRS})
  target_link_libraries(${name} PRIVATE dtsim_lib ${CMOCKA_LIBRARIES})
  target_compile_definitions(${name} PRIVATE
    DT_SOURCE_DIR="${CMAKE_SOURCE_DIR}" DT_BINARY_DIR="${CMAKE_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()

# CLI tests: shell scripts tests/cli_*.sh run against the built dtsim.
file(GLOB DT_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli_*.sh)
foreach(sh ${DT_CLI_TESTS})
  get_filename_component(name ${sh} NAME_WE)
  add_test(NAME ${name} COMMAND bash ${sh} $<TARGET_FILE:dtsim> ${CMAKE_SOURCE_DIR}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # 77: skipped (cli_msl without the reference data outside the repository)
  set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
endforeach()

# Allocation-failure injection: dtsim's own malloc/calloc/realloc/strdup
# calls go through the test's wrappers (static library, link-time --wrap).
target_link_options(test_alloc_fail PRIVATE
  "LINKER:--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=strdup")

# libFuzzer harnesses (clang only): tests/fuzz/CMakeLists.txt
option(DT_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs CC=clang)" OFF)
if(DT_FUZZ)
  add_subdirectory(fuzz)
endif()
