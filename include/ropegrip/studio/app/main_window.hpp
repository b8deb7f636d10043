// The main window of ropegrip studio (docs/studio.md): connect panel
// (serial ports, baud rate, the virtual gripper), grasp controls and the
// emergency stop, the live figures of the paper's Figs. 7–9 and the contact
// nodes, the state and event log, recording, replay and PNG export, and a
// status bar with the frame rate and the drop counter. The link, the model
// and the recorder do the work; this class only wires them to widgets.
#pragma once

#include <QtCore/QElapsedTimer>
#include <QtCore/QString>
#include <QtCore/QStringList>
#include <QtCore/QTimer>
#include <QtGui/QImage>
#include <QtWidgets/QMainWindow>
#include <array>
#include <memory>

#include "ropegrip/studio/app/table_source.hpp"
#include "ropegrip/studio/app/virtual_gripper.hpp"
#include "ropegrip/studio/link/link_client.hpp"
#include "ropegrip/studio/model/session_model.hpp"
#include "ropegrip/studio/plots/session_charts.hpp"
#include "ropegrip/studio/record/csv_recording.hpp"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QPlainTextEdit;
class QPushButton;
class QRadioButton;
class QSpinBox;
class QThread;

namespace ropegrip::studio::app {

class CalibrationDialog;

class LiveChartView;
class ThreadedSerialPort;

// The keyboard shortcuts, for the help dialog and docs/studio.md.
struct ShortcutInfo {
  const char* keys;
  const char* action;
};
const std::vector<ShortcutInfo>& shortcut_table();

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  model::SessionModel& model() { return model_; }
  link::LinkClient& client() { return client_; }
  VirtualGripper& virtual_gripper() { return sil_; }

  // Sources. Errors are shown in the window and the log, and returned false.
  void connect_serial(const QString& port_name, qint32 baud);
  void connect_virtual_gripper(const VirtualGripperOptions& options);
  void disconnect_link(const QString& reason = QStringLiteral("disconnected by the user"));

  // Recording and replay (the same model as the live link).
  bool start_recording(const QString& path, QString* error = nullptr);
  void stop_recording();
  bool replay_file(const QString& path, QString* error = nullptr);
  bool export_png(const QString& path, QString* error = nullptr);

  // Sensing tables for the connected gripper: built from a gripper config
  // (.toml) on a worker thread, or a blob file; checked, then uploaded.
  // tableSourceDone() tells how it went.
  void upload_tables_from(const QString& path);
  // The calibration dialog (docs/calibration.md "In the studio"), created on
  // first use with the recordings made since; its upload goes through
  // upload_tables_from().
  CalibrationDialog* open_calibration();

  void start_grasp();
  void emergency_stop();
  void set_paused(bool paused);
  void reset_zoom();
  // Redraws the figures from the model now (the refresh timer does it ~30×/s).
  void refresh_views();
  // The refresh timer's slot: redraws, then waits three times what the
  // redraw took (at least ~33 ms), so drawing never takes the UI thread
  // from the link for more than a quarter of the time.
  void refresh_and_reschedule();
  // The whole window as rendered now.
  QImage screenshot();

  QString status_text() const;  // what the status bar shows, for tests
  QString object_text() const;  // the object's stiffness as shown (as of the last status update)
  QString log_text() const;
  void set_config_description(const QString& text) { config_description_ = text; }
  // No modal message boxes (tests, --screenshot): errors go to the log only.
  void set_quiet_errors(bool quiet) { quiet_errors_ = quiet; }

 signals:
  void linkStateChanged(ropegrip::studio::link::LinkState state, const QString& message);
  // After an upload_tables_from(): prepared and handed to the link (or why not).
  void tableSourceDone(bool ok, const QString& message);

 private:
  void build_ui();
  void build_shortcuts();
  QWidget* build_connect_panel();
  QWidget* build_control_panel();
  void refresh_ports();
  void on_connect_clicked();
  void on_link_state(link::LinkState state, const QString& message);
  void on_telemetry(const protocol::Telemetry& t, quint16 sequence);
  void on_truth(const protocol::PlantTruth& t, quint16 sequence);
  void on_event(const protocol::Event& e, quint16 sequence);
  void on_emergency_result(bool confirmed, const QString& message);
  void upload_tables();
  void finish_table_upload(const TableSource& source);
  void choose_recording();
  void choose_replay();
  void choose_export();
  void show_shortcuts();
  void update_status();
  void update_controls();
  void show_readout(int figure, QPointF value);
  void append_log(const QString& line);
  void error(const QString& title, const QString& message);
  void close_serial();
  record::RecordingMetadata metadata() const;

  link::LinkClient client_;
  model::SessionModel model_;
  record::CsvRecorder recorder_;
  QElapsedTimer record_clock_;
  ThreadedSerialPort* serial_ = nullptr;
  VirtualGripper sil_;
  QString source_description_, config_description_;
  QTimer refresh_timer_, stats_timer_;
  QElapsedTimer stats_clock_;
  std::uint32_t stats_frames_ = 0;
  double frame_rate_ = 0.0;
  double redraw_ms_ = 0.0;
  bool paused_ = false;
  bool quiet_errors_ = false;  // tests and --screenshot: no modal dialogs
  protocol::GripperState last_state_ = protocol::GripperState::kIdle;
  bool have_state_ = false;

  std::array<LiveChartView*, plots::kFigureCount> views_{};
  QComboBox* port_combo_ = nullptr;
  QComboBox* baud_combo_ = nullptr;
  QLineEdit* sil_config_ = nullptr;
  QDoubleSpinBox* sil_diameter_ = nullptr;
  QSpinBox* sil_node_ = nullptr;
  QSpinBox* sil_seed_ = nullptr;
  QSpinBox* sil_every_ = nullptr;
  QWidget* sil_group_ = nullptr;
  QPushButton* connect_button_ = nullptr;
  QLabel* link_label_ = nullptr;
  QLabel* object_label_ = nullptr;
  QLabel* version_label_ = nullptr;
  QRadioButton* mode_force_ = nullptr;
  QRadioButton* mode_steps_ = nullptr;
  QDoubleSpinBox* force_limit_ = nullptr;
  QSpinBox* target_steps_ = nullptr;
  QDoubleSpinBox* speed_ = nullptr;
  QSpinBox* span_ = nullptr;
  QSpinBox* history_ = nullptr;
  QPushButton* start_button_ = nullptr;
  QPushButton* stop_button_ = nullptr;
  QPushButton* open_button_ = nullptr;
  QPushButton* clear_button_ = nullptr;
  QPushButton* upload_button_ = nullptr;
  CalibrationDialog* calibration_ = nullptr;  // owned by the window (Qt parent)
  QStringList recorded_paths_;                // this session's recordings, oldest first
  QThread* table_builder_ = nullptr;          // building a config's tables, or null
  QPushButton* estop_button_ = nullptr;
  QPushButton* record_button_ = nullptr;
  QPushButton* pause_button_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  QLabel* status_link_ = nullptr;
  QLabel* status_rate_ = nullptr;
  QLabel* status_drops_ = nullptr;
  QLabel* status_record_ = nullptr;
  QLabel* status_cursor_ = nullptr;
};

}  // namespace ropegrip::studio::app
