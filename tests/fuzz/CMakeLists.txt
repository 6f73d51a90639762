# libFuzzer harnesses of the readers (HEAD_RECON_BUILD_FUZZERS=ON, clang only; see
# tests/fuzz/README.md). They compile the readers' sources themselves, with libFuzzer's
# coverage and AddressSanitizer + UndefinedBehaviorSanitizer, and need no other library.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "HEAD_RECON_BUILD_FUZZERS needs clang (-DCMAKE_CXX_COMPILER=clang++)")
endif()
set(HEAD_RECON_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g -O1)
set(src ${CMAKE_SOURCE_DIR}/native/src)
add_library(head_recon_fuzz_readers STATIC
  ${src}/io.cpp ${src}/io_obj.cpp ${src}/io_off.cpp ${src}/io_ply.cpp ${src}/io_stl.cpp
  ${src}/io_text.cpp ${src}/io_xyz.cpp ${src}/number_parse.cpp ${src}/mesh.cpp
  ${src}/json_file.cpp ${src}/landmarks.cpp ${src}/head_template.cpp)
target_include_directories(head_recon_fuzz_readers PUBLIC ${CMAKE_SOURCE_DIR}/native/include ${src})
target_compile_options(head_recon_fuzz_readers PUBLIC ${HEAD_RECON_FUZZ_FLAGS})
target_compile_options(head_recon_fuzz_readers PRIVATE -fsanitize=fuzzer-no-link)
target_link_libraries(head_recon_fuzz_readers PUBLIC Eigen3::Eigen)
target_link_options(head_recon_fuzz_readers PUBLIC -fsanitize=fuzzer,address,undefined)

set(HEAD_RECON_FUZZERS)
foreach(format ply obj stl off xyz)
  add_executable(fuzz_${format} fuzz_mesh_reader.cpp)
  target_compile_definitions(fuzz_${format} PRIVATE HEAD_RECON_FUZZ_FORMAT="${format}")
  target_link_libraries(fuzz_${format} PRIVATE head_recon_fuzz_readers)
  list(APPEND HEAD_RECON_FUZZERS fuzz_${format})
endforeach()
foreach(name landmarks template)
  add_executable(fuzz_${name} fuzz_file_reader.cpp)
  target_compile_definitions(fuzz_${name} PRIVATE HEAD_RECON_TEMPLATE_DIR="${CMAKE_SOURCE_DIR}/blend_templates"
                             HEAD_RECON_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(fuzz_${name} PRIVATE head_recon_fuzz_readers)
  list(APPEND HEAD_RECON_FUZZERS fuzz_${name})
endforeach()
target_compile_definitions(fuzz_template PRIVATE HEAD_RECON_FUZZ_TEMPLATE)
add_custom_target(fuzzers DEPENDS ${HEAD_RECON_FUZZERS})
