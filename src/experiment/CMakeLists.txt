# ropegrip_experiment: the paper's grasp experiment on the twin, scored for
# both sensing methods (DESIGN.md §7, docs/sensing.md §6).
ropegrip_component(ropegrip_experiment
  SOURCES experiment.cpp
  DEPS ropegrip_sensing ropegrip_sensing_offline ropegrip_twin_gripper)
