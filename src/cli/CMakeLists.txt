add_executable(ropegrip
  main.cpp
  model_command.cpp
  solve_command.cpp
  simulate_command.cpp
  experiment_command.cpp
  experiment_figures.cpp
  tables_command.cpp
  calibrate_command.cpp
  finger_svg.cpp
  output_file.cpp)
target_link_libraries(ropegrip PRIVATE
  ropegrip_model_sensing_map ropegrip_twin_gripper ropegrip_experiment ropegrip_calibration
  ropegrip_sensing_offline ropegrip_studio_charts CLI11::CLI11 nlohmann_json::nlohmann_json
  ropegrip_warnings ropegrip_sanitizers)
