# sharecast's render engine: a C++17 extension built once at install (scikit-build-core).
cmake_minimum_required(VERSION 3.18...3.31)
project(sharecast_engine LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER)
  message(FATAL_ERROR "sharecast: no C++ compiler found: apt-get install g++")
endif()
message(STATUS "sharecast engine: C++ compiler ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(nanobind CONFIG REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)

option(SHARECAST_ASAN "Build the engine with AddressSanitizer (tests/test_engine_asan.py)" OFF)

set(ENGINE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/src/sharecast/engine/csrc)
# Bit-identity with the golden images needs IEEE arithmetic in source order: no FMA
# contraction, no fast-math. Never -march=native: the wheel runs on any x86-64 / aarch64.
set(ENGINE_FLAGS -O3 -ffp-contract=off -fno-math-errno -Wall -Wextra)
if(SHARECAST_ASAN)
  list(APPEND ENGINE_FLAGS -fsanitize=address -fno-omit-frame-pointer -O1 -g)
endif()

# The kernels (the one traversal's instances), compiled once per instruction set; the
# module picks one at import (csrc/isa.hpp, module.cpp). The baseline is portable.
set(KERNEL_SOURCES
  ${ENGINE_DIR}/loop_float.cpp
  ${ENGINE_DIR}/loop_fixed.cpp
  ${ENGINE_DIR}/loop_sum.cpp
  ${ENGINE_DIR}/bricked.cpp
  ${ENGINE_DIR}/table.cpp)
set(ENGINE_ISAS base)
set(ISA_FLAGS_base "")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag("-mavx2 -mbmi2" SHARECAST_CXX_AVX2)
  check_cxx_compiler_flag("-mavx512f -mavx512dq -mavx512bw -mavx512vl" SHARECAST_CXX_AVX512)
  if(SHARECAST_CXX_AVX2)
    list(APPEND ENGINE_ISAS avx2)
    set(ISA_FLAGS_avx2 -mavx2 -mbmi2)
  endif()
  if(SHARECAST_CXX_AVX512)
    list(APPEND ENGINE_ISAS avx512)
    set(ISA_FLAGS_avx512 -mavx2 -mbmi2 -mavx512f -mavx512dq -mavx512bw -mavx512vl)
  endif()
endif()
# SHARECAST_ENGINE_ISAS (e.g. "base;avx512") keeps a subset (the ASan build of the tests)
set(SHARECAST_ENGINE_ISAS "" CACHE STRING "instruction sets to build (empty: all the compiler has)")
if(SHARECAST_ENGINE_ISAS)
  set(_keep base)
  foreach(isa IN LISTS ENGINE_ISAS)
    if(NOT isa STREQUAL "base" AND isa IN_LIST SHARECAST_ENGINE_ISAS)
      list(APPEND _keep ${isa})
    endif()
  endforeach()
  set(ENGINE_ISAS ${_keep})
endif()
message(STATUS "sharecast engine: kernels for ${ENGINE_ISAS}")

set(ISA_OBJECTS "")
set(ISA_DEFS "")
foreach(isa IN LISTS ENGINE_ISAS)
  add_library(kernels_${isa} OBJECT ${KERNEL_SOURCES})
  set_target_properties(kernels_${isa} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_compile_features(kernels_${isa} PRIVATE cxx_std_17)
  target_compile_definitions(kernels_${isa} PRIVATE SC_ISA=${isa})
  target_compile_options(kernels_${isa} PRIVATE ${ENGINE_FLAGS} ${ISA_FLAGS_${isa}})
  target_link_libraries(kernels_${isa} PRIVATE OpenMP::OpenMP_CXX)
  list(APPEND ISA_OBJECTS $<TARGET_OBJECTS:kernels_${isa}>)
  if(NOT isa STREQUAL "base")
    string(TOUPPER ${isa} ISA_UPPER)
    list(APPEND ISA_DEFS SC_HAVE_${ISA_UPPER})
  endif()
endforeach()

nanobind_add_module(_core NB_STATIC
  ${ENGINE_DIR}/module.cpp
  ${ENGINE_DIR}/grids.cpp
  ${ISA_OBJECTS})
target_compile_features(_core PRIVATE cxx_std_17)
target_compile_definitions(_core PRIVATE ${ISA_DEFS})
target_compile_options(_core PRIVATE ${ENGINE_FLAGS})
target_link_libraries(_core PRIVATE OpenMP::OpenMP_CXX)
if(SHARECAST_ASAN)
  target_link_options(_core PRIVATE -fsanitize=address)
endif()
install(TARGETS _core LIBRARY DESTINATION sharecast/engine)

# ---- sharecast.engine._numeric: the numeric kernels outside the renderer (formerly numba):
# field arrays and sampling, Shamir sharing and decoding, fast recovery, wire bits, eval.
set(NUMERIC_DIR ${ENGINE_DIR}/numeric)
nanobind_add_module(_numeric NB_STATIC
  ${NUMERIC_DIR}/module.cpp
  ${NUMERIC_DIR}/field.cpp
  ${NUMERIC_DIR}/shamir.cpp
  ${NUMERIC_DIR}/bits.cpp
  ${NUMERIC_DIR}/recover.cpp
  ${NUMERIC_DIR}/eval.cpp)
target_compile_features(_numeric PRIVATE cxx_std_17)
# the same IEEE rules as _core: float sums in source order, no FMA contraction, no fast-math
target_compile_options(_numeric PRIVATE -O3 -ffp-contract=off -fno-math-errno -Wall -Wextra)
if(SHARECAST_ASAN)
  target_compile_options(_numeric PRIVATE -fsanitize=address -fno-omit-frame-pointer -O1 -g)
  target_link_options(_numeric PRIVATE -fsanitize=address)
endif()
install(TARGETS _numeric LIBRARY DESTINATION sharecast/engine)
# ---- end of _numeric
