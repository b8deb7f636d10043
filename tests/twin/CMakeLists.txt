set(twin_deps ropegrip_twin_frame ropegrip_model_sensing_map)
set(support ${PROJECT_SOURCE_DIR}/tests/support)

ropegrip_test(corotational_frame_test SOURCES corotational_frame_test.cpp DEPS ${twin_deps})
ropegrip_test(small_angles_test SOURCES small_angles_test.cpp DEPS ${twin_deps})
target_include_directories(corotational_frame_test PRIVATE ${support})

# The allocation counter interposes malloc, which the sanitizers own.
if(ROPEGRIP_SANITIZE)
  ropegrip_test(newton_solver_test SOURCES newton_solver_test.cpp DEPS ${twin_deps})
  target_compile_definitions(newton_solver_test PRIVATE ROPEGRIP_NO_ALLOCATION_COUNTER)
else()
  ropegrip_test(newton_solver_test
    SOURCES newton_solver_test.cpp ${support}/allocation_counter.cpp DEPS ${twin_deps})
endif()
target_include_directories(newton_solver_test PRIVATE ${support})

set(gripper_deps ropegrip_twin_gripper)
ropegrip_test(sensors_test SOURCES sensors_test.cpp DEPS ${gripper_deps})
ropegrip_test(force_terms_test SOURCES force_terms_test.cpp DEPS ${gripper_deps})
target_include_directories(force_terms_test PRIVATE ${support})
ropegrip_test(gripper_twin_test SOURCES gripper_twin_test.cpp DEPS ${gripper_deps})
ropegrip_test(calculix_nonlinear_test SOURCES calculix_nonlinear_test.cpp DEPS ropegrip_twin_gripper nlohmann_json::nlohmann_json)

# A thread that cannot start: pthread_create interposed in the test binary
# (the sanitizers own pthread_create, as they own malloc above).
if(NOT ROPEGRIP_SANITIZE)
  ropegrip_test(thread_start_test
    SOURCES thread_start_test.cpp ${support}/thread_start_fault.cpp DEPS ${gripper_deps})
  target_include_directories(thread_start_test PRIVATE ${support})
  target_link_libraries(thread_start_test PRIVATE ${CMAKE_DL_LIBS})
endif()
