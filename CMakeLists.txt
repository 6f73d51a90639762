cmake_minimum_required(VERSION 3.25)
project(head_recon VERSION 0.1.0 LANGUAGES CXX)

# head_recon: native core (library), Python module for Blender, CLI, tests, benchmarks.
# Every stage is one header in native/include/head_recon/ and one source in native/src/;
# new stages are picked up by the globs below.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HEAD_RECON_BUILD_TESTS "Build the GoogleTest tests" ON)
option(HEAD_RECON_BUILD_PYTHON "Build the Python module loaded by the Blender add-on" ON)
option(HEAD_RECON_BUILD_BENCHMARKS "Build the benchmark programs" ON)
option(HEAD_RECON_BUILD_FUZZERS "Build the readers' libFuzzer harnesses (clang only; tests/fuzz)" OFF)
option(HEAD_RECON_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/sanitize.sh)" OFF)
if(HEAD_RECON_SANITIZE)
  # Every target of this project; the libraries it links (Open3D, Embree, TBB) stay as built.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(embree 3 REQUIRED)
find_package(Open3D REQUIRED)
# CGAL 5.5 is header-only (exact predicates; GMP and MPFR for the exact fallback). Found after
# the others: it appends its own Find modules (Eigen3, OpenMesh among them) to the module path.
find_package(CGAL REQUIRED)

set(HEAD_RECON_WARNINGS -Wall -Wextra -Wpedantic)

# --- core library ---------------------------------------------------------------------
file(GLOB HEAD_RECON_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/native/src/*.cpp)
# The exact triangle tests and the scan simulation's remeshing are compiled on their own:
# CGAL's usage requirements include -frounding-math (for its interval filters), which must
# not change how the rest is compiled.
set(HEAD_RECON_CGAL_SOURCES ${CMAKE_SOURCE_DIR}/native/src/triangle_intersection.cpp
  ${CMAKE_SOURCE_DIR}/native/src/scan_simulation_remesh.cpp)
list(REMOVE_ITEM HEAD_RECON_SOURCES ${HEAD_RECON_CGAL_SOURCES})
add_library(head_recon_cgal OBJECT ${HEAD_RECON_CGAL_SOURCES})
target_include_directories(head_recon_cgal PRIVATE ${CMAKE_SOURCE_DIR}/native/include)
target_compile_options(head_recon_cgal PRIVATE ${HEAD_RECON_WARNINGS})
target_link_libraries(head_recon_cgal PRIVATE Eigen3::Eigen CGAL::CGAL)
add_library(head_recon STATIC ${HEAD_RECON_SOURCES})
target_link_libraries(head_recon PRIVATE head_recon_cgal)
target_include_directories(head_recon PUBLIC ${CMAKE_SOURCE_DIR}/native/include)
target_compile_options(head_recon PRIVATE ${HEAD_RECON_WARNINGS})
target_compile_definitions(head_recon PUBLIC
  HEAD_RECON_VERSION="${PROJECT_VERSION}"
  _USE_MATH_DEFINES)
target_link_libraries(head_recon PUBLIC Eigen3::Eigen PRIVATE OpenMeshCore OpenMeshTools embree Open3D::Open3D)
find_package(Threads REQUIRED)
target_link_libraries(head_recon PUBLIC Threads::Threads)

# --- command-line tool ----------------------------------------------------------------
file(GLOB HEAD_RECON_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/native/cli/*.cpp)
add_executable(head-recon ${HEAD_RECON_CLI_SOURCES})
target_compile_options(head-recon PRIVATE ${HEAD_RECON_WARNINGS})
target_link_libraries(head-recon PRIVATE head_recon)
target_compile_definitions(head-recon PRIVATE HEAD_RECON_TEMPLATE_DIR="${CMAKE_SOURCE_DIR}/blend_templates"
                           HEAD_RECON_DETECT_COMMAND="${CMAKE_SOURCE_DIR}/scripts/head-recon-detect")

# --- Python module (imported by Debian's Blender, system Python 3) ---------------------
if(HEAD_RECON_BUILD_PYTHON)
  # Debian's Blender runs the system Python; build against it, not another interpreter on PATH.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python the module is built for")
  endif()
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB HEAD_RECON_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/native/python/*.cpp)
  # NO_EXTRAS: no link-time optimisation (it re-inlines OpenMesh into the module and doubles
  # the link time on two cores for no measurable gain).
  pybind11_add_module(_native NO_EXTRAS ${HEAD_RECON_PY_SOURCES})
  target_compile_options(_native PRIVATE ${HEAD_RECON_WARNINGS})
  target_link_libraries(_native PRIVATE head_recon)
  # The add-on loads the module from its own folder (as a bundled extension would).
  add_custom_command(TARGET _native POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_native> ${CMAKE_SOURCE_DIR}/addon/head_recon/
    COMMENT "Copying the native module into addon/head_recon/")
endif()

# --- the add-on's own copy of the generic head ---------------------------------------------
# The add-on finds its default template in addon/head_recon/data/ next to its own files, so a
# copied, linked or zipped add-on carries it; the files are copied from blend_templates/.
set(HEAD_RECON_ADDON_DATA ${CMAKE_SOURCE_DIR}/addon/head_recon/data)
set(HEAD_RECON_ADDON_DATA_OUTPUTS)
foreach(name generic_head.json generic_head.obj README.md)
  add_custom_command(OUTPUT ${HEAD_RECON_ADDON_DATA}/${name}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${HEAD_RECON_ADDON_DATA}
    COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_SOURCE_DIR}/blend_templates/${name} ${HEAD_RECON_ADDON_DATA}/${name}
    DEPENDS ${CMAKE_SOURCE_DIR}/blend_templates/${name}
    COMMENT "Copying blend_templates/${name} into addon/head_recon/data/")
  list(APPEND HEAD_RECON_ADDON_DATA_OUTPUTS ${HEAD_RECON_ADDON_DATA}/${name})
endforeach()
add_custom_target(addon_data ALL DEPENDS ${HEAD_RECON_ADDON_DATA_OUTPUTS})

# --- tests ------------------------------------------------------------------------------
if(HEAD_RECON_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB HEAD_RECON_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/cpp/*_test.cpp)
  file(GLOB HEAD_RECON_TEST_HELPERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/cpp/helpers/*.cpp)
  add_executable(head_recon_tests ${HEAD_RECON_TEST_SOURCES} ${HEAD_RECON_TEST_HELPERS})
  target_include_directories(head_recon_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests/cpp)
  target_compile_options(head_recon_tests PRIVATE ${HEAD_RECON_WARNINGS})
  target_compile_definitions(head_recon_tests PRIVATE
    HEAD_RECON_CLI="$<TARGET_FILE:head-recon>"
    HEAD_RECON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_link_libraries(head_recon_tests PRIVATE head_recon GTest::gtest GTest::gtest_main)
  if(HEAD_RECON_SANITIZE)
    # The tests' own sources leave out UBSan's pointer checks, which take some 40 % of their
    # compile time under the sanitizers; the core and the CLI, the code under test, keep them.
    target_compile_options(head_recon_tests PRIVATE -fno-sanitize=null,alignment,object-size,pointer-overflow,vptr)
  endif()
  add_dependencies(head_recon_tests head-recon)
  gtest_discover_tests(head_recon_tests DISCOVERY_TIMEOUT 60)
  # The bad-input corpus (tests/corpus): generated hostile files through the CLI and, when
  # it is built, the Python module (imported by the system Python it is built for).
  find_program(HEAD_RECON_SYSTEM_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(HEAD_RECON_SYSTEM_PYTHON)
    add_test(NAME Corpus.Cli COMMAND ${HEAD_RECON_SYSTEM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/corpus/run_corpus.py
             --cli $<TARGET_FILE:head-recon>)
    if(HEAD_RECON_BUILD_PYTHON)
      add_test(NAME Corpus.Module COMMAND ${HEAD_RECON_SYSTEM_PYTHON} ${CMAKE_SOURCE_DIR}/tests/corpus/run_corpus.py
               --module ${CMAKE_SOURCE_DIR}/addon/head_recon)
    endif()
  endif()
endif()

# --- benchmarks (programs that print figures; never run as tests) ------------------------
if(HEAD_RECON_BUILD_BENCHMARKS)
  file(GLOB HEAD_RECON_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/benchmarks/*.cpp)
  # bench_readers runs Debian's tinyobjloader (libtinyobjloader-dev) as its peer; without it
  # that one benchmark is left out.
  find_package(tinyobjloader CONFIG QUIET)
  if(NOT TARGET tinyobjloader::tinyobjloader_double)
    list(FILTER HEAD_RECON_BENCH_SOURCES EXCLUDE REGEX "/bench_readers\\.cpp$")
    message(STATUS "tinyobjloader not found: bench_readers is not built")
  endif()
  foreach(src ${HEAD_RECON_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE ${HEAD_RECON_WARNINGS})
    # Benchmarks run peers (OpenMesh, Open3D) in the same run, so they see those libraries too.
    target_link_libraries(${name} PRIVATE head_recon OpenMeshCore OpenMeshTools embree Open3D::Open3D)
  endforeach()
  if(TARGET bench_readers)
    target_link_libraries(bench_readers PRIVATE tinyobjloader::tinyobjloader_double)
  endif()
endif()

# --- fuzzers (clang; target `fuzzers`; tests/fuzz/README.md) -----------------------------
if(HEAD_RECON_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
