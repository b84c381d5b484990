# libFuzzer targets, one per parser (scripts/fuzz.sh builds and runs them).
# They link only the parsing sources, built with coverage and ASan + UBSan, so
# a fuzz build is a dozen files rather than the whole library.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TVRAY_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
set(TVRAY_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)

add_library(tvray_fuzz_parsers STATIC
  ${CMAKE_SOURCE_DIR}/host/base/printable_text.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/volume.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/format.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/raw.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/sidecar.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/nrrd.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/nifti.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/orientation.cpp
  ${CMAKE_SOURCE_DIR}/host/volume/raw_series_writer.cpp
  ${CMAKE_SOURCE_DIR}/host/base/transfer_function.cpp
  ${CMAKE_SOURCE_DIR}/host/render/camera.cpp
  ${CMAKE_SOURCE_DIR}/host/cli/options/option_values.cpp)
target_include_directories(tvray_fuzz_parsers PUBLIC ${CMAKE_SOURCE_DIR}/include ${CMAKE_SOURCE_DIR})
target_compile_options(tvray_fuzz_parsers PUBLIC ${TVRAY_FUZZ_FLAGS} PRIVATE -fsanitize=fuzzer-no-link)
target_link_options(tvray_fuzz_parsers PUBLIC -fsanitize=address,undefined)
target_link_libraries(tvray_fuzz_parsers PUBLIC nlohmann_json::nlohmann_json ZLIB::ZLIB Threads::Threads)

file(GLOB TVRAY_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(TVRAY_FUZZ_TARGETS "")
foreach(src IN LISTS TVRAY_FUZZ_SOURCES)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE tvray_fuzz_parsers)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  list(APPEND TVRAY_FUZZ_TARGETS ${name})
endforeach()
add_custom_target(fuzz_targets DEPENDS ${TVRAY_FUZZ_TARGETS})
