find_package(Catch2 REQUIRED)

# One Catch2 main shared by all test programs; it prints the device and seed.
add_library(tvray_test_main OBJECT test_main.cpp)
target_link_libraries(tvray_test_main PUBLIC Catch2::Catch2 tvray_core tvray_private_includes)

# Every tests/test_*.cpp is its own program and ctest, with its own PoCL
# kernel cache so that parallel ctest runs do not race on it.
file(GLOB TVRAY_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(REMOVE_ITEM TVRAY_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_main.cpp)
# Under ASan only the host-side tests (loaders, transfer functions, cameras,
# option parsing, the double reference renderer): PoCL compiles kernels with
# its own LLVM in the process and is neither instrumented nor leak-free, and
# the device tests would take hours. The test main then lists no device.
set(TVRAY_HOST_TESTS test_volume_io test_nifti test_transfer_function test_camera test_option_values
  test_printable_text test_fuzz_regressions test_emptiness test_render)
set(TVRAY_SANITIZE_FILTER_test_render "~[device]~[layout]")  # the math and the double reference renderer
if(TVRAY_SANITIZE)
  list(TRANSFORM TVRAY_HOST_TESTS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE host_sources)
  list(TRANSFORM host_sources APPEND .cpp)
  set(TVRAY_TEST_SOURCES ${host_sources})
  target_compile_definitions(tvray_test_main PRIVATE TVRAY_TEST_NO_DEVICE=1)
  add_custom_target(host_tests)  # what scripts/sanitize.sh builds
  add_dependencies(host_tests ${TVRAY_HOST_TESTS})
endif()
foreach(src IN LISTS TVRAY_TEST_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} $<TARGET_OBJECTS:tvray_test_main>)
  target_link_libraries(${name} PRIVATE tvray_tools tvray_image tvray_private_includes Catch2::Catch2 tvray_warnings)
  target_compile_definitions(${name} PRIVATE
    TVRAY_BINARY="$<TARGET_FILE:tvray>"
    TVRAY_SOURCE_KERNEL_DIR="${CMAKE_SOURCE_DIR}/kernels"
    TVRAY_TEST_TMP="${CMAKE_BINARY_DIR}/test-tmp/${name}"
    TVRAY_TEST_FAILURES="${CMAKE_BINARY_DIR}/test-failures")
  if(name STREQUAL "test_ranks" AND TVRAY_WITH_MPI)
    target_compile_definitions(${name} PRIVATE TVRAY_TEST_WITH_MPI=1)
  endif()
  if(name STREQUAL "test_cli" OR name STREQUAL "test_batch" OR name STREQUAL "test_device_limits" OR
     name STREQUAL "test_ranks" OR name STREQUAL "test_stream" OR name STREQUAL "test_pictures" OR
     name STREQUAL "test_histogram" OR name STREQUAL "test_cancel")
    add_dependencies(${name} tvray)
  endif()
  if(name STREQUAL "test_fuzz_regressions")
    target_compile_definitions(${name} PRIVATE TVRAY_FUZZ_REGRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions")
  endif()
  if(name STREQUAL "test_option_values")
    target_sources(${name} PRIVATE ${CMAKE_SOURCE_DIR}/host/cli/options/option_values.cpp
      ${CMAKE_SOURCE_DIR}/host/cli/options/flag_names.cpp)
  endif()
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/test-tmp/${name})
  if(TVRAY_SANITIZE AND DEFINED TVRAY_SANITIZE_FILTER_${name})
    add_test(NAME ${name} COMMAND ${name} "${TVRAY_SANITIZE_FILTER_${name}}")
  else()
    add_test(NAME ${name} COMMAND ${name})
  endif()
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "POCL_CACHE_DIR=${CMAKE_BINARY_DIR}/pocl-cache/${name}"
    TIMEOUT 1500)
endforeach()

# The longest programs first (seconds on a 2-core machine), so that ctest -j
# runs the rest beside them; ctest learns costs only from an earlier run in
# the same build folder, and a clean clone has none.
foreach(cost IN ITEMS test_skip:400 test_preintegration:140 test_cli:130 test_shading:85 test_ranks:40 test_batch:30
        test_stream:60 test_kd_adapt:20 test_emptiness_grid:15 test_distance_map:12 test_device_limits:11 test_render:10)
  string(REPLACE ":" ";" pair ${cost})
  list(GET pair 0 name)
  list(GET pair 1 seconds)
  if(TEST ${name})
    set_tests_properties(${name} PROPERTIES COST ${seconds})
  endif()
endforeach()
