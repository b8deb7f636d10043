#include "ropegrip/studio/app/virtual_gripper.hpp"

#include <QtCore/QCoreApplication>
#include <QtCore/QDir>
#include <QtCore/QFileInfo>
#include <QtCore/QStandardPaths>

#ifdef Q_OS_LINUX
#include <sys/prctl.h>

#include <csignal>
#endif

namespace ropegrip::studio::app {

QString find_sil_program() {
  const QString env = qEnvironmentVariable("ROPEGRIP_SIL");
  if (!env.isEmpty()) return env;
#ifdef ROPEGRIP_SIL_BUILD_PATH
  if (QFileInfo(QStringLiteral(ROPEGRIP_SIL_BUILD_PATH)).isExecutable())
    return QStringLiteral(ROPEGRIP_SIL_BUILD_PATH);
#endif
  const QString beside =
      QDir(QCoreApplication::applicationDirPath()).filePath(QStringLiteral("ropegrip-sil"));
  if (QFileInfo(beside).isExecutable()) return beside;
  return QStandardPaths::findExecutable(QStringLiteral("ropegrip-sil"));
}

QStringList sil_arguments(const VirtualGripperOptions& o) {
  QStringList args{QStringLiteral("--pty")};
  if (!o.config_path.isEmpty()) args << QStringLiteral("--config") << o.config_path;
  args << QStringLiteral("--diameter-mm") << QString::number(o.diameter_mm)
       << QStringLiteral("--contact-node") << QString::number(o.contact_node)
       << QStringLiteral("--seed") << QString::number(o.seed) << QStringLiteral("--telemetry-every")
       << QString::number(o.telemetry_every);
  if (o.fast) args << QStringLiteral("--fast");
  return args;
}

VirtualGripper::VirtualGripper(QObject* parent) : QObject(parent) {
#ifdef Q_OS_LINUX
  // The SIL ends with the studio, even if the studio crashes.
  process_.setChildProcessModifier([] { ::prctl(PR_SET_PDEATHSIG, SIGTERM); });
#endif
  start_timer_.setSingleShot(true);
  connect(&start_timer_, &QTimer::timeout, this, [this] {
    const QString message =
        QStringLiteral("the virtual gripper printed no 'pty: PATH' line within %1 s (%2)%3")
            .arg(start_timer_.interval() / 1000)
            .arg(command_line_, last_log_.isEmpty() ? QString() : QStringLiteral(": ") + last_log_);
    stop();
    emit failed(message);
  });
  connect(&process_, &QProcess::readyReadStandardOutput, this, &VirtualGripper::read_stdout);
  connect(&process_, &QProcess::readyReadStandardError, this, &VirtualGripper::read_stderr);
  connect(&process_, &QProcess::errorOccurred, this, [this](QProcess::ProcessError error) {
    if (error != QProcess::FailedToStart) return;
    start_timer_.stop();
    emit failed(QStringLiteral("cannot start the virtual gripper '%1': %2 (build the ropegrip-sil "
                               "target, or set ROPEGRIP_SIL to its path)")
                    .arg(process_.program(), process_.errorString()));
  });
  connect(&process_, &QProcess::finished, this, [this](int code, QProcess::ExitStatus status) {
    read_stderr();
    const bool was_starting = start_timer_.isActive();
    start_timer_.stop();
    QString message = status == QProcess::CrashExit
                          ? QStringLiteral("the virtual gripper crashed")
                          : QStringLiteral("the virtual gripper exited (code %1)").arg(code);
    if (!last_log_.isEmpty()) message += QStringLiteral(": ") + last_log_;
    if (was_starting) {
      emit failed(message);
    } else if (!stopping_) {
      emit exited(message);
    } else {
      emit exited(QStringLiteral("the virtual gripper stopped"));
    }
    stopping_ = false;
  });
}

VirtualGripper::~VirtualGripper() {
  if (process_.state() != QProcess::NotRunning) {
    stopping_ = true;
    process_.terminate();
    if (!process_.waitForFinished(2000)) process_.kill();
    process_.waitForFinished(1000);
  }
}

void VirtualGripper::start(const VirtualGripperOptions& options) {
  if (running()) {
    stopping_ = true;
    process_.kill();
    process_.waitForFinished(1000);
  }
  stopping_ = false;
  stdout_buffer_.clear();
  stderr_buffer_.clear();
  last_log_.clear();
  pty_path_.clear();
  const QString program = options.program.isEmpty() ? find_sil_program() : options.program;
  if (program.isEmpty()) {
    emit failed(
        QStringLiteral("no ropegrip-sil found (not in the build tree nor on PATH): build "
                       "the ropegrip-sil target, or set ROPEGRIP_SIL to its path"));
    return;
  }
  const QStringList args = sil_arguments(options);
  command_line_ = program + QLatin1Char(' ') + args.join(QLatin1Char(' '));
  start_timer_.setInterval(options.start_timeout_ms);
  start_timer_.start();
  process_.start(program, args, QIODevice::ReadOnly);
}

void VirtualGripper::stop() {
  start_timer_.stop();
  if (!running()) return;
  stopping_ = true;
  process_.terminate();
  QTimer::singleShot(3000, this, [this] {
    if (running()) process_.kill();
  });
}

void VirtualGripper::read_stdout() {
  stdout_buffer_ += process_.readAllStandardOutput();
  qsizetype end;
  while ((end = stdout_buffer_.indexOf('\n')) >= 0) {
    const QString line = QString::fromUtf8(stdout_buffer_.left(end)).trimmed();
    stdout_buffer_.remove(0, end + 1);
    if (line.startsWith(QStringLiteral("pty: ")) && pty_path_.isEmpty()) {
      pty_path_ = line.mid(5).trimmed();
      start_timer_.stop();
      emit ready(pty_path_);
    } else if (!line.isEmpty()) {
      emit logLine(line);
    }
  }
}

void VirtualGripper::read_stderr() {
  stderr_buffer_ += process_.readAllStandardError();
  qsizetype end;
  while ((end = stderr_buffer_.indexOf('\n')) >= 0) {
    const QString line = QString::fromUtf8(stderr_buffer_.left(end)).trimmed();
    stderr_buffer_.remove(0, end + 1);
    if (line.isEmpty()) continue;
    last_log_ = line;
    emit logLine(line);
  }
}

}  // namespace ropegrip::studio::app
