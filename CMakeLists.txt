cmake_minimum_required(VERSION 3.20)
project(GestureXL VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# The binary is tied to the build CPU: Eigen's AVX-512 GEMM is what makes CPU training viable.
option(GXL_NATIVE "Compile with -march=native" ON)
if(GXL_NATIVE)
  add_compile_options(-march=native)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter -Wno-maybe-uninitialized)
# CI builds with warnings as errors, so a new warning cannot land.
option(GXL_WERROR "Treat compiler warnings as errors" OFF)
if(GXL_WERROR)
  add_compile_options(-Werror)
endif()
# GXL_SANITIZE=address,undefined builds every target with those sanitizers (-fsanitize=...), with frame
# pointers for readable reports; UBSan findings abort, so a test run cannot pass over one.
set(GXL_SANITIZE "" CACHE STRING "Comma-separated sanitizers for -fsanitize= (e.g. address,undefined); empty = none")
if(GXL_SANITIZE)
  add_compile_options(-fsanitize=${GXL_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${GXL_SANITIZE})
endif()
# GXL_FUZZ builds the libFuzzer harnesses of fuzz/ (clang only): every target gets coverage instrumentation
# with ASan and UBSan; the harnesses link libFuzzer's driver. See scripts/fuzz.sh.
option(GXL_FUZZ "Build the libFuzzer harnesses (needs clang)" OFF)
if(GXL_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# GCC 12 false positive in std::string (GCC PR 105329)
add_compile_options(-Wno-restrict)
# sqrt and friends need not set errno (nothing reads it). With errno, GCC keeps every loop that calls std::sqrt
# scalar: AdamW's update and layer_norm's statistics. IEEE results are unchanged.
add_compile_options(-fno-math-errno)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")

find_package(OpenMP REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
pkg_check_modules(SOXR REQUIRED IMPORTED_TARGET soxr)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
# PyTorch checkpoints are zip archives (core/torch_checkpoint); speech onsets for beat consistency (metrics/).
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(AUBIO REQUIRED IMPORTED_TARGET aubio)
find_package(nlohmann_json 3 REQUIRED)

add_subdirectory(core)
add_subdirectory(data)
add_subdirectory(nn)
add_subdirectory(metrics)
add_subdirectory(apps)

option(GXL_EXAMPLES "Build the teaching examples (examples/, docs/internals/)" ON)

option(GXL_TESTS "Build the Catch2 tests" ON)
if(GXL_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GXL_EXAMPLES)
  add_subdirectory(examples)
endif()

if(GXL_FUZZ)
  add_subdirectory(fuzz)
endif()

option(GXL_BENCH "Build the Google Benchmark benchmarks" ON)
if(GXL_BENCH)
  add_subdirectory(bench)
endif()
