# The digital twin (DESIGN.md §2.3). ropegrip_twin_frame: the co-rotational
# finger and its Newton–Raphson static solver (docs/twin.md).
ropegrip_component(ropegrip_twin_frame
  SOURCES corotational_frame.cpp newton_solver.cpp
  DEPS ropegrip_model_fem Eigen3::Eigen)

find_package(Threads REQUIRED)

# ropegrip_twin_gripper: contact, rope tension, drive train, sensors and the
# whole three-finger grasp.
ropegrip_component(ropegrip_twin_gripper
  SOURCES contact.cpp rope_tension.cpp sensors.cpp gripper_twin.cpp
  DEPS ropegrip_twin_frame ropegrip_model_sensing_map Threads::Threads)
