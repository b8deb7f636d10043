#include "ropegrip/studio/app/threaded_serial_port.hpp"

#include <QtCore/QMetaObject>
#include <QtCore/QMutexLocker>
#include <algorithm>

namespace ropegrip::studio::app {

ThreadedSerialPort::ThreadedSerialPort(QObject* parent) : QIODevice(parent) {
  worker_ = new SerialWorker(this);
  worker_->moveToThread(&thread_);
  connect(&thread_, &QThread::finished, worker_, &QObject::deleteLater);
  connect(worker_, &SerialWorker::failed, this, &ThreadedSerialPort::portError,
          Qt::QueuedConnection);
  thread_.setObjectName(QStringLiteral("serial reader"));
  thread_.start(QThread::HighPriority);
}

ThreadedSerialPort::~ThreadedSerialPort() {
  writable_ = false;
  close_worker();
  thread_.quit();
  thread_.wait();
}

bool ThreadedSerialPort::open_port(const QString& name, qint32 baud, QString* error,
                                   QSerialPort::SerialPortError* code) {
  name_ = name;
  bool ok = false;
  QMetaObject::invokeMethod(
      worker_, [&] { ok = worker_->open(name, baud, error, code); }, Qt::BlockingQueuedConnection);
  if (!ok) return false;
  {
    QMutexLocker lock(&mutex_);
    incoming_.clear();
  }
  {
    QMutexLocker lock(&outgoing_mutex_);
    outgoing_.clear();
  }
  writable_ = true;
  return QIODevice::open(QIODevice::ReadWrite | QIODevice::Unbuffered);
}

void ThreadedSerialPort::close() {
  if (!isOpen()) return;
  writable_ = false;
  QIODevice::close();
  close_worker();
}

void ThreadedSerialPort::close_worker() {
  // Blocking: once this returns, the worker neither beats nor holds a port.
  QMetaObject::invokeMethod(
      worker_,
      [w = worker_] {
        w->stop_beating();
        w->close();
      },
      Qt::BlockingQueuedConnection);
}

bool ThreadedSerialPort::queue_bytes(const char* data, qint64 size) {
  if (!writable_) return false;
  QMutexLocker lock(&outgoing_mutex_);
  outgoing_.append(data, static_cast<qsizetype>(size));
  if (flush_pending_) return true;  // the flush in flight takes these too
  flush_pending_ = true;
  QMetaObject::invokeMethod(
      worker_,
      [this] {
        QByteArray bytes;
        {
          QMutexLocker inner(&outgoing_mutex_);
          bytes.swap(outgoing_);
          flush_pending_ = false;
        }
        worker_->write(bytes);
      },
      Qt::QueuedConnection);
  return true;
}

void ThreadedSerialPort::start_heartbeat(std::function<void()> beat, int interval_ms) {
  QMetaObject::invokeMethod(
      worker_, [w = worker_, beat, interval_ms] { w->start_beating(beat, interval_ms); },
      Qt::BlockingQueuedConnection);
}

void ThreadedSerialPort::stop_heartbeat() {
  // Blocking: once this returns, no beat runs or will run.
  QMetaObject::invokeMethod(
      worker_, [w = worker_] { w->stop_beating(); }, Qt::BlockingQueuedConnection);
}

qint64 ThreadedSerialPort::bytesAvailable() const {
  QMutexLocker lock(&mutex_);
  return incoming_.size() + QIODevice::bytesAvailable();
}

qint64 ThreadedSerialPort::readData(char* data, qint64 max) {
  QMutexLocker lock(&mutex_);
  const qint64 n = std::min<qint64>(max, incoming_.size());
  std::copy(incoming_.constData(), incoming_.constData() + n, data);
  incoming_.remove(0, static_cast<qsizetype>(n));
  return n;
}

qint64 ThreadedSerialPort::writeData(const char* data, qint64 size) {
  // The same queue as the heartbeat's, so that the order holds.
  return queue_bytes(data, size) ? size : -1;
}

void ThreadedSerialPort::deliver(const QByteArray& bytes) {
  {
    QMutexLocker lock(&mutex_);
    incoming_.append(bytes);
  }
  // One readyRead in flight at a time: the reader drains everything it finds.
  if (notify_pending_.exchange(true)) return;
  QMetaObject::invokeMethod(
      this,
      [this] {
        notify_pending_ = false;
        if (isOpen()) emit readyRead();
      },
      Qt::QueuedConnection);
}

bool SerialWorker::open(const QString& name, qint32 baud, QString* error,
                        QSerialPort::SerialPortError* code) {
  close();
  port_ = new QSerialPort(this);
  port_->setPortName(name);
  port_->setBaudRate(baud);
  port_->setDataBits(QSerialPort::Data8);
  port_->setParity(QSerialPort::NoParity);
  port_->setStopBits(QSerialPort::OneStop);
  port_->setFlowControl(QSerialPort::NoFlowControl);
  if (!port_->open(QIODevice::ReadWrite)) {
    if (error) *error = port_->errorString();
    if (code) *code = port_->error();
    delete port_;
    port_ = nullptr;
    return false;
  }
  connect(port_, &QSerialPort::readyRead, this, &SerialWorker::read);
  connect(port_, &QSerialPort::errorOccurred, this, [this](QSerialPort::SerialPortError e) {
    if (e == QSerialPort::NoError || e == QSerialPort::TimeoutError || !port_) return;
    read();  // what arrived before the error
    emit failed(e, port_->errorString());
    if (e == QSerialPort::ResourceError) close();
  });
  return true;
}

void SerialWorker::read() {
  if (!port_) return;
  const QByteArray bytes = port_->readAll();
  if (!bytes.isEmpty()) owner_->deliver(bytes);
}

void SerialWorker::write(const QByteArray& bytes) {
  if (!port_) return;
  if (port_->write(bytes) != bytes.size())
    emit failed(QSerialPort::WriteError, port_->errorString());
}

void SerialWorker::start_beating(std::function<void()> beat, int interval_ms) {
  stop_beating();
  beat_timer_ = new QTimer(this);
  beat_timer_->setTimerType(Qt::PreciseTimer);
  beat_timer_->setInterval(interval_ms);
  connect(beat_timer_, &QTimer::timeout, this, std::move(beat));
  beat_timer_->start();
}

void SerialWorker::stop_beating() {
  if (!beat_timer_) return;
  beat_timer_->stop();
  delete beat_timer_;
  beat_timer_ = nullptr;
}

void SerialWorker::close() {
  if (!port_) return;
  port_->disconnect(this);
  if (port_->isOpen()) port_->close();
  port_->deleteLater();
  port_ = nullptr;
}

}  // namespace ropegrip::studio::app
