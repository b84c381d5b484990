cmake_minimum_required(VERSION 3.18)
project(tvray VERSION 0.1.0 LANGUAGES CXX)

option(TVRAY_WITH_OIIO "Write PNG/EXR through OpenImageIO (off: raw RGBA float + JSON only)" ON)
option(TVRAY_BUILD_TESTS "Build the Catch2 test suite" ON)
option(TVRAY_SANITIZE "ASan + UBSan build; the test suite is then only the host-side tests" OFF)
option(TVRAY_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; see scripts/fuzz.sh)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Every target, the library included: a bad read in a loader must be caught
# where it happens, not only in the tests' own code.
if(TVRAY_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenCL REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
# MPI (Open MPI: libopenmpi-dev) for `tvray render` over several ranks; on by
# default where it is installed, and only the CLI links it.
find_package(MPI COMPONENTS CXX QUIET)
option(TVRAY_WITH_MPI "Render a series over MPI ranks (mpirun -n N tvray render, tvray render --ranks N)" ${MPI_CXX_FOUND})
if(TVRAY_WITH_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "TVRAY_WITH_MPI=ON but no MPI was found (apt-get install libopenmpi-dev)")
endif()

add_library(tvray_warnings INTERFACE)
target_compile_options(tvray_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)

# Kernels are embedded at build time: every .cl file has its #include "..." of
# shared headers inlined, with #line markers so build logs name the real file.
file(GLOB TVRAY_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/kernels/*.cl)
file(GLOB TVRAY_KERNEL_HEADERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/kernels/*.h)
add_executable(tvray_embed cmake/embed_kernels.cpp)
set(TVRAY_EMBEDDED ${CMAKE_BINARY_DIR}/generated/embedded_kernels.cpp)
add_custom_command(
  OUTPUT ${TVRAY_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/generated
  COMMAND tvray_embed ${TVRAY_EMBEDDED} ${CMAKE_SOURCE_DIR}/kernels ${TVRAY_KERNEL_SOURCES}
  DEPENDS tvray_embed ${TVRAY_KERNEL_SOURCES} ${TVRAY_KERNEL_HEADERS}
  COMMENT "Embedding OpenCL kernels")

# Within the project every file may include "host/..." and "kernels/..."
# (private headers and the host/kernel shared headers); the libraries' users
# see only include/.
add_library(tvray_private_includes INTERFACE)
target_include_directories(tvray_private_includes INTERFACE ${CMAKE_SOURCE_DIR})

# Core library, by stage (host/README.md): base, device, volume, skip,
# render, pipeline. Depends only on OpenCL, zlib and header-only libraries;
# image files sit at the edge (host/io).
set(TVRAY_CORE_STAGES base device volume skip render pipeline)
set(TVRAY_CORE_SOURCES)
foreach(stage IN LISTS TVRAY_CORE_STAGES)
  file(GLOB_RECURSE stage_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/host/${stage}/*.cpp)
  list(APPEND TVRAY_CORE_SOURCES ${stage_sources})
endforeach()
add_library(tvray_core STATIC ${TVRAY_CORE_SOURCES} ${TVRAY_EMBEDDED})
target_include_directories(tvray_core PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_compile_definitions(tvray_core PUBLIC
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120)
target_link_libraries(tvray_core PUBLIC OpenCL::OpenCL nlohmann_json::nlohmann_json ZLIB::ZLIB Threads::Threads
  PRIVATE tvray_private_includes tvray_warnings)

# The tools over the core: data-set generators, benchmarks, the quality
# report, the split of a series over ranks.
file(GLOB TVRAY_TOOLS_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/host/generate/*.cpp
  ${CMAKE_SOURCE_DIR}/host/bench/*.cpp)
list(APPEND TVRAY_TOOLS_SOURCES ${CMAKE_SOURCE_DIR}/host/ranks/step_split.cpp)
add_library(tvray_tools STATIC ${TVRAY_TOOLS_SOURCES})
target_link_libraries(tvray_tools PUBLIC tvray_core PRIVATE tvray_private_includes tvray_warnings)

# Image output edge.
add_library(tvray_image STATIC host/io/image_io.cpp host/io/frame_writer.cpp host/io/pvcc_camera.cpp)
target_link_libraries(tvray_image PUBLIC tvray_core PRIVATE tvray_private_includes tvray_warnings)
# ParaView camera files (.pvcc) are XML: read with pugixml where it is found
# (scripts/deps.sh installs it; the GPU build may go without).
find_package(pugixml CONFIG QUIET)
if(pugixml_FOUND)
  target_compile_definitions(tvray_image PRIVATE TVRAY_WITH_PUGIXML=1)
  target_link_libraries(tvray_image PRIVATE pugixml::pugixml)
else()
  target_compile_definitions(tvray_image PRIVATE TVRAY_WITH_PUGIXML=0)
endif()
if(TVRAY_WITH_OIIO)
  # Debian 12's OpenImageIOConfig.cmake references paths its package does not
  # ship (opencv4, Imath targets); pkg-config describes it correctly.
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO Imath)
  target_compile_definitions(tvray_image PUBLIC TVRAY_WITH_OIIO=1)
  target_link_libraries(tvray_image PRIVATE PkgConfig::OIIO)
endif()

# The command line: one file per subcommand (host/cli) and the ranks a
# series is rendered over (host/ranks: MPI where it is built with it).
file(GLOB_RECURSE TVRAY_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/host/cli/*.cpp)
list(APPEND TVRAY_CLI_SOURCES ${CMAKE_SOURCE_DIR}/host/ranks/rank_launch.cpp)
if(TVRAY_WITH_MPI)
  list(APPEND TVRAY_CLI_SOURCES ${CMAKE_SOURCE_DIR}/host/ranks/rank_group_mpi.cpp)
else()
  list(APPEND TVRAY_CLI_SOURCES ${CMAKE_SOURCE_DIR}/host/ranks/rank_group_single.cpp)
endif()
add_executable(tvray ${TVRAY_CLI_SOURCES})
target_link_libraries(tvray PRIVATE tvray_tools tvray_image CLI11::CLI11 tvray_private_includes tvray_warnings)
if(TVRAY_WITH_MPI)
  target_link_libraries(tvray PRIVATE MPI::MPI_CXX)
endif()
set_target_properties(tvray PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(TVRAY_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TVRAY_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
