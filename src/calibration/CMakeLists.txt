# ropegrip_calibration: fits the estimator's config to recorded grasps with a
# reference force (issue 8 item 1, docs/calibration.md).
ropegrip_component(ropegrip_calibration
  SOURCES calibration.cpp
  DEPS ropegrip_experiment ropegrip_sensing_offline ropegrip_model_config)
