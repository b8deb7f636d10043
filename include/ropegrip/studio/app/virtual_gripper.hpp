// The "virtual gripper" source of the studio: starts `ropegrip-sil --pty`
// with QProcess, waits for its one line `pty: /dev/pts/N` on stdout and
// reports the path; its stderr log lines and its exit are reported too.
// Asynchronous throughout (no waitFor… on the UI thread).
#pragma once

#include <QtCore/QObject>
#include <QtCore/QProcess>
#include <QtCore/QString>
#include <QtCore/QStringList>
#include <QtCore/QTimer>

namespace ropegrip::studio::app {

struct VirtualGripperOptions {
  QString program;      // ropegrip-sil; empty: find_sil_program()
  QString config_path;  // --config; empty: the built-in paper preset
  double diameter_mm = 90.0;
  int contact_node = 13;
  int seed = 1;
  int telemetry_every = 10;  // control ticks (1 kHz) per telemetry frame
  bool fast = false;
  int start_timeout_ms = 15000;  // a config's tables are built at start
};

// The SIL next to this build (ROPEGRIP_SIL, then the build tree, then PATH);
// empty if none.
QString find_sil_program();

QStringList sil_arguments(const VirtualGripperOptions& options);

class VirtualGripper : public QObject {
  Q_OBJECT

 public:
  explicit VirtualGripper(QObject* parent = nullptr);
  ~VirtualGripper() override;

  // Starts the SIL (stopping a previous one). Reports through ready or failed.
  void start(const VirtualGripperOptions& options);
  // SIGTERM; the process's end is reported through exited.
  void stop();
  bool running() const { return process_.state() != QProcess::NotRunning; }
  QString command_line() const { return command_line_; }
  QString pty_path() const { return pty_path_; }
  qint64 process_id() const { return process_.processId(); }

 signals:
  void ready(const QString& pty_path);
  void failed(const QString& message);
  void exited(const QString& message);
  void logLine(const QString& line);

 private:
  void read_stdout();
  void read_stderr();

  QProcess process_;
  QTimer start_timer_;
  QByteArray stdout_buffer_, stderr_buffer_;
  QString command_line_, pty_path_, last_log_;
  bool stopping_ = false;
};

}  // namespace ropegrip::studio::app
