# The Python module: build/python/sadfor/ holds the extension _sadfor, the pure-Python package
# (python/sadfor/*.py, copied at every build) and a copy of the pagmo module, so that
# PYTHONPATH=build/python is the whole set-up. Debian's interpreter, the one its numpy, pandas,
# matplotlib and OpenTURNS belong to, unless the configure line names another.
if(NOT DEFINED Python_EXECUTABLE)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
message(STATUS "sadfor: Python module for ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")

set(SADFOR_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/sadfor)
set(SADFOR_PAGMO_FILE ${CMAKE_SHARED_MODULE_PREFIX}sadfor_pagmo${CMAKE_SHARED_MODULE_SUFFIX})
file(GLOB SADFOR_PYTHON_MODULE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pybind11_add_module(sadfor_python MODULE ${SADFOR_PYTHON_MODULE_SOURCES})
target_link_libraries(sadfor_python PRIVATE sadfor_commands sadfor_cluster)
target_compile_options(sadfor_python PRIVATE -Wall -Wextra)
target_compile_definitions(sadfor_python PRIVATE "SADFOR_PAGMO_MODULE=\"${SADFOR_PAGMO_FILE}\"")
set_target_properties(sadfor_python PROPERTIES OUTPUT_NAME _sadfor LIBRARY_OUTPUT_DIRECTORY ${SADFOR_PYTHON_DIR})

file(GLOB SADFOR_PYTHON_PACKAGE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sadfor/*.py)
set(SADFOR_PYTHON_COPIES "")
foreach(src ${SADFOR_PYTHON_PACKAGE})
  get_filename_component(name ${src} NAME)
  add_custom_command(OUTPUT ${SADFOR_PYTHON_DIR}/${name} COMMAND ${CMAKE_COMMAND} -E copy ${src} ${SADFOR_PYTHON_DIR}/${name}
                     DEPENDS ${src} COMMENT "sadfor python: ${name}")
  list(APPEND SADFOR_PYTHON_COPIES ${SADFOR_PYTHON_DIR}/${name})
endforeach()
add_custom_command(OUTPUT ${SADFOR_PYTHON_DIR}/${SADFOR_PAGMO_FILE}
                   COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:sadfor_pagmo> ${SADFOR_PYTHON_DIR}/
                   DEPENDS sadfor_pagmo COMMENT "sadfor python: the pagmo module")
add_custom_target(sadfor_python_package ALL DEPENDS ${SADFOR_PYTHON_COPIES} ${SADFOR_PYTHON_DIR}/${SADFOR_PAGMO_FILE})
add_dependencies(sadfor_python sadfor_python_package)

# The Python tests: pytest from Debian on the built package and the program (bit-for-bit checks),
# one ctest test per file so that ctest -j spreads them.
file(GLOB SADFOR_PYTHON_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/python/test_*.py)
foreach(test ${SADFOR_PYTHON_TESTS})
  get_filename_component(name ${test} NAME_WE)
  add_test(NAME python:${name} COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${test}
           WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
  set_tests_properties(python:${name} PROPERTIES TIMEOUT 600 ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SADFOR_BINARY=$<TARGET_FILE:sadfor>;SADFOR_SOURCE_DIR=${CMAKE_SOURCE_DIR};MPLBACKEND=Agg;PYTHONDONTWRITEBYTECODE=1")
endforeach()
