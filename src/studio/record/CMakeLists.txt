# ropegrip_studio_record: sessions to CSV and back (Qt-free).
ropegrip_component(ropegrip_studio_record
  SOURCES csv_recording.cpp
  DEPS ropegrip_studio_model ropegrip_protocol)
