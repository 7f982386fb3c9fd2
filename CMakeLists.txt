cmake_minimum_required(VERSION 3.18)
project(pinid LANGUAGES CXX)

# pinid._bridge: Pinocchio algorithms on casadi::SX, handed to Python as serialized
# casadi.Function strings. Headers and libraries come from the pin, casadi and cmeel wheels
# installed in the (isolated) build environment.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

# Locate the cmeel prefix (pin, eigen, urdfdom, boost) and the casadi package of the build env.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os, sys, casadi; print(os.path.dirname(casadi.__file__)); print(next(os.path.join(p, 'cmeel.prefix') for p in sys.path if os.path.isdir(os.path.join(p, 'cmeel.prefix'))))"
  OUTPUT_VARIABLE _pinid_paths
  RESULT_VARIABLE _pinid_rc
  OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT _pinid_rc EQUAL 0)
  message(FATAL_ERROR "cannot locate the casadi and cmeel.prefix folders with ${Python_EXECUTABLE}")
endif()
string(REPLACE "\n" ";" _pinid_paths "${_pinid_paths}")
list(GET _pinid_paths 0 PINID_CASADI_DIR)
list(GET _pinid_paths 1 PINID_CMEEL_PREFIX)
message(STATUS "pinid: casadi at ${PINID_CASADI_DIR}, cmeel prefix at ${PINID_CMEEL_PREFIX}")

list(APPEND CMAKE_PREFIX_PATH "${PINID_CMEEL_PREFIX}")
set(casadi_DIR "${PINID_CASADI_DIR}/cmake")
find_package(pinocchio REQUIRED)
find_package(casadi CONFIG REQUIRED)

# Pinocchio on casadi::SX is header-only template code: one TU per algorithm keeps each compile
# small enough to build in parallel; -O1 costs little at run time (the heavy lifting happens in
# the generated casadi::Function, not in this code) and saves much compile time and memory.
pybind11_add_module(_bridge MODULE
  src/bridge/module.cpp
  src/bridge/aba.cpp
  src/bridge/rnea.cpp
  src/bridge/crba.cpp
  src/bridge/kinematics.cpp
  src/bridge/energy.cpp)
target_link_libraries(_bridge PRIVATE pinocchio::pinocchio casadi::casadi)

# Each TU needs up to ~3 GB of RAM: run at most one compile per core and per 3 GB available
# (Ninja's default of cores + 2 would oversubscribe both). PINID_COMPILE_JOBS overrides.
cmake_host_system_information(RESULT _pinid_cores QUERY NUMBER_OF_LOGICAL_CORES)
cmake_host_system_information(RESULT _pinid_mem_mb QUERY AVAILABLE_PHYSICAL_MEMORY)
math(EXPR _pinid_jobs "${_pinid_mem_mb} / 3000")
if(_pinid_jobs GREATER _pinid_cores)
  set(_pinid_jobs ${_pinid_cores})
endif()
if(_pinid_jobs LESS 1)
  set(_pinid_jobs 1)
endif()
set(PINID_COMPILE_JOBS ${_pinid_jobs} CACHE STRING "parallel compiles of the bridge TUs")
message(STATUS "pinid: at most ${PINID_COMPILE_JOBS} parallel bridge compiles")
set_property(GLOBAL APPEND PROPERTY JOB_POOLS pinid_compile=${PINID_COMPILE_JOBS})
set_property(TARGET _bridge PROPERTY JOB_POOL_COMPILE pinid_compile)
target_compile_options(_bridge PRIVATE -O1)
# The libraries are the ones Python's casadi and pinocchio load (pinid.bridge imports both first);
# the relative rpath also finds them when the extension is loaded on its own.
set_target_properties(_bridge PROPERTIES
  INSTALL_RPATH "$ORIGIN/../casadi;$ORIGIN/../cmeel.prefix/lib"
  BUILD_WITH_INSTALL_RPATH OFF)

install(TARGETS _bridge LIBRARY DESTINATION pinid)
