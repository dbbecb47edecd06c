cmake_minimum_required(VERSION 3.25)
project(sadfor VERSION 0.1 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(SADFOR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# libFuzzer harnesses of the input layer (fuzz/): clang only. Everything is then instrumented for
# coverage as well, so one sanitizer tree (.ci/run's build-asan/) serves both the sanitized test
# suite and the fuzzers, instead of compiling the project twice under ASan.
option(SADFOR_FUZZ "Also build the libFuzzer harnesses in fuzz/ (needs clang and SADFOR_SANITIZE)" OFF)
if(SADFOR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SADFOR_FUZZ needs clang++ (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(NOT SADFOR_SANITIZE)
    message(FATAL_ERROR "SADFOR_FUZZ needs -DSADFOR_SANITIZE=ON (a fuzzer without ASan and UBSan finds only crashes)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(SADFOR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# The Python module (python/): Debian's pybind11 against Debian's interpreter. Its static libraries
# must then be position-independent to link into a shared object. Never in the sanitizer tree (an
# ASan runtime cannot be preloaded into /usr/bin/python3 by a test).
option(SADFOR_PYTHON "Build the Python module sadfor into build/python (needs pybind11 and /usr/bin/python3)" OFF)
if(SADFOR_PYTHON)
  if(SADFOR_SANITIZE)
    message(FATAL_ERROR "SADFOR_PYTHON is not built under the sanitizers (SADFOR_SANITIZE)")
  endif()
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Catch2 2.13 REQUIRED)
find_package(TBB REQUIRED)
find_package(NLopt REQUIRED)
find_package(Pagmo REQUIRED)

# Distributed runs: MPI is optional. Without it (or with -DSADFOR_MPI=OFF) cluster/ builds as a
# single process and sadfor behaves exactly as before.
option(SADFOR_MPI "Use MPI for distributed runs when an MPI library is found" ON)
if(SADFOR_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)  # the C API only; not the deprecated C++ bindings
  find_package(MPI COMPONENTS CXX)
endif()

# Simulation core: thread-agnostic physics, integration and the hybrid run.
file(GLOB SADFOR_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/*.cpp ${CMAKE_SOURCE_DIR}/core/hybrid/*.cpp)
add_library(sadfor_core STATIC ${SADFOR_CORE_SOURCES})
target_include_directories(sadfor_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(sadfor_core PUBLIC Eigen3::Eigen Boost::boost)
target_compile_options(sadfor_core PRIVATE -Wall -Wextra -Wpedantic)

# Studies and optimization: the only place with threads (oneTBB) and NLopt.
file(GLOB SADFOR_OPT_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/optimizer/*.cpp)
add_library(sadfor_optimizer STATIC ${SADFOR_OPT_SOURCES})
target_link_libraries(sadfor_optimizer PUBLIC sadfor_core nlohmann_json::nlohmann_json TBB::tbb NLopt::nlopt ${CMAKE_DL_LIBS})
target_compile_options(sadfor_optimizer PRIVATE -Wall -Wextra -Wpedantic)

# pagmo2 (NSGA-II and the hypervolume) as a module next to the programs, loaded on first use
# (optimizer/pagmo_api.h): linked into the programs, libpagmo and Boost.Serialization cost every
# command about 19 M instructions of start-up although only `optimize` in Pareto mode needs them.
# Built with the global flags, the sanitizers' included; only its entry point is exported.
add_library(sadfor_pagmo MODULE ${CMAKE_SOURCE_DIR}/optimizer/pagmo/pagmo_module.cpp)
target_include_directories(sadfor_pagmo PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(sadfor_pagmo PRIVATE Pagmo::pagmo)
target_compile_options(sadfor_pagmo PRIVATE -Wall -Wextra -Wpedantic)
set_target_properties(sadfor_pagmo PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                              LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
set_source_files_properties(${CMAKE_SOURCE_DIR}/optimizer/pagmo_loader.cpp PROPERTIES COMPILE_DEFINITIONS
                            "SADFOR_PAGMO_MODULE=\"$<TARGET_FILE_NAME:sadfor_pagmo>\"")

# Uncertainty and reliability: input distributions, sample designs, estimators, subset simulation
# and Sobol indices. Pure numerics on top of the optimizer layer's samplers; no threads of its own.
file(GLOB SADFOR_UQ_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/uq/*.cpp)
add_library(sadfor_uq STATIC ${SADFOR_UQ_SOURCES})
target_link_libraries(sadfor_uq PUBLIC sadfor_optimizer Eigen3::Eigen Boost::boost)
target_compile_options(sadfor_uq PRIVATE -Wall -Wextra -Wpedantic)

# Distributed evaluation over MPI ranks (rank 0 schedules and writes). Built twice from the same
# sources: sadfor_cluster as one process that never touches MPI (linked into `sadfor`, the tests and
# the fuzzers), and sadfor_cluster_mpi with MPI (linked into `sadfor-mpi` only), so that a command
# run without mpirun loads no MPI library. Only cluster/*.cpp see SADFOR_HAVE_MPI; its headers are
# the same for both, so the layers above compile once.
file(GLOB SADFOR_CLUSTER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cluster/*.cpp)
add_library(sadfor_cluster STATIC ${SADFOR_CLUSTER_SOURCES})
target_link_libraries(sadfor_cluster PUBLIC sadfor_optimizer)
target_compile_options(sadfor_cluster PRIVATE -Wall -Wextra -Wpedantic)
if(MPI_CXX_FOUND)
  add_library(sadfor_cluster_mpi STATIC ${SADFOR_CLUSTER_SOURCES})
  target_link_libraries(sadfor_cluster_mpi PUBLIC sadfor_optimizer MPI::MPI_CXX)
  target_compile_definitions(sadfor_cluster_mpi PRIVATE SADFOR_HAVE_MPI)
  target_compile_options(sadfor_cluster_mpi PRIVATE -Wall -Wextra -Wpedantic)
  message(STATUS "sadfor: MPI ${MPI_CXX_VERSION} found; distributed runs enabled (sadfor-mpi)")
else()
  message(STATUS "sadfor: no MPI; distributed runs disabled (no sadfor-mpi)")
endif()

# Input and output: the bounded JSON reader, the input document and its checks, document rules,
# safe output, text formatting and plots. Depends on the core only.
file(GLOB SADFOR_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/io/*.cpp)
add_library(sadfor_io STATIC ${SADFOR_IO_SOURCES})
target_link_libraries(sadfor_io PUBLIC sadfor_core nlohmann_json::nlohmann_json)
target_compile_options(sadfor_io PRIVATE -Wall -Wextra)

# The commands (simulate, study, optimize, uq, paper, bench and their common pipeline), on top of
# io, the optimizer and uq layers. The cluster layer is chosen at the final link (sadfor_cluster or
# sadfor_cluster_mpi), which is why it is not linked here.
file(GLOB SADFOR_COMMANDS_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/commands/*/*.cpp)
add_library(sadfor_commands STATIC ${SADFOR_COMMANDS_SOURCES})
target_link_libraries(sadfor_commands PUBLIC sadfor_io sadfor_optimizer sadfor_uq nlohmann_json::nlohmann_json)
# pagmo's headers only, for its version in commands/common/version.cpp; nothing links pagmo here.
target_include_directories(sadfor_commands PRIVATE $<TARGET_PROPERTY:Pagmo::pagmo,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_options(sadfor_commands PRIVATE -Wall -Wextra)

# The version and the git revision the tree was configured from, for `sadfor --version` and every
# output's metadata (commands/common/version.cpp only, so a new revision rebuilds one file).
execute_process(COMMAND git -C ${CMAKE_SOURCE_DIR} rev-parse --short=12 HEAD OUTPUT_VARIABLE SADFOR_GIT_REVISION
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE SADFOR_GIT_RC)
if(NOT SADFOR_GIT_RC EQUAL 0 OR SADFOR_GIT_REVISION STREQUAL "")
  set(SADFOR_GIT_REVISION "unknown")
endif()
set_source_files_properties(${CMAKE_SOURCE_DIR}/commands/common/version.cpp PROPERTIES COMPILE_DEFINITIONS
                            "SADFOR_VERSION=\"${PROJECT_VERSION}\";SADFOR_GIT_REVISION=\"${SADFOR_GIT_REVISION}\"")

# The command line: argument parsing, exit codes and signals. One set of objects, two programs:
# `sadfor` (one process) and, with MPI, `sadfor-mpi` for mpirun.
file(GLOB SADFOR_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/cli/*.cpp)
add_library(sadfor_cli OBJECT ${SADFOR_CLI_SOURCES})
target_link_libraries(sadfor_cli PUBLIC sadfor_commands CLI11::CLI11)
target_compile_options(sadfor_cli PRIVATE -Wall -Wextra)
add_executable(sadfor $<TARGET_OBJECTS:sadfor_cli>)
target_link_libraries(sadfor PRIVATE sadfor_commands sadfor_cluster CLI11::CLI11)
add_dependencies(sadfor sadfor_pagmo)
if(MPI_CXX_FOUND)
  add_executable(sadfor-mpi $<TARGET_OBJECTS:sadfor_cli>)
  target_link_libraries(sadfor-mpi PRIVATE sadfor_commands sadfor_cluster_mpi CLI11::CLI11)
  add_dependencies(sadfor-mpi sadfor_pagmo)
endif()

if(SADFOR_FUZZ)
  foreach(target fuzz_simulate_input fuzz_study fuzz_uq fuzz_optimize)
    add_executable(${target} fuzz/${target}.cpp)
    target_link_libraries(${target} PRIVATE sadfor_commands sadfor_cluster)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# Tests: one executable per tests/test_<concept>.cpp, sharing one Catch2 main.
enable_testing()
include(Catch)
add_library(sadfor_catch_main OBJECT tests/catch_main.cpp)
target_link_libraries(sadfor_catch_main PUBLIC Catch2::Catch2)
file(GLOB SADFOR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/test_*.cpp)
# The uq layer's own tests need only that layer: they link sadfor_uq, not the command line.
file(GLOB SADFOR_UQ_HEADERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/uq/*.h)
set(SADFOR_UQ_TESTS "")
foreach(header ${SADFOR_UQ_HEADERS})
  get_filename_component(concept ${header} NAME_WE)
  list(APPEND SADFOR_UQ_TESTS test_${concept})
endforeach()
foreach(src ${SADFOR_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} $<TARGET_OBJECTS:sadfor_catch_main>)
  if(name IN_LIST SADFOR_UQ_TESTS)
    target_link_libraries(${name} PRIVATE sadfor_uq Catch2::Catch2)
  else()
    target_link_libraries(${name} PRIVATE sadfor_commands sadfor_cluster Catch2::Catch2)
    target_compile_definitions(${name} PRIVATE SADFOR_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                               SADFOR_BINARY="$<TARGET_FILE:sadfor>")
    add_dependencies(${name} sadfor)
  endif()
  # -w NoTests: a test name that Catch cannot match as a filter (a ";" or "," in it) fails instead of
  # passing with no test run.
  catch_discover_tests(${name} TEST_PREFIX "${name}:" EXTRA_ARGS -w NoTests PROPERTIES TIMEOUT 900)
endforeach()

# cli/interrupt is part of the programs' own objects, not of a library the tests link.
target_sources(test_interrupt PRIVATE ${CMAKE_SOURCE_DIR}/cli/interrupt.cpp)

# The independent contact-invariant checker as a command line for scripts/contact_sweep.sh. Not a
# test itself; it needs nothing of the simulator, on purpose (tests/penetration_checker.h).
add_executable(check_penetration tests/check_penetration_main.cpp)
target_include_directories(check_penetration PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(check_penetration PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(check_penetration PRIVATE -Wall -Wextra -Wpedantic)
add_dependencies(test_contact_invariant check_penetration)
target_compile_definitions(test_contact_invariant PRIVATE CHECK_PENETRATION_BINARY="$<TARGET_FILE:check_penetration>")

# The distributed evaluator on 2 ranks (the single-process path is tests/test_distributed_map.cpp).
if(MPI_CXX_FOUND)
  add_executable(mpi_selftest tests/mpi_selftest_main.cpp)
  target_link_libraries(mpi_selftest PRIVATE sadfor_cluster_mpi)
  add_test(NAME mpi_selftest_2_ranks
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe --bind-to none $<TARGET_FILE:mpi_selftest>)
  # Root in CI containers, and no ptrace-based single copy there; leaks inside the MPI library are
  # not ours to report.
  # Each distributed command against its single-process run, and a killed worker rank resumed.
  set(SADFOR_MPI_RUN ${CMAKE_SOURCE_DIR}/tests/mpi_run_test.sh)
  add_test(NAME mpi_study_2_ranks
           COMMAND ${SADFOR_MPI_RUN} study $<TARGET_FILE:sadfor-mpi> ${MPIEXEC_EXECUTABLE}
                   ${CMAKE_SOURCE_DIR}/tests/data/mpi_study.json ${CMAKE_BINARY_DIR}/mpi_study_test kill)
  add_test(NAME mpi_optimize_2_ranks
           COMMAND ${SADFOR_MPI_RUN} optimize $<TARGET_FILE:sadfor-mpi> ${MPIEXEC_EXECUTABLE}
                   ${CMAKE_SOURCE_DIR}/tests/data/mpi_optimize.json ${CMAKE_BINARY_DIR}/mpi_optimize_test kill threads)
  add_test(NAME mpi_uq_subset_2_ranks
           COMMAND ${SADFOR_MPI_RUN} uq $<TARGET_FILE:sadfor-mpi> ${MPIEXEC_EXECUTABLE}
                   ${CMAKE_SOURCE_DIR}/tests/data/mpi_uq_subset.json ${CMAKE_BINARY_DIR}/mpi_uq_subset_test kill threads)
  add_test(NAME mpi_uq_lhs_2_ranks
           COMMAND ${SADFOR_MPI_RUN} uq $<TARGET_FILE:sadfor-mpi> ${MPIEXEC_EXECUTABLE}
                   ${CMAKE_SOURCE_DIR}/tests/data/mpi_uq_lhs.json ${CMAKE_BINARY_DIR}/mpi_uq_lhs_test)
  set(SADFOR_MPI_AGREEMENT_TESTS "")
  # The one-process `sadfor` started on several ranks refuses (each copy would run the whole command
  # over one --out) and names sadfor-mpi.
  add_test(NAME mpi_serial_binary_refuses_ranks
           COMMAND ${CMAKE_SOURCE_DIR}/tests/mpi_serial_refusal_test.sh $<TARGET_FILE:sadfor> ${MPIEXEC_EXECUTABLE})
  list(APPEND SADFOR_MPI_AGREEMENT_TESTS mpi_serial_binary_refuses_ranks)
  # Ranks with different command lines or inputs stop at the start agreement (exit 2, no hang).
  foreach(case differing_file missing_file missing_on_rank_0 other_command other_options bad_command_line
               version_on_rank_1)
    add_test(NAME mpi_start_agreement_${case}
             COMMAND ${CMAKE_SOURCE_DIR}/tests/mpi_agreement_test.sh $<TARGET_FILE:sadfor-mpi> ${MPIEXEC_EXECUTABLE}
                     ${CMAKE_SOURCE_DIR}/tests/data/mpi_study.json ${CMAKE_SOURCE_DIR}/tests/data/mpi_uq_lhs.json
                     ${CMAKE_BINARY_DIR}/mpi_agreement_test_${case} ${case})
    list(APPEND SADFOR_MPI_AGREEMENT_TESTS mpi_start_agreement_${case})
  endforeach()
  # A log that cannot be written (a file-size limit on the ranks) ends every rank with exit 4. Not in
  # the sanitizer pass, whose runtime writes and maps files of its own.
  if(NOT SADFOR_SANITIZE)
    add_test(NAME mpi_log_write_error_2_ranks
             COMMAND ${CMAKE_SOURCE_DIR}/tests/mpi_log_write_test.sh $<TARGET_FILE:sadfor-mpi> ${MPIEXEC_EXECUTABLE}
                     ${CMAKE_SOURCE_DIR}/tests/data/mpi_study.json ${CMAKE_BINARY_DIR}/mpi_log_write_test)
    list(APPEND SADFOR_MPI_AGREEMENT_TESTS mpi_log_write_error_2_ranks)
  endif()
  set_tests_properties(mpi_selftest_2_ranks mpi_study_2_ranks mpi_optimize_2_ranks mpi_uq_subset_2_ranks mpi_uq_lhs_2_ranks
                       ${SADFOR_MPI_AGREEMENT_TESTS} PROPERTIES TIMEOUT 600 ENVIRONMENT
    "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_btl_vader_single_copy_mechanism=none;ASAN_OPTIONS=detect_leaks=0")
endif()

# --- Python module -----------------------------------------------------------------------------
if(SADFOR_PYTHON)
  add_subdirectory(python)
endif()

# --- README tour -------------------------------------------------------------------------------
# Runs the fenced sh blocks of README.md's "Ten-minute tour" as written (tests/readme_tour_test.sh),
# in a scratch directory, and checks the output files they write.
if(TARGET sadfor)
  add_test(NAME readme_tour
           COMMAND ${CMAKE_SOURCE_DIR}/tests/readme_tour_test.sh ${CMAKE_SOURCE_DIR} $<TARGET_FILE:sadfor>)
  set_tests_properties(readme_tour PROPERTIES TIMEOUT 300)
endif()

# --- Output hardening -------------------------------------------------------------------------
# Issue 22's reproducers of the output layer (tests/output_hardening_test.sh): outputs bound to the
# directory opened at start, complete or absent, a consistent set, no output over an input, an owner
# claimed before the first record. The file-size-limit cases (ulimit -f) run outside the sanitizer
# pass: its runtime writes and maps files of its own.
if(TARGET sadfor)
  set(SADFOR_HARDENING_CASES item1 item4 item8 item9 adversarial sigint_output)
  if(NOT SADFOR_SANITIZE)
    list(APPEND SADFOR_HARDENING_CASES item2 item3)
  endif()
  foreach(case ${SADFOR_HARDENING_CASES})
    add_test(NAME output_hardening_${case}
             COMMAND ${CMAKE_SOURCE_DIR}/tests/output_hardening_test.sh $<TARGET_FILE:sadfor> ${CMAKE_SOURCE_DIR} ${case})
    set_tests_properties(output_hardening_${case} PROPERTIES TIMEOUT 300)
  endforeach()
endif()

# --- Source layout -----------------------------------------------------------------------------
# The layout's rules (scripts/check_layout.py): at most 12 concepts and 3000 lines per source
# folder, includes only down the layers, no include cycle; and the checker fails on each kind of
# violation. Debian's interpreter: the script needs nothing beyond the standard library.
find_program(SADFOR_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SADFOR_PYTHON3)
  add_test(NAME source_layout COMMAND ${CMAKE_SOURCE_DIR}/tests/source_layout_test.sh ${SADFOR_PYTHON3} ${CMAKE_SOURCE_DIR})
  set_tests_properties(source_layout PROPERTIES TIMEOUT 60)
endif()
