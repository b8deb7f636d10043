# ropegrip_sensing_offline: builds the sensing tables from a gripper config
# with the finger model and the nominal twin (docs/sensing.md §2).
ropegrip_component(ropegrip_sensing_offline
  SOURCES table_generator.cpp
  DEPS ropegrip_sensing ropegrip_model_sensing_map
  PRIVATE_DEPS ropegrip_twin_gripper)
