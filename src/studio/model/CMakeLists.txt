# ropegrip_studio_model: the session's series, bounded in memory (Qt-free).
ropegrip_component(ropegrip_studio_model
  SOURCES session_model.cpp
  DEPS ropegrip_protocol ropegrip_sensing)
