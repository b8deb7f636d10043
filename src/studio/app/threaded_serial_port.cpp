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
  QMetaObject::invokeMethod(
      worker_, [w = worker_] { w->close(); }, Qt::BlockingQueuedConnection);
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
  return QIODevice::open(QIODevice::ReadWrite | QIODevice::Unbuffered);
}

void ThreadedSerialPort::close() {
  if (!isOpen()) return;
  QIODevice::close();
  QMetaObject::invokeMethod(
      worker_, [w = worker_] { w->close(); }, Qt::BlockingQueuedConnection);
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
  const QByteArray bytes(data, static_cast<qsizetype>(size));
  QMetaObject::invokeMethod(
      worker_, [w = worker_, bytes] { w->write(bytes); }, Qt::QueuedConnection);
  return size;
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

void SerialWorker::close() {
  if (!port_) return;
  port_->disconnect(this);
  if (port_->isOpen()) port_->close();
  port_->deleteLater();
  port_ = nullptr;
}

}  // namespace ropegrip::studio::app
