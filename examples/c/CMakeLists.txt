# examples/c: C programs using generated solvers, each built (and registered as a test) only
# when its model was generated. Included by the top-level CMakeLists.txt.

# solve_pendulum4.c: needs generated/pendulum4 in the absolute formulation (the default of
# examples/pendulum4.yaml), since it converts joint angles to link world angles itself.
set(_pendulum4_formulation "")
if(TARGET pendulum4)
  get_target_property(_pendulum4_dir pendulum4 SOURCE_DIR)
  file(READ "${_pendulum4_dir}/layout.json" _pendulum4_layout)
  string(REGEX MATCH "\"formulation\": *\"([a-z]+)\"" _match "${_pendulum4_layout}")
  set(_pendulum4_formulation "${CMAKE_MATCH_1}")
endif()

if(_pendulum4_formulation STREQUAL "absolute")
  find_package(Threads REQUIRED)
  # The same program twice: against the shared and against the static library.
  foreach(_library pendulum4 pendulum4_static)
    string(REPLACE "pendulum4" "solve_pendulum4" _exe "${_library}")
    add_executable(${_exe} solve_pendulum4.c)
    target_link_libraries(${_exe} PRIVATE ${_library} Threads::Threads m)
    set_target_properties(${_exe} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
    absgen_warnings(${_exe})
    add_test(NAME ${_exe} COMMAND ${_exe})
    set_tests_properties(${_exe} PROPERTIES TIMEOUT 120)
  endforeach()
elseif(TARGET pendulum4)
  message(STATUS "absgen: skipping examples/c/solve_pendulum4.c: it expects pendulum4 in the absolute "
                 "formulation, ${_pendulum4_dir} is '${_pendulum4_formulation}' "
                 "(rebuild with `absgen build examples/pendulum4.yaml`)")
else()
  message(STATUS "absgen: pendulum4 not generated, skipping examples/c/solve_pendulum4.c "
                 "(run `absgen build examples/pendulum4.yaml` first)")
endif()
