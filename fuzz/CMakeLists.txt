# libFuzzer harnesses, one per parser (scripts/fuzz.sh builds and runs them with clang).
set(GXL_FUZZERS fuzz_bvh fuzz_audio fuzz_tsv fuzz_textgrid fuzz_word_vectors fuzz_npy fuzz_safetensors fuzz_metadata
                fuzz_config)
foreach(f ${GXL_FUZZERS})
  add_executable(${f} ${f}.cpp)
  target_link_libraries(${f} PRIVATE gxl_data gxl_core)
  target_link_options(${f} PRIVATE -fsanitize=fuzzer)
endforeach()
# The config parser is all the config harness needs of nn/ (the rest of the network is not a parser).
target_sources(fuzz_config PRIVATE ${PROJECT_SOURCE_DIR}/nn/config.cpp)
add_custom_target(fuzzers DEPENDS ${GXL_FUZZERS})
