# Builds ScaraSR800.fmu (FMI 2.0, model exchange and co-simulation) from these sources:
# binaries/linux64 with the host compiler, binaries/win64 cross-compiled with MinGW-w64.
cmake_minimum_required(VERSION 3.20)
project(ScaraSR800 C)

set(MODEL_IDENTIFIER ScaraSR800)
set(VARIABLES_SOURCE "${CMAKE_CURRENT_SOURCE_DIR}/../scara_cosim/plant_variables.toml"
    CACHE FILEPATH "The one source of the FMU's variables")
set(SR800_WIN64 AUTO CACHE STRING
    "Cross-compile binaries/win64 with MinGW-w64: AUTO (when x86_64-w64-mingw32-gcc is found), ON, OFF")
set_property(CACHE SR800_WIN64 PROPERTY STRINGS AUTO ON OFF)
# Set only by this file for its own win64 sub-build: build the DLL from these generated sources.
set(SR800_GENERATED_DIR "" CACHE PATH "Internal: generated sources of a binary-only build")

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(MODEL_SOURCES model/sr800_physics.c model/sr800_integrator.c)
set(MODEL_HEADERS model/sr800_physics.h model/sr800_integrator.h)
# Version-neutral instance layer, then the thin FMI 2.0 entry points over it.
set(FMI_SOURCES fmi/sr800_instance.c fmi/sr800_values.c fmi/sr800_cosimulation.c
    fmi/sr800_modelexchange.c fmi/fmi2_functions.c)
set(FMI_HEADERS fmi/fmi2_api.h fmi/sr800_instance.h)

# The FMU's shared library, the same sources and warnings on every platform.
function(sr800_add_binary gen_dir)
  add_library(${MODEL_IDENTIFIER} SHARED ${MODEL_SOURCES} ${FMI_SOURCES}
              ${gen_dir}/sr800_variables.c)
  set_target_properties(${MODEL_IDENTIFIER} PROPERTIES
    PREFIX ""
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    C_VISIBILITY_PRESET hidden)
  target_include_directories(${MODEL_IDENTIFIER} PRIVATE model fmi ${gen_dir})
  target_compile_options(${MODEL_IDENTIFIER} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  target_link_options(${MODEL_IDENTIFIER} PRIVATE -Wl,--no-undefined)
  if(WIN32)
    # Windows exports only what fmi2_api.h marks __declspec(dllexport) (the FMI functions).
    # MinGW's C99 printf family instead of msvcrt's, so log lines read as on Linux; libgcc
    # linked in, so the DLL needs no MinGW runtime DLL next to it.
    target_compile_definitions(${MODEL_IDENTIFIER} PRIVATE __USE_MINGW_ANSI_STDIO=1)
    target_link_options(${MODEL_IDENTIFIER} PRIVATE -static-libgcc -s)
  else()
    target_link_libraries(${MODEL_IDENTIFIER} PRIVATE m)
  endif()
endfunction()

if(SR800_GENERATED_DIR)
  sr800_add_binary(${SR800_GENERATED_DIR})
  return()
endif()

find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter)
set(GEN_DIR "${CMAKE_BINARY_DIR}/generated")
set(GENERATED ${GEN_DIR}/modelDescription.xml ${GEN_DIR}/sr800_variables.h
    ${GEN_DIR}/sr800_variables.c)
set(SOURCE_ARGS)
foreach(src IN LISTS MODEL_SOURCES FMI_SOURCES)
  get_filename_component(name ${src} NAME)
  list(APPEND SOURCE_ARGS --source ${name})
endforeach()
add_custom_command(
  OUTPUT ${GENERATED}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/generate_sources.py
          ${VARIABLES_SOURCE} ${GEN_DIR} ${SOURCE_ARGS}
  DEPENDS ${VARIABLES_SOURCE} ${CMAKE_CURRENT_SOURCE_DIR}/generate_sources.py
  COMMENT "Generating modelDescription.xml and sr800_variables.[ch] from plant_variables.toml")

sr800_add_binary(${GEN_DIR})

set(SHIPPED_SOURCES)
foreach(src IN LISTS MODEL_SOURCES MODEL_HEADERS FMI_SOURCES FMI_HEADERS)
  list(APPEND SHIPPED_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/${src}")
endforeach()
list(APPEND SHIPPED_SOURCES ${GEN_DIR}/sr800_variables.h ${GEN_DIR}/sr800_variables.c)

# win64: a second CMake build of this file with the MinGW-w64 toolchain, binary only.
find_program(SR800_MINGW_CC x86_64-w64-mingw32-gcc)
set(WIN64_DLL)
if(SR800_WIN64 STREQUAL "OFF")
  message(STATUS "win64 binaries: off (SR800_WIN64=OFF)")
elseif(SR800_MINGW_CC)
  set(WIN64_DIR "${CMAKE_BINARY_DIR}/win64")
  set(WIN64_DLL "${WIN64_DIR}/${MODEL_IDENTIFIER}.dll")
  set(TOOLCHAIN "${CMAKE_CURRENT_SOURCE_DIR}/cmake/mingw-w64-x86_64.cmake")
  add_custom_command(
    OUTPUT ${WIN64_DLL}
    COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR} -B ${WIN64_DIR} -G ${CMAKE_GENERATOR}
            -DCMAKE_TOOLCHAIN_FILE=${TOOLCHAIN} -DCMAKE_C_COMPILER=${SR800_MINGW_CC}
            -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE} -DSR800_GENERATED_DIR=${GEN_DIR}
    COMMAND ${CMAKE_COMMAND} --build ${WIN64_DIR}
    DEPENDS ${SHIPPED_SOURCES} ${TOOLCHAIN} ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt
    COMMENT "Cross-compiling binaries/win64/${MODEL_IDENTIFIER}.dll with ${SR800_MINGW_CC}")
  message(STATUS "win64 binaries: cross-compiled with ${SR800_MINGW_CC}")
elseif(SR800_WIN64 STREQUAL "ON")
  message(FATAL_ERROR "SR800_WIN64=ON but x86_64-w64-mingw32-gcc was not found "
                      "(Debian: apt-get install gcc-mingw-w64-x86-64)")
else()
  message(STATUS "win64 binaries: skipped, x86_64-w64-mingw32-gcc not found "
                 "(Debian: apt-get install gcc-mingw-w64-x86-64)")
endif()

# Stage the FMU's folder layout, then zip it.
set(STAGE "${CMAKE_BINARY_DIR}/fmu")
set(FMU_FILE "${CMAKE_BINARY_DIR}/${MODEL_IDENTIFIER}.fmu")
set(STAGE_WIN64)
if(WIN64_DLL)
  set(STAGE_WIN64
      COMMAND ${CMAKE_COMMAND} -E make_directory ${STAGE}/binaries/win64
      COMMAND ${CMAKE_COMMAND} -E copy ${WIN64_DLL} ${STAGE}/binaries/win64/)
endif()
add_custom_command(
  OUTPUT ${FMU_FILE}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${STAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${STAGE}/binaries/linux64 ${STAGE}/sources
          ${STAGE}/documentation
  COMMAND ${CMAKE_COMMAND} -E copy ${GEN_DIR}/modelDescription.xml ${STAGE}/
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:${MODEL_IDENTIFIER}> ${STAGE}/binaries/linux64/
  ${STAGE_WIN64}
  COMMAND ${CMAKE_COMMAND} -E copy ${SHIPPED_SOURCES} ${STAGE}/sources/
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/documentation
          ${STAGE}/documentation
  COMMAND ${CMAKE_COMMAND} -E rm -f ${FMU_FILE}
  COMMAND ${CMAKE_COMMAND} -E chdir ${STAGE} ${CMAKE_COMMAND} -E tar cf ${FMU_FILE} --format=zip
          modelDescription.xml binaries sources documentation
  DEPENDS ${MODEL_IDENTIFIER} ${WIN64_DLL} ${GENERATED} ${SHIPPED_SOURCES}
          ${CMAKE_CURRENT_SOURCE_DIR}/documentation/index.html
  COMMENT "Packaging ${FMU_FILE}")
add_custom_target(fmu ALL DEPENDS ${FMU_FILE})
