# libFuzzer harnesses (issue 14 "Keep it found"), built when DT_FUZZ is ON
# with clang:  CC=clang cmake -S . -B build-fuzz -DDT_FUZZ=ON -DDT_SANITIZE=ON -DDT_WERROR=OFF
# The library gets coverage instrumentation (-fsanitize=fuzzer-no-link); each
# harness links libFuzzer's main.  .ci/test runs each for a bounded time
# (tests/fuzz/run.sh); the gcc build is unchanged.
if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DT_FUZZ needs clang (CC=clang), not ${CMAKE_C_COMPILER_ID}")
endif()
# (the library's objects are compiled in dtsim_obj when it exists, else in dtsim_lib)
if(TARGET dtsim_obj)
  target_compile_options(dtsim_obj PRIVATE -fsanitize=fuzzer-no-link)
else()
  target_compile_options(dtsim_lib PRIVATE -fsanitize=fuzzer-no-link)
endif()
foreach(h loader sets table recording)
  add_executable(fuzz_${h} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${h}.c)
  target_compile_options(fuzz_${h} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${h} PRIVATE dtsim_lib)
endforeach()
