# Builds ScaraSR800.fmu (FMI 2.0) and ScaraSR800_fmi3.fmu (FMI 3.0), model exchange and
# co-simulation, from these sources: one model and instance layer, one thin entry-point file
# per FMI version. Linux binaries with the host compiler, Windows ones cross-compiled with
# MinGW-w64.
cmake_minimum_required(VERSION 3.20)
project(ScaraSR800 C)

set(MODEL_IDENTIFIER ScaraSR800)
set(VARIABLES_SOURCE "${CMAKE_CURRENT_SOURCE_DIR}/../scara_cosim/plant_variables.toml"
    CACHE FILEPATH "The one source of the FMU's variables")
set(SR800_WIN64 AUTO CACHE STRING
    "Cross-compile the Windows binaries with MinGW-w64: AUTO (when the compiler is found), ON, OFF")
set_property(CACHE SR800_WIN64 PROPERTY STRINGS AUTO ON OFF)
# Set only by this file for its own win64 sub-build: build the DLLs from these generated sources.
set(SR800_GENERATED_DIR "" CACHE PATH "Internal: generated sources of a binary-only build")

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(MODEL_SOURCES model/sr800_physics.c model/sr800_integrator.c)
set(MODEL_HEADERS model/sr800_physics.h model/sr800_integrator.h)
# Version-neutral instance layer; each FMI version adds only its entry points over it.
set(CORE_SOURCES fmi/sr800_instance.c fmi/sr800_values.c fmi/sr800_cosimulation.c
    fmi/sr800_modelexchange.c)
set(CORE_HEADERS fmi/sr800_instance.h)
set(FMI2_SOURCES fmi/fmi2_functions.c)
set(FMI2_HEADERS fmi/fmi2_api.h)
set(FMI3_SOURCES fmi/fmi3_functions.c)
set(FMI3_HEADERS fmi/fmi3_api.h)

# The shared library of FMI version `version` (2 or 3), named ScaraSR800 in folder fmi<version>:
# the same sources and warnings on every platform.
function(sr800_add_binary version gen_dir)
  set(target sr800_fmi${version})
  add_library(${target} SHARED ${MODEL_SOURCES} ${CORE_SOURCES} ${FMI${version}_SOURCES}
              ${gen_dir}/sr800_variables.c)
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME ${MODEL_IDENTIFIER}
    PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fmi${version}
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fmi${version}
    ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fmi${version}
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    C_VISIBILITY_PRESET hidden)
  target_include_directories(${target} PRIVATE model fmi ${gen_dir})
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  target_link_options(${target} PRIVATE -Wl,--no-undefined)
  if(WIN32)
    # Windows exports only what fmi<version>_api.h marks __declspec(dllexport) (the FMI
    # functions). MinGW's C99 printf family instead of msvcrt's, so log lines read as on
    # Linux; libgcc linked in, so the DLL needs no MinGW runtime DLL next to it.
    target_compile_definitions(${target} PRIVATE __USE_MINGW_ANSI_STDIO=1)
    target_link_options(${target} PRIVATE -static-libgcc -s)
  else()
    target_link_libraries(${target} PRIVATE m)
  endif()
endfunction()

if(SR800_GENERATED_DIR)
  sr800_add_binary(2 ${SR800_GENERATED_DIR})
  sr800_add_binary(3 ${SR800_GENERATED_DIR})
  return()
endif()

find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter)
set(GEN_DIR "${CMAKE_BINARY_DIR}/generated")
set(GENERATED ${GEN_DIR}/modelDescription.xml ${GEN_DIR}/fmi3/modelDescription.xml
    ${GEN_DIR}/fmi3/buildDescription.xml ${GEN_DIR}/sr800_variables.h
    ${GEN_DIR}/sr800_variables.c)
set(SOURCE_ARGS)
foreach(version 2 3)
  set(flag --source)
  if(version EQUAL 3)
    set(flag --fmi3-source)
  endif()
  foreach(src IN LISTS MODEL_SOURCES CORE_SOURCES FMI${version}_SOURCES)
    get_filename_component(name ${src} NAME)
    list(APPEND SOURCE_ARGS ${flag} ${name})
  endforeach()
endforeach()
add_custom_command(
  OUTPUT ${GENERATED}
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/generate_sources.py
          ${VARIABLES_SOURCE} ${GEN_DIR} ${SOURCE_ARGS}
  DEPENDS ${VARIABLES_SOURCE} ${CMAKE_CURRENT_SOURCE_DIR}/generate_sources.py
  COMMENT "Generating the model descriptions and sr800_variables.[ch] from plant_variables.toml")

sr800_add_binary(2 ${GEN_DIR})
sr800_add_binary(3 ${GEN_DIR})

# What each FMU ships under sources/: the model, the instance layer, its own entry points.
foreach(version 2 3)
  set(SHIPPED_SOURCES_${version})
  foreach(src IN LISTS MODEL_SOURCES MODEL_HEADERS CORE_SOURCES CORE_HEADERS
                       FMI${version}_SOURCES FMI${version}_HEADERS)
    list(APPEND SHIPPED_SOURCES_${version} "${CMAKE_CURRENT_SOURCE_DIR}/${src}")
  endforeach()
  list(APPEND SHIPPED_SOURCES_${version} ${GEN_DIR}/sr800_variables.h
       ${GEN_DIR}/sr800_variables.c)
endforeach()
list(APPEND SHIPPED_SOURCES_3 ${GEN_DIR}/fmi3/buildDescription.xml)

# win64: a second CMake build of this file with the MinGW-w64 toolchain, binaries only.
find_program(SR800_MINGW_CC x86_64-w64-mingw32-gcc)
set(WIN64_DLL_2)
set(WIN64_DLL_3)
if(SR800_WIN64 STREQUAL "OFF")
  message(STATUS "win64 binaries: off (SR800_WIN64=OFF)")
elseif(SR800_MINGW_CC)
  set(WIN64_DIR "${CMAKE_BINARY_DIR}/win64")
  set(WIN64_DLL_2 "${WIN64_DIR}/fmi2/${MODEL_IDENTIFIER}.dll")
  set(WIN64_DLL_3 "${WIN64_DIR}/fmi3/${MODEL_IDENTIFIER}.dll")
  set(TOOLCHAIN "${CMAKE_CURRENT_SOURCE_DIR}/cmake/mingw-w64-x86_64.cmake")
  add_custom_command(
    OUTPUT ${WIN64_DLL_2} ${WIN64_DLL_3}
    COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR} -B ${WIN64_DIR} -G ${CMAKE_GENERATOR}
            -DCMAKE_TOOLCHAIN_FILE=${TOOLCHAIN} -DCMAKE_C_COMPILER=${SR800_MINGW_CC}
            -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE} -DSR800_GENERATED_DIR=${GEN_DIR}
    COMMAND ${CMAKE_COMMAND} --build ${WIN64_DIR}
    DEPENDS ${SHIPPED_SOURCES_2} ${SHIPPED_SOURCES_3} ${TOOLCHAIN}
            ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt
    COMMENT "Cross-compiling the Windows DLLs with ${SR800_MINGW_CC}")
  message(STATUS "win64 binaries: cross-compiled with ${SR800_MINGW_CC}")
elseif(SR800_WIN64 STREQUAL "ON")
  message(FATAL_ERROR "SR800_WIN64=ON but x86_64-w64-mingw32-gcc was not found "
                      "(Debian: apt-get install gcc-mingw-w64-x86-64)")
else()
  message(STATUS "win64 binaries: skipped, x86_64-w64-mingw32-gcc not found "
                 "(Debian: apt-get install gcc-mingw-w64-x86-64)")
endif()

# Stage one FMU's folder layout, then zip it. FMI 2.0 and 3.0 name the platform folders
# differently (linux64 / x86_64-linux, win64 / x86_64-windows).
function(sr800_package version fmu_name linux_dir windows_dir model_description)
  set(stage "${CMAKE_BINARY_DIR}/stage-fmi${version}")
  set(fmu_file "${CMAKE_BINARY_DIR}/${fmu_name}")
  set(stage_windows)
  if(WIN64_DLL_${version})
    set(stage_windows
        COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/binaries/${windows_dir}
        COMMAND ${CMAKE_COMMAND} -E copy ${WIN64_DLL_${version}} ${stage}/binaries/${windows_dir}/)
  endif()
  add_custom_command(
    OUTPUT ${fmu_file}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${stage}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${stage}/binaries/${linux_dir} ${stage}/sources
            ${stage}/documentation
    COMMAND ${CMAKE_COMMAND} -E copy ${model_description} ${stage}/modelDescription.xml
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:sr800_fmi${version}>
            ${stage}/binaries/${linux_dir}/
    ${stage_windows}
    COMMAND ${CMAKE_COMMAND} -E copy ${SHIPPED_SOURCES_${version}} ${stage}/sources/
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/documentation
            ${stage}/documentation
    COMMAND ${CMAKE_COMMAND} -E rm -f ${fmu_file}
    COMMAND ${CMAKE_COMMAND} -E chdir ${stage} ${CMAKE_COMMAND} -E tar cf ${fmu_file}
            --format=zip modelDescription.xml binaries sources documentation
    DEPENDS sr800_fmi${version} ${WIN64_DLL_${version}} ${GENERATED}
            ${SHIPPED_SOURCES_${version}} ${CMAKE_CURRENT_SOURCE_DIR}/documentation/index.html
    COMMENT "Packaging ${fmu_file}")
endfunction()

sr800_package(2 ${MODEL_IDENTIFIER}.fmu linux64 win64 ${GEN_DIR}/modelDescription.xml)
sr800_package(3 ${MODEL_IDENTIFIER}_fmi3.fmu x86_64-linux x86_64-windows
              ${GEN_DIR}/fmi3/modelDescription.xml)
# One target for both: the cross build, which both need, then runs once, not once per FMU.
add_custom_target(fmu ALL DEPENDS ${CMAKE_BINARY_DIR}/${MODEL_IDENTIFIER}.fmu
                                  ${CMAKE_BINARY_DIR}/${MODEL_IDENTIFIER}_fmi3.fmu)
