# The STM32F103 port's drivers against a fake register map (fake_chip.*:
# the register blocks plus a model that answers the drivers' waits).
ropegrip_test(stm32f103_port_test
  SOURCES fake_chip.cpp clock_test.cpp usart_test.cpp step_timer_test.cpp
          adc_iwdg_micros_test.cpp flash_test.cpp port_hal_test.cpp
  DEPS ropegrip_stm32f103_drivers ropegrip_firmware_core ropegrip_protocol)
