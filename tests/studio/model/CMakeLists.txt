find_package(Qt6 6.2 COMPONENTS Core REQUIRED)

# Qt Core only for the shared test helpers (fake_device.hpp); the model is Qt-free.
ropegrip_studio_test(studio_session_model_test SOURCES session_model_test.cpp
  DEPS ropegrip_studio_model Qt6::Core)
