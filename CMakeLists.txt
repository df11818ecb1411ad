# pfsph: a LAMMPS plugin for the stabilised Total Lagrangian p-F JST-CSPH method.
#
# Builds pfsphplugin.so against the pinned PyPI wheel lammps==2025.7.22.4.0.
# The wheel's own LAMMPSConfig.cmake and liblammps.pc point to wrong folders, so the wheel is
# located from Python and an imported target is declared here by hand. MPI comes from the mpich
# wheel only (a plugin compiled against another MPI's mpi.h cannot run inside this LAMMPS).
cmake_minimum_required(VERSION 3.18)
# the version is written once, in python/pfsph/__init__.py (pyproject.toml reads it too)
file(STRINGS "${CMAKE_CURRENT_SOURCE_DIR}/python/pfsph/__init__.py" _pfsph_version_line REGEX "^__version__ = ")
string(REGEX REPLACE "^__version__ = \"([0-9.]+)\".*" "\\1" PFSPH_VERSION "${_pfsph_version_line}")
project(pfsph VERSION ${PFSPH_VERSION} LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Python3 REQUIRED COMPONENTS Interpreter)

# ---- the LAMMPS wheel -------------------------------------------------------------------------
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "import importlib.util, os; s = importlib.util.find_spec('lammps'); print(os.path.dirname(s.origin))"
  OUTPUT_VARIABLE PFSPH_LAMMPS_DIR OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0 OR NOT EXISTS "${PFSPH_LAMMPS_DIR}/include/lammps/pair.h")
  message(FATAL_ERROR "pfsph: the Python package 'lammps' (pip install lammps==2025.7.22.4.0) "
                      "was not found by ${Python3_EXECUTABLE}")
endif()
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c "import lammps; print(lammps.__version__)"
  OUTPUT_VARIABLE PFSPH_LAMMPS_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT PFSPH_LAMMPS_VERSION STREQUAL "20250722")
  message(FATAL_ERROR "pfsph: needs LAMMPS 22 Jul 2025 (lammps==2025.7.22.4.0), found ${PFSPH_LAMMPS_VERSION}")
endif()
message(STATUS "pfsph: LAMMPS wheel in ${PFSPH_LAMMPS_DIR}")

# ---- MPI headers from the mpich wheel ---------------------------------------------------------
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "from importlib import metadata; print([str(p.locate().parent) for p in metadata.files('mpich') if str(p).endswith('include/mpi.h')][0])"
  OUTPUT_VARIABLE PFSPH_MPI_INCLUDE OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0 OR NOT EXISTS "${PFSPH_MPI_INCLUDE}/mpi.h")
  message(FATAL_ERROR "pfsph: mpi.h of the 'mpich' wheel not found (pip install mpich)")
endif()
message(STATUS "pfsph: MPI headers in ${PFSPH_MPI_INCLUDE}")

add_library(LAMMPS::headers INTERFACE IMPORTED)
target_include_directories(LAMMPS::headers SYSTEM INTERFACE
  "${PFSPH_LAMMPS_DIR}/include/lammps" "${PFSPH_MPI_INCLUDE}")
target_compile_definitions(LAMMPS::headers INTERFACE LAMMPS_SMALLBIG)

# ---- Eigen 3.4 (cmeel-eigen from PyPI, or a system Eigen) --------------------------------------
execute_process(COMMAND "${Python3_EXECUTABLE}" -m cmeel cmake
  OUTPUT_VARIABLE _cmeel_prefix OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(_cmeel_prefix)
  string(REPLACE ":" ";" _cmeel_prefix "${_cmeel_prefix}")
  list(APPEND CMAKE_PREFIX_PATH ${_cmeel_prefix})
endif()
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# ---- OpenMP: compile with it, link the wheel's own libgomp (one runtime per process) -------------
file(GLOB PFSPH_GOMP "${PFSPH_LAMMPS_DIR}/../lammps.libs/libgomp*.so*")
option(PFSPH_OPENMP "thread the /omp styles with OpenMP" ON)

# ---- the LAMMPS-free numerics core (header-only: src/core) -----------------------------------------
set(PFSPH_WARN -Wall -Wextra -Wno-unused-parameter)
add_library(pfsph_core INTERFACE)
target_include_directories(pfsph_core INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/src/core")
target_link_libraries(pfsph_core INTERFACE Eigen3::Eigen)

# ---- the plugin: the styles of src/lammps over the core ---------------------------------------------
set(PFSPH_PLUGIN_SOURCES
  src/lammps/pfsphplugin.cpp
  src/lammps/fix_pfsph_state.cpp
  src/lammps/fix_pfsph_state_build.cpp
  src/lammps/fix_pfsph_state_store.cpp
  src/lammps/fix_pfsph_state_reverse.cpp
  src/lammps/fix_pfsph_state_check.cpp
  src/lammps/pair_pfsph.cpp
  src/lammps/pair_pfsph_diagnostics.cpp
  src/lammps/pair_pfsph_comm.cpp
  src/lammps/pair_pfsph_commands.cpp
  src/lammps/fix_pfsph_integrate.cpp
  src/lammps/fix_pfsph_integrate_balance.cpp
  src/lammps/fix_pfsph_integrate_bodies.cpp
  src/lammps/fix_pfsph_integrate_project.cpp
  src/lammps/fix_pfsph_integrate_step.cpp
  src/lammps/fix_pfsph_traction.cpp
  src/lammps/fix_pfsph_contact.cpp
  src/lammps/fix_pfsph_velocity.cpp
  src/lammps/fix_pfsph_symmetry.cpp
  src/lammps/compute_pfsph_global.cpp
  src/lammps/compute_pfsph_atom.cpp
  src/lammps/command_pfsph_set.cpp)
function(pfsph_plugin_target target)
  target_include_directories(${target} PRIVATE src/lammps)
  set_target_properties(${target} PROPERTIES PREFIX "" SUFFIX ".so"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_link_libraries(${target} PRIVATE pfsph_core LAMMPS::headers ${CMAKE_DL_LIBS})
  target_compile_options(${target} PRIVATE ${PFSPH_WARN} "-ffile-prefix-map=${CMAKE_SOURCE_DIR}/=")
  target_compile_definitions(${target} PRIVATE EIGEN_NO_DEBUG)
  if(PFSPH_OPENMP AND PFSPH_GOMP)
    list(GET PFSPH_GOMP 0 _gomp)
    target_compile_options(${target} PRIVATE -fopenmp)
    target_link_libraries(${target} PRIVATE "${_gomp}")
    set_target_properties(${target} PROPERTIES INSTALL_RPATH "$ORIGIN/../lammps.libs")
    target_compile_definitions(${target} PRIVATE PFSPH_HAVE_OPENMP)
  endif()
  # only lammpsplugin_init is exported
  target_link_options(${target} PRIVATE "-Wl,--exclude-libs,ALL")
endfunction()
add_library(pfsphplugin MODULE ${PFSPH_PLUGIN_SOURCES})
pfsph_plugin_target(pfsphplugin)
# -march=native: the plugin for the build machine's CPU only (not for a cluster with mixed nodes);
# off by default like LAMMPS's own build.  pip install . -Ccmake.define.PFSPH_NATIVE=ON
option(PFSPH_NATIVE "compile pfsphplugin.so for the build machine's CPU (-march=native)" OFF)
if(PFSPH_NATIVE)
  target_compile_options(pfsphplugin PRIVATE -march=native)
endif()
# Vector code for everyone (docs/install.md): copies of the whole plugin for two x86-64 levels
# beside pfsphplugin.so, pfsph-x86-64-v3.so (AVX2, FMA, Eigen's 256-bit packets) and
# pfsph-x86-64-v4.so (AVX-512 instructions, tuned like Intel's AVX-512 server cores, whose
# tuning keeps 256-bit vectors: as fast as -march=native on such a CPU, benchmarks/RESULTS.md).
# The plugin LAMMPS loads hands its styles over to the highest copy the CPU runs (unless
# PFSPH_ISA says otherwise); the names do not end in plugin.so, so LAMMPS never loads them itself.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=x86-64-v3 PFSPH_HAVE_X86_64_V3)
check_cxx_compiler_flag(-march=x86-64-v4 PFSPH_HAVE_X86_64_V4)
check_cxx_compiler_flag(-mtune-ctrl=^use_gather_2parts,^use_gather_4parts,^use_gather PFSPH_HAVE_NO_GATHER)
option(PFSPH_ISA_VARIANTS "build the x86-64-v3 and x86-64-v4 copies of the plugin (CPUs with AVX2 and FMA, or AVX-512)" ON)
set(PFSPH_VARIANT_TARGETS "")
if(PFSPH_ISA_VARIANTS AND NOT PFSPH_NATIVE AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  # the projection's exact sums in 128-bit vectors (for every build; the baseline has no wider
  # ones): 256-bit floating point in that short loop, every stage, slowed the whole step (the 1D
  # bar: 242 ns per particle-step with it, 214 without; benchmarks/results/projection_cost_width.json)
  set_source_files_properties(src/lammps/fix_pfsph_integrate_project.cpp PROPERTIES COMPILE_OPTIONS
                                                                             -mprefer-vector-width=128)
  foreach(level v3 v4)
    string(TOUPPER ${level} _L)
    if(NOT PFSPH_HAVE_X86_64_${_L})
      continue()
    endif()
    set(_t pfsph_x86_64_${level})
    add_library(${_t} MODULE ${PFSPH_PLUGIN_SOURCES})
    pfsph_plugin_target(${_t})
    target_compile_options(${_t} PRIVATE -march=x86-64-${level})
    if(level STREQUAL "v4")
      target_compile_options(${_t} PRIVATE -mtune=skylake-avx512)
      # and no gathers: that tuning vectorises loads through LAMMPS's pointer arrays (f[i][0]) as
      # gathers, slower here than scalar loads (the 1D bar's projection: 7.5 % of the step with
      # them, 4.1 % without, as in the x86-64-v3 copy; the same bits)
      if(PFSPH_HAVE_NO_GATHER)
        target_compile_options(${_t} PRIVATE -mtune-ctrl=^use_gather_2parts,^use_gather_4parts,^use_gather)
      endif()
    endif()
    target_compile_definitions(${_t} PRIVATE PFSPH_ISA_VARIANT="x86-64-${level}")
    set_target_properties(${_t} PROPERTIES OUTPUT_NAME "pfsph-x86-64-${level}")
    target_compile_definitions(pfsphplugin PRIVATE PFSPH_HAVE_ISA_${_L})
    list(APPEND PFSPH_VARIANT_TARGETS ${_t})
  endforeach()
  if(PFSPH_VARIANT_TARGETS)
    target_compile_definitions(pfsphplugin PRIVATE PFSPH_HAVE_ISA_VARIANTS)
  endif()
endif()

# a tiny C API over the LAMMPS-free core, for unit tests of kernels and materials through ctypes
add_library(pfsphcore MODULE src/core/capi.cpp)
set_target_properties(pfsphcore PROPERTIES PREFIX "" SUFFIX ".so" CXX_VISIBILITY_PRESET hidden)
target_link_libraries(pfsphcore PRIVATE pfsph_core)
target_compile_options(pfsphcore PRIVATE ${PFSPH_WARN} -Wno-unknown-pragmas)    # no OpenMP here: one thread

# the C++ unit tests of the core: one binary that links neither LAMMPS nor MPI (ctest, and
# tests/core/test_core_cpp.py runs the installed copy)
option(PFSPH_BUILD_TESTS "build the C++ unit tests of the core (pfsph_core_tests)" ON)
if(PFSPH_BUILD_TESTS)
  file(GLOB PFSPH_CORE_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/core/cpp/*.cpp")
  add_executable(pfsph_core_tests ${PFSPH_CORE_TESTS})
  target_link_libraries(pfsph_core_tests PRIVATE pfsph_core)
  target_compile_options(pfsph_core_tests PRIVATE ${PFSPH_WARN} -Wno-unknown-pragmas)
  enable_testing()
  add_test(NAME pfsph_core_tests COMMAND pfsph_core_tests)
endif()

if(SKBUILD)
  set(PFSPH_INSTALL_DIR pfsph)
else()
  set(PFSPH_INSTALL_DIR lib/pfsph)
endif()
install(TARGETS pfsphplugin pfsphcore ${PFSPH_VARIANT_TARGETS} LIBRARY DESTINATION ${PFSPH_INSTALL_DIR})
if(PFSPH_BUILD_TESTS)
  install(TARGETS pfsph_core_tests RUNTIME DESTINATION ${PFSPH_INSTALL_DIR})
endif()
# material files, found by pair_coeff ... file NAME when NAME is not in the current folder
install(DIRECTORY potentials/ DESTINATION ${PFSPH_INSTALL_DIR}/potentials FILES_MATCHING PATTERN "*.pfsph")
