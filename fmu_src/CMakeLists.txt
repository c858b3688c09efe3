# Builds ScaraSR800.fmu (FMI 2.0, model exchange and co-simulation) from these sources.
cmake_minimum_required(VERSION 3.20)
project(ScaraSR800 C)

set(MODEL_IDENTIFIER ScaraSR800)
set(VARIABLES_SOURCE "${CMAKE_CURRENT_SOURCE_DIR}/../scara_cosim/plant_variables.toml"
    CACHE FILEPATH "The one source of the FMU's variables")
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(MODEL_SOURCES model/sr800_physics.c model/sr800_integrator.c)
set(MODEL_HEADERS model/sr800_physics.h model/sr800_integrator.h)
# Version-neutral instance layer, then the thin FMI 2.0 entry points over it.
set(FMI_SOURCES fmi/sr800_instance.c fmi/sr800_values.c fmi/sr800_cosimulation.c
    fmi/sr800_modelexchange.c fmi/fmi2_functions.c)
set(FMI_HEADERS fmi/fmi2_api.h fmi/sr800_instance.h)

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

add_library(${MODEL_IDENTIFIER} SHARED ${MODEL_SOURCES} ${FMI_SOURCES}
            ${GEN_DIR}/sr800_variables.c)
set_target_properties(${MODEL_IDENTIFIER} PROPERTIES
  PREFIX ""
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF
  C_VISIBILITY_PRESET hidden)
target_include_directories(${MODEL_IDENTIFIER} PRIVATE model fmi ${GEN_DIR})
target_compile_options(${MODEL_IDENTIFIER} PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_options(${MODEL_IDENTIFIER} PRIVATE -Wl,--no-undefined)
target_link_libraries(${MODEL_IDENTIFIER} PRIVATE m)

# Stage the FMU's folder layout, then zip it.
set(STAGE "${CMAKE_BINARY_DIR}/fmu")
set(FMU_FILE "${CMAKE_BINARY_DIR}/${MODEL_IDENTIFIER}.fmu")
set(SHIPPED_SOURCES)
foreach(src IN LISTS MODEL_SOURCES MODEL_HEADERS FMI_SOURCES FMI_HEADERS)
  list(APPEND SHIPPED_SOURCES "${CMAKE_CURRENT_SOURCE_DIR}/${src}")
endforeach()
list(APPEND SHIPPED_SOURCES ${GEN_DIR}/sr800_variables.h ${GEN_DIR}/sr800_variables.c)
add_custom_command(
  OUTPUT ${FMU_FILE}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${STAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${STAGE}/binaries/linux64 ${STAGE}/sources
          ${STAGE}/documentation
  COMMAND ${CMAKE_COMMAND} -E copy ${GEN_DIR}/modelDescription.xml ${STAGE}/
  COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:${MODEL_IDENTIFIER}> ${STAGE}/binaries/linux64/
  COMMAND ${CMAKE_COMMAND} -E copy ${SHIPPED_SOURCES} ${STAGE}/sources/
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_CURRENT_SOURCE_DIR}/documentation
          ${STAGE}/documentation
  COMMAND ${CMAKE_COMMAND} -E rm -f ${FMU_FILE}
  COMMAND ${CMAKE_COMMAND} -E chdir ${STAGE} ${CMAKE_COMMAND} -E tar cf ${FMU_FILE} --format=zip
          modelDescription.xml binaries sources documentation
  DEPENDS ${MODEL_IDENTIFIER} ${GENERATED} ${SHIPPED_SOURCES}
          ${CMAKE_CURRENT_SOURCE_DIR}/documentation/index.html
  COMMENT "Packaging ${FMU_FILE}")
add_custom_target(fmu ALL DEPENDS ${FMU_FILE})
