#include "ropegrip/studio/app/main_window.hpp"

#include <QtCore/QDateTime>
#include <QtCore/QFile>
#include <QtCore/QFileInfo>
#include <QtCore/QThread>
#include <QtGui/QKeySequence>
#include <QtGui/QShortcut>
#include <QtSerialPort/QSerialPortInfo>
#include <QtWidgets/QApplication>
#include <QtWidgets/QButtonGroup>
#include <QtWidgets/QComboBox>
#include <QtWidgets/QDoubleSpinBox>
#include <QtWidgets/QFileDialog>
#include <QtWidgets/QFormLayout>
#include <QtWidgets/QGridLayout>
#include <QtWidgets/QGroupBox>
#include <QtWidgets/QHBoxLayout>
#include <QtWidgets/QLabel>
#include <QtWidgets/QLineEdit>
#include <QtWidgets/QMessageBox>
#include <QtWidgets/QPlainTextEdit>
#include <QtWidgets/QPushButton>
#include <QtWidgets/QRadioButton>
#include <QtWidgets/QScrollArea>
#include <QtWidgets/QSpinBox>
#include <QtWidgets/QSplitter>
#include <QtWidgets/QStatusBar>
#include <QtWidgets/QToolButton>
#include <QtWidgets/QVBoxLayout>
#include <algorithm>
#include <cmath>

#include "ropegrip/studio/app/calibration_dialog.hpp"
#include "ropegrip/studio/app/live_chart_view.hpp"
#include "ropegrip/studio/app/table_source.hpp"
#include "ropegrip/studio/app/threaded_serial_port.hpp"

namespace ropegrip::studio::app {
namespace p = ropegrip::protocol;
using link::LinkState;

namespace {

constexpr int kRefreshMs = 33;  // ~30 redraws a second
const QString kVirtualEntry = QStringLiteral("virtual");

QString fmt(double v, int decimals = 3) {
  return std::isfinite(v) ? QString::number(v, 'f', decimals) : QStringLiteral("–");
}

}  // namespace

const std::vector<ShortcutInfo>& shortcut_table() {
  static const std::vector<ShortcutInfo> table = {
      {"Esc, Space", "EMERGENCY STOP: stop now (resent until the device confirms)"},
      {"Ctrl+G", "start the grasp (mode, force limit or step target, speed as set)"},
      {"Ctrl+T", "stop (decelerate and hold)"},
      {"Ctrl+Shift+O", "open the gripper"},
      {"Ctrl+Shift+F", "clear a fault"},
      {"Ctrl+U",
       "upload sensing tables: built from a gripper config (.toml), or a blob from `ropegrip "
       "tables --blob F`"},
      {"Ctrl+K", "connect / disconnect"},
      {"Ctrl+R", "start / stop recording to CSV"},
      {"Ctrl+O", "open a recorded CSV and replay it"},
      {"Ctrl+E", "export the figures as PNG"},
      {"P", "pause / resume the live views (data keeps coming and recording)"},
      {"Ctrl+0", "reset the zoom of every figure"},
      {"mouse: drag / wheel / right click / double click",
       "zoom to a rectangle / zoom in and out / zoom out / reset that figure"},
      {"F1", "this list"},
      {"Ctrl+Q", "quit"},
  };
  return table;
}

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  setWindowTitle(QStringLiteral("ropegrip studio"));
  build_ui();
  build_shortcuts();

  link::LinkReader& reader = client_.reader();
  connect(&reader, &link::LinkReader::telemetryReceived, this, &MainWindow::on_telemetry);
  connect(&reader, &link::LinkReader::plantTruthReceived, this, &MainWindow::on_truth);
  connect(&reader, &link::LinkReader::eventReceived, this, &MainWindow::on_event);
  connect(&reader, &link::LinkReader::paramValueReceived, this, [this](quint16 id, float v) {
    append_log(QStringLiteral("parameter %1 = %2").arg(id).arg(static_cast<double>(v)));
  });
  connect(&client_, &link::LinkClient::stateChanged, this, &MainWindow::on_link_state);
  connect(&client_, &link::LinkClient::logMessage, this, &MainWindow::append_log);
  connect(&client_, &link::LinkClient::emergencyStopFinished, this,
          &MainWindow::on_emergency_result);
  connect(&client_, &link::LinkClient::tableUploadProgress, this,
          [this](qint64 sent, qint64 total) {
            statusBar()->showMessage(
                QStringLiteral("uploading tables: %1 / %2 bytes").arg(sent).arg(total), 2000);
          });
  connect(&client_, &link::LinkClient::tableUploadFinished, this,
          [this](bool ok, const QString& message) {
            if (!ok) error(QStringLiteral("Table upload"), message);
            update_controls();
          });
  connect(&client_, &link::LinkClient::commandFinished, this,
          [this](quint16, link::CommandKind kind, bool ok, const QString& message) {
            if (!ok && kind != link::CommandKind::kTableChunk &&
                kind != link::CommandKind::kTableCommit)
              statusBar()->showMessage(message, 5000);
          });

  connect(&sil_, &VirtualGripper::logLine, this,
          [this](const QString& line) { append_log(QStringLiteral("[sil] ") + line); });
  connect(&sil_, &VirtualGripper::failed, this, [this](const QString& message) {
    close_serial();
    client_.close_link(message);
    error(QStringLiteral("Virtual gripper"), message);
  });
  connect(&sil_, &VirtualGripper::exited, this, [this](const QString& message) {
    append_log(message);
    if (client_.state() == LinkState::kConnected || client_.state() == LinkState::kHandshaking) {
      client_.device_lost(message);
    }
    close_serial();
  });
  connect(&sil_, &VirtualGripper::ready, this, [this](const QString& pty) {
    append_log(QStringLiteral("virtual gripper on %1").arg(pty));
    source_description_ = QStringLiteral("virtual gripper: %1").arg(sil_.command_line());
    connect_serial(pty, 921600);
    source_description_ = QStringLiteral("virtual gripper: %1").arg(sil_.command_line());
  });

  refresh_timer_.setSingleShot(true);
  connect(&refresh_timer_, &QTimer::timeout, this, &MainWindow::refresh_and_reschedule);
  refresh_timer_.start(kRefreshMs);
  stats_timer_.setInterval(1000);
  connect(&stats_timer_, &QTimer::timeout, this, &MainWindow::update_status);
  stats_timer_.start();
  stats_clock_.start();
  update_controls();
  update_status();
}

MainWindow::~MainWindow() {
  if (table_builder_ != nullptr) table_builder_->wait();  // its result is queued to this window
  if (recorder_.is_open()) {
    try {
      recorder_.close();
    } catch (const record::RecordingError&) {
      // Nothing left to tell at exit; the file holds what was written.
    }
  }
  client_.close_link(QStringLiteral("the studio closed"));
  close_serial();
}

void MainWindow::build_ui() {
  auto* central = new QWidget;
  auto* layout = new QHBoxLayout(central);

  auto* side = new QWidget;
  auto* side_layout = new QVBoxLayout(side);
  side_layout->addWidget(build_connect_panel());
  side_layout->addWidget(build_control_panel());
  side_layout->addStretch(1);
  auto* scroll = new QScrollArea;
  scroll->setWidget(side);
  scroll->setWidgetResizable(true);
  scroll->setMinimumWidth(300);
  scroll->setMaximumWidth(380);

  auto* figures = new QWidget;
  auto* grid = new QGridLayout(figures);
  grid->setContentsMargins(0, 0, 0, 0);
  for (int k = 0; k < plots::kFigureCount; ++k) {
    auto* view = new LiveChartView(plots::figure_chart(model_, static_cast<plots::Figure>(k)));
    views_[static_cast<std::size_t>(k)] = view;
    grid->addWidget(view, k / 3, k % 3);
    connect(view, &LiveChartView::hovered, this, [this, k](QPointF v) { show_readout(k, v); });
    connect(view, &LiveChartView::zoomChanged, this, [this] { refresh_views(); });
  }
  log_ = new QPlainTextEdit;
  log_->setReadOnly(true);
  log_->setMaximumBlockCount(5000);
  log_->setPlaceholderText(QStringLiteral("state changes, events, link messages"));
  auto* splitter = new QSplitter(Qt::Vertical);
  splitter->addWidget(figures);
  splitter->addWidget(log_);
  splitter->setStretchFactor(0, 5);
  splitter->setStretchFactor(1, 1);

  layout->addWidget(scroll);
  layout->addWidget(splitter, 1);
  setCentralWidget(central);

  status_link_ = new QLabel;
  status_rate_ = new QLabel;
  status_drops_ = new QLabel;
  status_record_ = new QLabel;
  status_cursor_ = new QLabel;
  status_cursor_->setMinimumWidth(320);
  statusBar()->addPermanentWidget(status_cursor_);
  statusBar()->addPermanentWidget(status_link_);
  statusBar()->addPermanentWidget(status_rate_);
  statusBar()->addPermanentWidget(status_drops_);
  statusBar()->addPermanentWidget(status_record_);
  resize(1600, 950);
}

QWidget* MainWindow::build_connect_panel() {
  auto* box = new QGroupBox(QStringLiteral("Connection"));
  auto* form = new QFormLayout(box);
  port_combo_ = new QComboBox;
  port_combo_->setMinimumContentsLength(18);
  auto* refresh = new QToolButton;
  refresh->setText(QStringLiteral("↻"));
  refresh->setToolTip(QStringLiteral("list the serial ports again"));
  connect(refresh, &QToolButton::clicked, this, &MainWindow::refresh_ports);
  auto* port_row = new QHBoxLayout;
  port_row->addWidget(port_combo_, 1);
  port_row->addWidget(refresh);
  form->addRow(QStringLiteral("Port"), port_row);
  baud_combo_ = new QComboBox;
  for (int baud : {921600, 460800, 230400, 115200, 1000000, 2000000})
    baud_combo_->addItem(QString::number(baud), baud);
  form->addRow(QStringLiteral("Baud rate"), baud_combo_);

  sil_group_ = new QWidget;
  auto* sil_form = new QFormLayout(sil_group_);
  sil_form->setContentsMargins(0, 0, 0, 0);
  sil_config_ = new QLineEdit;
  sil_config_->setPlaceholderText(QStringLiteral("built-in paper preset"));
  auto* browse = new QToolButton;
  browse->setText(QStringLiteral("…"));
  connect(browse, &QToolButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, QStringLiteral("Gripper config"), {},
                                                   QStringLiteral("TOML (*.toml);;All files (*)"));
    if (!f.isEmpty()) sil_config_->setText(f);
  });
  auto* config_row = new QHBoxLayout;
  config_row->addWidget(sil_config_, 1);
  config_row->addWidget(browse);
  sil_form->addRow(QStringLiteral("Config"), config_row);
  sil_diameter_ = new QDoubleSpinBox;
  sil_diameter_->setRange(20.0, 300.0);
  sil_diameter_->setValue(90.0);
  sil_diameter_->setSuffix(QStringLiteral(" mm"));
  sil_form->addRow(QStringLiteral("Object Ø"), sil_diameter_);
  sil_node_ = new QSpinBox;
  sil_node_->setRange(10, 16);
  sil_node_->setValue(13);
  sil_form->addRow(QStringLiteral("First contact node"), sil_node_);
  sil_seed_ = new QSpinBox;
  sil_seed_->setRange(0, 1000000);
  sil_seed_->setValue(1);
  sil_form->addRow(QStringLiteral("Seed"), sil_seed_);
  sil_every_ = new QSpinBox;
  sil_every_->setRange(1, 1000);
  sil_every_->setValue(10);
  sil_every_->setSuffix(QStringLiteral(" ticks"));
  sil_every_->setToolTip(QStringLiteral("telemetry period in 1 ms control ticks (1 = 1 kHz)"));
  sil_form->addRow(QStringLiteral("Telemetry every"), sil_every_);
  form->addRow(sil_group_);

  connect_button_ = new QPushButton(QStringLiteral("Connect"));
  connect(connect_button_, &QPushButton::clicked, this, &MainWindow::on_connect_clicked);
  form->addRow(connect_button_);
  link_label_ = new QLabel(QStringLiteral("not connected"));
  link_label_->setWordWrap(true);
  form->addRow(QStringLiteral("State"), link_label_);
  version_label_ = new QLabel(QStringLiteral("–"));
  version_label_->setWordWrap(true);
  form->addRow(QStringLiteral("Firmware"), version_label_);
  object_label_ = new QLabel(QStringLiteral("–"));
  object_label_->setToolTip(
      QStringLiteral("the object's contact stiffness, from the fingers' estimates once the grasp "
                     "holds still (docs/sensing.md §7)"));
  form->addRow(QStringLiteral("Object"), object_label_);

  connect(port_combo_, &QComboBox::currentIndexChanged, this, [this] {
    const bool virt = port_combo_->currentData().toString() == kVirtualEntry;
    sil_group_->setVisible(virt);
    baud_combo_->setEnabled(!virt);
  });
  refresh_ports();
  return box;
}

void MainWindow::refresh_ports() {
  const QString previous = port_combo_->currentData().toString();
  port_combo_->clear();
  port_combo_->addItem(QStringLiteral("Virtual gripper (ropegrip-sil)"), kVirtualEntry);
  for (const QSerialPortInfo& info : QSerialPortInfo::availablePorts()) {
    QString text = info.portName();
    QStringList details;
    if (!info.description().isEmpty()) details << info.description();
    if (!info.manufacturer().isEmpty()) details << info.manufacturer();
    if (!details.isEmpty()) text += QStringLiteral(" — ") + details.join(QStringLiteral(", "));
    port_combo_->addItem(text, info.systemLocation());
    port_combo_->setItemData(port_combo_->count() - 1,
                             QStringLiteral("%1\nserial number: %2\nUSB id: %3:%4")
                                 .arg(info.systemLocation(), info.serialNumber())
                                 .arg(info.vendorIdentifier(), 4, 16, QLatin1Char('0'))
                                 .arg(info.productIdentifier(), 4, 16, QLatin1Char('0')),
                             Qt::ToolTipRole);
  }
  const int again = port_combo_->findData(previous);
  port_combo_->setCurrentIndex(again >= 0 ? again : (port_combo_->count() > 1 ? 1 : 0));
  sil_group_->setVisible(port_combo_->currentData().toString() == kVirtualEntry);
}

QWidget* MainWindow::build_control_panel() {
  auto* box = new QGroupBox(QStringLiteral("Grasp"));
  auto* v = new QVBoxLayout(box);

  estop_button_ = new QPushButton(QStringLiteral("EMERGENCY STOP  (Esc / Space)"));
  estop_button_->setMinimumHeight(56);
  estop_button_->setStyleSheet(QStringLiteral(
      "QPushButton { background: #c62828; color: white; font-weight: bold; font-size: 14px; "
      "border-radius: 6px; } QPushButton:pressed { background: #8e0000; }"));
  estop_button_->setFocusPolicy(Qt::NoFocus);
  connect(estop_button_, &QPushButton::clicked, this, &MainWindow::emergency_stop);
  v->addWidget(estop_button_);

  auto* form = new QFormLayout;
  mode_force_ = new QRadioButton(QStringLiteral("to force limit"));
  mode_steps_ = new QRadioButton(QStringLiteral("to step target"));
  mode_force_->setChecked(true);
  auto* modes = new QButtonGroup(box);
  modes->addButton(mode_force_);
  modes->addButton(mode_steps_);
  auto* mode_row = new QHBoxLayout;
  mode_row->addWidget(mode_force_);
  mode_row->addWidget(mode_steps_);
  form->addRow(QStringLiteral("Mode"), mode_row);
  force_limit_ = new QDoubleSpinBox;
  force_limit_->setRange(0.1, 50.0);
  force_limit_->setValue(10.0);
  force_limit_->setSuffix(QStringLiteral(" N"));
  force_limit_->setToolTip(QStringLiteral("mean model-method force of the fingers in contact"));
  form->addRow(QStringLiteral("Force limit"), force_limit_);
  target_steps_ = new QSpinBox;
  target_steps_->setRange(-1000000, 1000000);
  target_steps_->setValue(12800);
  target_steps_->setSuffix(QStringLiteral(" µsteps"));
  form->addRow(QStringLiteral("Step target"), target_steps_);
  speed_ = new QDoubleSpinBox;
  speed_->setRange(0.1, 50.0);
  speed_->setValue(5.0);
  speed_->setSuffix(QStringLiteral(" mm/s"));
  form->addRow(QStringLiteral("Sleeve speed"), speed_);
  v->addLayout(form);

  auto* buttons = new QGridLayout;
  start_button_ = new QPushButton(QStringLiteral("Start grasp"));
  stop_button_ = new QPushButton(QStringLiteral("Stop"));
  open_button_ = new QPushButton(QStringLiteral("Open"));
  clear_button_ = new QPushButton(QStringLiteral("Clear fault"));
  upload_button_ = new QPushButton(QStringLiteral("Upload tables…"));
  auto* calibrate_button = new QPushButton(QStringLiteral("Calibrate…"));
  calibrate_button->setToolTip(
      QStringLiteral("fit the TPU modulus on recorded calibration grasps, save the config, "
                     "upload its tables"));
  buttons->addWidget(start_button_, 0, 0);
  buttons->addWidget(stop_button_, 0, 1);
  buttons->addWidget(open_button_, 1, 0);
  buttons->addWidget(clear_button_, 1, 1);
  buttons->addWidget(upload_button_, 2, 0, 1, 2);
  buttons->addWidget(calibrate_button, 3, 0, 1, 2);
  v->addLayout(buttons);
  connect(start_button_, &QPushButton::clicked, this, &MainWindow::start_grasp);
  connect(stop_button_, &QPushButton::clicked, this, [this] {
    if (!client_.stop()) error(QStringLiteral("Stop"), client_.last_error());
  });
  connect(open_button_, &QPushButton::clicked, this, [this] {
    if (!client_.open_gripper()) error(QStringLiteral("Open"), client_.last_error());
  });
  connect(clear_button_, &QPushButton::clicked, this, [this] {
    if (!client_.clear_fault()) error(QStringLiteral("Clear fault"), client_.last_error());
  });
  connect(upload_button_, &QPushButton::clicked, this, &MainWindow::upload_tables);
  connect(calibrate_button, &QPushButton::clicked, this, [this] {
    CalibrationDialog* d = open_calibration();
    d->show();
    d->raise();
  });

  auto* data_box = new QGroupBox(QStringLiteral("Data"));
  auto* dv = new QGridLayout(data_box);
  record_button_ = new QPushButton(QStringLiteral("Record…"));
  record_button_->setCheckable(true);
  auto* replay = new QPushButton(QStringLiteral("Open recording…"));
  auto* png = new QPushButton(QStringLiteral("Export PNG…"));
  pause_button_ = new QPushButton(QStringLiteral("Pause"));
  pause_button_->setCheckable(true);
  auto* zoom = new QPushButton(QStringLiteral("Reset zoom"));
  auto* help = new QPushButton(QStringLiteral("Shortcuts (F1)"));
  dv->addWidget(record_button_, 0, 0);
  dv->addWidget(replay, 0, 1);
  dv->addWidget(png, 1, 0);
  dv->addWidget(pause_button_, 1, 1);
  dv->addWidget(zoom, 2, 0);
  dv->addWidget(help, 2, 1);
  auto* view_form = new QFormLayout;
  span_ = new QSpinBox;
  span_->setRange(1, 3600);
  span_->setValue(20);
  span_->setSuffix(QStringLiteral(" s"));
  view_form->addRow(QStringLiteral("Show the last"), span_);
  history_ = new QSpinBox;
  history_->setRange(5, 3600);
  history_->setValue(static_cast<int>(model_.options().window_s));
  history_->setSuffix(QStringLiteral(" s"));
  history_->setToolTip(
      QStringLiteral("samples older than this are dropped from memory (the "
                     "recording keeps everything)"));
  view_form->addRow(QStringLiteral("Keep in memory"), history_);
  dv->addLayout(view_form, 3, 0, 1, 2);
  connect(history_, &QSpinBox::valueChanged, this, [this](int s) {
    model::ModelOptions o = model_.options();
    o.window_s = s;
    model_.set_options(o);
  });
  connect(record_button_, &QPushButton::clicked, this, [this](bool on) {
    if (on) {
      choose_recording();
    } else {
      stop_recording();
    }
  });
  connect(replay, &QPushButton::clicked, this, &MainWindow::choose_replay);
  connect(png, &QPushButton::clicked, this, &MainWindow::choose_export);
  connect(pause_button_, &QPushButton::clicked, this, [this](bool on) { set_paused(on); });
  connect(zoom, &QPushButton::clicked, this, &MainWindow::reset_zoom);
  connect(help, &QPushButton::clicked, this, &MainWindow::show_shortcuts);

  auto* panel = new QWidget;
  auto* pv = new QVBoxLayout(panel);
  pv->setContentsMargins(0, 0, 0, 0);
  pv->addWidget(box);
  pv->addWidget(data_box);
  return panel;
}

void MainWindow::build_shortcuts() {
  // Application-wide: the emergency stop works whatever has the focus.
  for (const QKeySequence& keys : {QKeySequence(Qt::Key_Escape), QKeySequence(Qt::Key_Space)}) {
    auto* s = new QShortcut(keys, this);
    s->setContext(Qt::ApplicationShortcut);
    connect(s, &QShortcut::activated, this, &MainWindow::emergency_stop);
  }
  auto add = [this](QKeySequence keys, auto slot) {
    auto* s = new QShortcut(keys, this);
    s->setContext(Qt::ApplicationShortcut);
    connect(s, &QShortcut::activated, this, slot);
  };
  add(QKeySequence(Qt::CTRL | Qt::Key_G), [this] { start_grasp(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_T), [this] { stop_button_->click(); });
  add(QKeySequence(Qt::CTRL | Qt::SHIFT | Qt::Key_O), [this] { open_button_->click(); });
  add(QKeySequence(Qt::CTRL | Qt::SHIFT | Qt::Key_F), [this] { clear_button_->click(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_U), [this] { upload_tables(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_K), [this] { on_connect_clicked(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_R), [this] { record_button_->click(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_O), [this] { choose_replay(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_E), [this] { choose_export(); });
  add(QKeySequence(Qt::Key_P), [this] { pause_button_->click(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_0), [this] { reset_zoom(); });
  add(QKeySequence(Qt::Key_F1), [this] { show_shortcuts(); });
  add(QKeySequence(Qt::CTRL | Qt::Key_Q), [this] { close(); });
}

void MainWindow::show_shortcuts() {
  QString html = QStringLiteral("<table cellpadding=3>");
  for (const ShortcutInfo& s : shortcut_table()) {
    html += QStringLiteral("<tr><td><b>%1</b></td><td>%2</td></tr>")
                .arg(QString::fromUtf8(s.keys).toHtmlEscaped(),
                     QString::fromUtf8(s.action).toHtmlEscaped());
  }
  html += QStringLiteral("</table>");
  if (quiet_errors_) {
    append_log(QStringLiteral("shortcuts: see docs/studio.md"));
    return;
  }
  QMessageBox::information(this, QStringLiteral("Keyboard shortcuts"), html);
}

void MainWindow::error(const QString& title, const QString& message) {
  append_log(QStringLiteral("%1: %2").arg(title, message));
  statusBar()->showMessage(message, 8000);
  if (!quiet_errors_) QMessageBox::warning(this, title, message);
}

void MainWindow::append_log(const QString& line) {
  log_->appendPlainText(QDateTime::currentDateTime().toString(QStringLiteral("HH:mm:ss.zzz  ")) +
                        line);
}

QString MainWindow::log_text() const {
  return log_->toPlainText();
}

void MainWindow::on_connect_clicked() {
  if (client_.state() == LinkState::kConnected || client_.state() == LinkState::kHandshaking ||
      sil_.running()) {
    disconnect_link();
    return;
  }
  const QString entry = port_combo_->currentData().toString();
  if (entry == kVirtualEntry) {
    VirtualGripperOptions o;
    o.config_path = sil_config_->text().trimmed();
    o.diameter_mm = sil_diameter_->value();
    o.contact_node = sil_node_->value();
    o.seed = sil_seed_->value();
    o.telemetry_every = sil_every_->value();
    connect_virtual_gripper(o);
  } else if (entry.isEmpty()) {
    error(QStringLiteral("Connect"), QStringLiteral("no serial port chosen"));
  } else {
    source_description_.clear();
    connect_serial(entry, baud_combo_->currentData().toInt());
  }
}

void MainWindow::close_serial() {
  if (!serial_) return;
  serial_->disconnect(this);
  if (serial_->isOpen()) serial_->close();
  serial_->deleteLater();
  serial_ = nullptr;
}

void MainWindow::connect_serial(const QString& port_name, qint32 baud) {
  client_.close_link(QStringLiteral("reconnecting"));
  close_serial();
  serial_ = new ThreadedSerialPort(this);
  QString detail;
  QSerialPort::SerialPortError code = QSerialPort::NoError;
  if (!serial_->open_port(port_name, baud, &detail, &code)) {
    QString why;
    switch (code) {
      case QSerialPort::PermissionError:
        why = QStringLiteral(
            "the port is busy (another program has it open) or you may not use it "
            "(on Linux: join the dialout group)");
        break;
      case QSerialPort::DeviceNotFoundError:
        why = QStringLiteral("no such port (unplugged?)");
        break;
      default:
        why = detail;
        break;
    }
    const QString message = QStringLiteral("cannot open %1: %2 (%3)").arg(port_name, why, detail);
    close_serial();
    if (sil_.running()) sil_.stop();
    client_.close_link(message);
    error(QStringLiteral("Connect"), message);
    return;
  }
  if (source_description_.isEmpty() || !source_description_.startsWith(QStringLiteral("virtual")))
    source_description_ = QStringLiteral("serial %1 @ %2 baud").arg(port_name).arg(baud);
  connect(serial_, &ThreadedSerialPort::portError, this,
          [this, port_name](QSerialPort::SerialPortError e, const QString& detail_now) {
            const QString message =
                e == QSerialPort::ResourceError
                    ? QStringLiteral(
                          "the port %1 vanished (unplugged, or the virtual gripper "
                          "ended): %2")
                          .arg(port_name, detail_now)
                    : QStringLiteral("serial port %1: %2").arg(port_name, detail_now);
            client_.device_lost(message);
            QTimer::singleShot(0, this, [this] { close_serial(); });
          });
  model_.clear();
  have_state_ = false;
  client_.open_link(serial_);
}

void MainWindow::connect_virtual_gripper(const VirtualGripperOptions& options) {
  client_.close_link(QStringLiteral("reconnecting"));
  close_serial();
  config_description_ = options.config_path.isEmpty()
                            ? QStringLiteral("built-in preset paper (ropegrip-sil default)")
                            : options.config_path;
  source_description_ = QStringLiteral("virtual gripper");
  port_combo_->setCurrentIndex(port_combo_->findData(kVirtualEntry));
  sil_config_->setText(options.config_path);
  sil_diameter_->setValue(options.diameter_mm);
  sil_node_->setValue(options.contact_node);
  sil_seed_->setValue(options.seed);
  sil_every_->setValue(options.telemetry_every);
  link_label_->setText(QStringLiteral("starting the virtual gripper…"));
  sil_.start(options);
  update_controls();
}

void MainWindow::disconnect_link(const QString& reason) {
  client_.close_link(reason);
  close_serial();
  if (sil_.running()) sil_.stop();
  update_controls();
}

void MainWindow::on_link_state(LinkState state, const QString& message) {
  link_label_->setText(QStringLiteral("%1: %2").arg(link::describe_link_state(state), message));
  QString colour = QStringLiteral("#555");
  if (state == LinkState::kConnected) colour = QStringLiteral("#1b5e20");
  if (state == LinkState::kRefused || state == LinkState::kLost) colour = QStringLiteral("#b71c1c");
  link_label_->setStyleSheet(QStringLiteral("color: %1").arg(colour));
  if (state == LinkState::kConnected) {
    version_label_->setText(QStringLiteral("%1, protocol v%2, capabilities 0x%3")
                                .arg(client_.peer_firmware())
                                .arg(client_.peer().protocol_version)
                                .arg(client_.peer().capabilities, 2, 16, QLatin1Char('0')));
  }
  if (state == LinkState::kRefused || state == LinkState::kLost) {
    if (!quiet_errors_)
      QMessageBox::warning(this, QStringLiteral("Link %1").arg(link::describe_link_state(state)),
                           message);
    close_serial();
    if (sil_.running() && state == LinkState::kRefused) sil_.stop();
  }
  update_controls();
  update_status();
  emit linkStateChanged(state, message);
}

void MainWindow::update_controls() {
  const bool connected = client_.state() == LinkState::kConnected;
  const bool busy = connected || client_.state() == LinkState::kHandshaking || sil_.running();
  connect_button_->setText(busy ? QStringLiteral("Disconnect") : QStringLiteral("Connect"));
  for (QPushButton* b : {start_button_, stop_button_, open_button_, clear_button_})
    b->setEnabled(connected && !client_.uploading());
  stop_button_->setEnabled(connected);
  upload_button_->setEnabled(connected && !client_.uploading() && table_builder_ == nullptr);
  port_combo_->setEnabled(!busy);
}

void MainWindow::start_grasp() {
  const auto speed = static_cast<float>(speed_->value());
  const std::optional<quint16> seq =
      mode_force_->isChecked()
          ? client_.start_grasp_to_force(static_cast<float>(force_limit_->value()), speed)
          : client_.start_grasp_to_steps(target_steps_->value(), speed);
  if (!seq) {
    error(QStringLiteral("Start grasp"), client_.last_error());
    return;
  }
  append_log(mode_force_->isChecked()
                 ? QStringLiteral("start grasp to %1 N at %2 mm/s (seq %3)")
                       .arg(force_limit_->value())
                       .arg(speed_->value())
                       .arg(*seq)
                 : QStringLiteral("start grasp to %1 µsteps at %2 mm/s (seq %3)")
                       .arg(target_steps_->value())
                       .arg(speed_->value())
                       .arg(*seq));
}

void MainWindow::emergency_stop() {
  estop_button_->setText(QStringLiteral("EMERGENCY STOP sent…"));
  client_.emergency_stop();
}

void MainWindow::on_emergency_result(bool confirmed, const QString& message) {
  estop_button_->setText(QStringLiteral("EMERGENCY STOP  (Esc / Space)"));
  if (confirmed) {
    statusBar()->showMessage(message, 8000);
  } else {
    error(QStringLiteral("EMERGENCY STOP"), message);
  }
}

void MainWindow::upload_tables() {
  if (table_builder_ != nullptr) return;  // still building the last one
  const QString path = QFileDialog::getOpenFileName(
      this, QStringLiteral("Sensing tables: a gripper config or a blob (ropegrip tables --blob F)"),
      {}, QStringLiteral("Gripper configs and table blobs (*.toml *.bin *.blob);;All files (*)"));
  if (path.isEmpty()) return;
  upload_tables_from(path);
}

void MainWindow::upload_tables_from(const QString& path) {
  if (table_builder_ != nullptr) return;
  statusBar()->showMessage(QStringLiteral("preparing the sensing tables of %1…").arg(path));
  // A config's tables take a second or two to build: off the UI thread.
  table_builder_ = QThread::create([this, path] {
    TableSource source = load_table_source(path);
    QMetaObject::invokeMethod(
        this, [this, source] { finish_table_upload(source); }, Qt::QueuedConnection);
  });
  connect(table_builder_, &QThread::finished, table_builder_, &QObject::deleteLater);
  table_builder_->start();
  update_controls();
}

CalibrationDialog* MainWindow::open_calibration() {
  if (calibration_ == nullptr) {
    calibration_ = new CalibrationDialog(this);
    for (const QString& p : recorded_paths_) calibration_->add_recording(p);
    connect(calibration_, &CalibrationDialog::uploadRequested, this,
            [this](const QString& path) { upload_tables_from(path); });
  }
  return calibration_;
}

void MainWindow::finish_table_upload(const TableSource& source) {
  if (table_builder_ != nullptr) table_builder_->wait();
  table_builder_ = nullptr;
  if (!source.ok) {
    error(QStringLiteral("Table upload"), source.error);
  } else {
    QString why;
    if (!client_.upload_tables(source.blob, &why)) {
      error(QStringLiteral("Table upload"), QStringLiteral("%1: %2").arg(source.summary, why));
    } else {
      append_log(QStringLiteral("uploading %1").arg(source.summary));
    }
  }
  update_controls();
  emit tableSourceDone(source.ok, source.ok ? source.summary : source.error);
}

void MainWindow::on_telemetry(const p::Telemetry& t, quint16 sequence) {
  model_.add_telemetry(t, sequence);
  if (recorder_.is_open()) {
    try {
      recorder_.write_telemetry(1e-3 * static_cast<double>(record_clock_.elapsed()), sequence, t);
    } catch (const record::RecordingError& e) {
      record_button_->setChecked(false);
      error(QStringLiteral("Recording stopped"), QString::fromStdString(e.what()));
    }
  }
  ++stats_frames_;
  if (!have_state_ || t.state != last_state_) {
    append_log(have_state_
                   ? QStringLiteral("state %1 → %2")
                         .arg(link::describe_state(last_state_), link::describe_state(t.state))
                   : QStringLiteral("state %1").arg(link::describe_state(t.state)));
    last_state_ = t.state;
    have_state_ = true;
  }
}

void MainWindow::on_truth(const p::PlantTruth& t, quint16 sequence) {
  model_.add_plant_truth(t);
  if (!recorder_.is_open()) return;
  try {
    recorder_.write_truth(1e-3 * static_cast<double>(record_clock_.elapsed()), sequence, t);
  } catch (const record::RecordingError& e) {
    record_button_->setChecked(false);
    error(QStringLiteral("Recording stopped"), QString::fromStdString(e.what()));
  }
}

void MainWindow::on_event(const p::Event& e, quint16 sequence) {
  model_.add_event(e);
  append_log(QStringLiteral("event: %1 (t = %2 s)")
                 .arg(QString::fromStdString(model::describe_event(e)))
                 .arg(fmt(model_.log().empty() ? 0.0 : model_.log().back().t_s)));
  if (!recorder_.is_open()) return;
  try {
    recorder_.write_event(1e-3 * static_cast<double>(record_clock_.elapsed()), sequence, e);
  } catch (const record::RecordingError& err) {
    record_button_->setChecked(false);
    error(QStringLiteral("Recording stopped"), QString::fromStdString(err.what()));
  }
}

record::RecordingMetadata MainWindow::metadata() const {
  record::RecordingMetadata m;
  m.date = QDateTime::currentDateTimeUtc().toString(Qt::ISODate).toStdString();
  m.source = source_description_.isEmpty() ? std::string("not connected")
                                           : source_description_.toStdString();
  m.config =
      (config_description_.isEmpty() ? QStringLiteral("the board's own (not known to the host)")
                                     : config_description_)
          .toStdString();
  if (client_.state() == LinkState::kConnected) {
    m.firmware_version = client_.peer_firmware().toStdString();
    m.protocol_version = client_.peer().protocol_version;
    m.capabilities = client_.peer().capabilities;
  } else {
    m.firmware_version = "not connected";
  }
  return m;
}

bool MainWindow::start_recording(const QString& path, QString* why) {
  try {
    recorder_.open(path.toStdString(), metadata());
  } catch (const record::RecordingError& e) {
    record_button_->setChecked(false);
    if (why) *why = QString::fromStdString(e.what());
    error(QStringLiteral("Record"), QString::fromStdString(e.what()));
    return false;
  }
  record_clock_.start();
  record_button_->setChecked(true);
  record_button_->setText(QStringLiteral("Stop recording"));
  append_log(QStringLiteral("recording to %1").arg(path));
  update_status();
  return true;
}

void MainWindow::stop_recording() {
  record_button_->setChecked(false);
  record_button_->setText(QStringLiteral("Record…"));
  if (!recorder_.is_open()) return;
  const std::uint64_t rows = recorder_.rows();
  const QString path = QString::fromStdString(recorder_.path());
  try {
    recorder_.close();
    append_log(QStringLiteral("recorded %1 rows to %2").arg(rows).arg(path));
    recorded_paths_ << path;
    if (calibration_ != nullptr) calibration_->add_recording(path);
  } catch (const record::RecordingError& e) {
    error(QStringLiteral("Record"), QString::fromStdString(e.what()));
  }
  update_status();
}

void MainWindow::choose_recording() {
  const QString suggested =
      QStringLiteral("grasp-%1.csv")
          .arg(QDateTime::currentDateTime().toString(QStringLiteral("yyyyMMdd-HHmmss")));
  const QString path = QFileDialog::getSaveFileName(this, QStringLiteral("Record to CSV"),
                                                    suggested, QStringLiteral("CSV (*.csv)"));
  if (path.isEmpty()) {
    record_button_->setChecked(false);
    return;
  }
  start_recording(path);
}

bool MainWindow::replay_file(const QString& path, QString* why) {
  if (client_.state() == LinkState::kConnected)
    disconnect_link(QStringLiteral("replaying a recording"));
  model::SessionModel replayed(model_.options());
  record::RecordingMetadata meta;
  std::uint64_t frames = 0;
  try {
    record::RecordingReader reader(path.toStdString());
    meta = reader.metadata();
    frames = record::replay(reader, replayed);
  } catch (const record::RecordingError& e) {
    if (why) *why = QString::fromStdString(e.what());
    error(QStringLiteral("Open recording"), QString::fromStdString(e.what()));
    return false;
  }
  model_ = std::move(replayed);
  for (LiveChartView* v : views_) v->reset_zoom();
  log_->clear();
  append_log(QStringLiteral("replayed %1 frames of %2").arg(frames).arg(path));
  append_log(QStringLiteral("recorded %1 from %2; config %3; firmware %4, protocol v%5")
                 .arg(QString::fromStdString(meta.date), QString::fromStdString(meta.source),
                      QString::fromStdString(meta.config),
                      QString::fromStdString(meta.firmware_version))
                 .arg(meta.protocol_version));
  for (const model::LogEntry& e : model_.log())
    append_log(QStringLiteral("t = %1 s: %2").arg(fmt(e.t_s), QString::fromStdString(e.text)));
  version_label_->setText(
      QStringLiteral("%1 (recording)").arg(QString::fromStdString(meta.firmware_version)));
  link_label_->setText(QStringLiteral("replay of %1").arg(QFileInfo(path).fileName()));
  link_label_->setStyleSheet(QString());
  const bool was_paused = paused_;
  paused_ = false;
  // A replay shows the whole recording kept in memory.
  span_->setValue(std::max(
      span_->value(), static_cast<int>(std::ceil(model_.last_time_s() - model_.first_time_s()))));
  refresh_views();
  paused_ = was_paused;
  update_status();
  return true;
}

void MainWindow::choose_replay() {
  const QString path = QFileDialog::getOpenFileName(this, QStringLiteral("Open recording"), {},
                                                    QStringLiteral("CSV (*.csv);;All files (*)"));
  if (!path.isEmpty()) replay_file(path);
}

bool MainWindow::export_png(const QString& path, QString* why) {
  plots::PlotRange r;
  if (!model_.empty()) {
    r.from_s = std::max(model_.first_time_s(), model_.last_time_s() - span_->value());
    r.to_s = model_.last_time_s();
  }
  try {
    plots::export_session_png(model_, path.toStdString(), r);
  } catch (const std::exception& e) {
    if (why) *why = QString::fromStdString(e.what());
    error(QStringLiteral("Export PNG"), QString::fromStdString(e.what()));
    return false;
  }
  append_log(QStringLiteral("figures exported to %1").arg(path));
  return true;
}

void MainWindow::choose_export() {
  const QString path =
      QFileDialog::getSaveFileName(this, QStringLiteral("Export figures"),
                                   QStringLiteral("figures.png"), QStringLiteral("PNG (*.png)"));
  if (!path.isEmpty()) export_png(path);
}

void MainWindow::set_paused(bool paused) {
  paused_ = paused;
  pause_button_->setChecked(paused);
  pause_button_->setText(paused ? QStringLiteral("Resume") : QStringLiteral("Pause"));
  update_status();
}

void MainWindow::reset_zoom() {
  for (LiveChartView* v : views_) v->reset_zoom();
  refresh_views();
}

void MainWindow::refresh_views() {
  if (paused_) return;
  for (int k = 0; k < plots::kFigureCount; ++k) {
    LiveChartView* view = views_[static_cast<std::size_t>(k)];
    plots::PlotRange r;
    r.max_points = 600;  // about the plot width in pixels: more would not show
    if (view->zoomed()) {
      const auto [lo, hi] = view->x_range();
      r.from_s = lo;
      r.to_s = hi;
    } else if (!model_.empty()) {
      r.from_s = model_.last_time_s() - span_->value();
    }
    view->update_spec(plots::figure_chart(model_, static_cast<plots::Figure>(k), r));
  }
}

void MainWindow::refresh_and_reschedule() {
  QElapsedTimer t;
  t.start();
  if (!paused_ && isVisible()) {
    refresh_views();
    for (LiveChartView* v : views_) v->viewport()->repaint();
  }
  redraw_ms_ = static_cast<double>(t.elapsed());
  refresh_timer_.start(std::clamp(static_cast<int>(3.0 * redraw_ms_), kRefreshMs, 1000));
}

void MainWindow::show_readout(int figure, QPointF value) {
  const auto& s = model_.samples();
  if (s.empty()) {
    status_cursor_->setText(QStringLiteral("t = %1 s, y = %2").arg(fmt(value.x()), fmt(value.y())));
    return;
  }
  const auto it = std::lower_bound(s.begin(), s.end(), value.x(),
                                   [](const model::Sample& a, double t) { return a.t_s < t; });
  const model::Sample& at = it == s.end() ? s.back() : *it;
  QString text = QStringLiteral("t = %1 s: ").arg(fmt(at.t_s));
  if (figure < 3) {
    const model::FingerSample& f = at.fingers[static_cast<std::size_t>(figure)];
    text += QStringLiteral("finger %1 estimated %2 N, actual %3 N, node %4")
                .arg(figure + 1)
                .arg(fmt(f.contact ? f.force_n : 0.0), fmt(f.reference_force_n))
                .arg(f.node);
  } else if (figure == 3) {
    text += QStringLiteral("average %1 N, actual %2 N")
                .arg(fmt(at.average_n), fmt(at.actual_average_n));
  } else if (figure == 4) {
    text += QStringLiteral("relative error %1 %").arg(fmt(at.relative_error_pct, 2));
  } else {
    text += QStringLiteral("nodes %1 / %2 / %3")
                .arg(at.fingers[0].node)
                .arg(at.fingers[1].node)
                .arg(at.fingers[2].node);
  }
  text += QStringLiteral(" (%1)").arg(link::describe_state(at.state));
  status_cursor_->setText(text);
}

void MainWindow::update_status() {
  const double dt = 1e-3 * static_cast<double>(stats_clock_.restart());
  frame_rate_ = dt > 0.0 ? stats_frames_ / dt : 0.0;
  stats_frames_ = 0;
  const link::LinkCounters& c = client_.reader().counters();
  status_link_->setText(link::describe_link_state(client_.state()));
  status_rate_->setText(QStringLiteral("%1 frames/s · redraw %2 ms")
                            .arg(frame_rate_, 0, 'f', 0)
                            .arg(redraw_ms_, 0, 'f', 0));
  status_drops_->setText(QStringLiteral("dropped %1 · errors %2 · memory %3 MB%4")
                             .arg(c.decoder.dropped_frames)
                             .arg(c.refused())
                             .arg(static_cast<double>(model_.memory_bytes()) / 1e6, 0, 'f', 1)
                             .arg(paused_ ? QStringLiteral(" · PAUSED") : QString()));
  status_drops_->setStyleSheet(c.decoder.dropped_frames > 0 ? QStringLiteral("color: #b71c1c")
                                                            : QString());
  status_record_->setText(recorder_.is_open()
                              ? QStringLiteral("● REC %1 rows").arg(recorder_.rows())
                              : QStringLiteral("not recording"));
  status_record_->setStyleSheet(recorder_.is_open() ? QStringLiteral("color: #c62828") : QString());
  object_label_->setText(
      model_.empty() ? QStringLiteral("–")
                     : QString::fromStdString(model::describe_object(model_.samples().back())));
}

QString MainWindow::object_text() const {
  return object_label_->text();
}

QString MainWindow::status_text() const {
  return QStringList{status_link_->text(), status_rate_->text(), status_drops_->text(),
                     status_record_->text()}
      .join(QStringLiteral(" | "));
}

QImage MainWindow::screenshot() {
  refresh_views();
  return grab().toImage();
}

}  // namespace ropegrip::studio::app
