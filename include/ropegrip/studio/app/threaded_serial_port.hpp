// A serial port read on its own thread. The QSerialPort lives in a worker
// thread that drains the kernel's buffer as soon as bytes arrive, whatever
// the UI thread is doing (drawing six charts can take tens of ms); this
// QIODevice, in the UI thread, hands the bytes to the link reader from an
// in-memory queue and queues writes to the worker. So a slow redraw delays
// the plots, never the device: the gripper's (or the SIL's) transmit buffer
// never fills and no frame is dropped. The link's heartbeat runs on the
// worker too (link::ThreadedTransport), so a slow redraw does not fault the
// firmware either.
#pragma once

#include <QtCore/QByteArray>
#include <QtCore/QIODevice>
#include <QtCore/QMutex>
#include <QtCore/QThread>
#include <QtCore/QTimer>
#include <QtSerialPort/QSerialPort>
#include <atomic>
#include <functional>

#include "ropegrip/studio/link/link_client.hpp"

namespace ropegrip::studio::app {

class SerialWorker;

class ThreadedSerialPort : public QIODevice, public link::ThreadedTransport {
  Q_OBJECT

 public:
  explicit ThreadedSerialPort(QObject* parent = nullptr);
  ~ThreadedSerialPort() override;

  // Opens the port (8N1, no flow control) on the worker thread; waits for
  // the result (opening is quick). On failure, *error and *code say why.
  bool open_port(const QString& name, qint32 baud, QString* error,
                 QSerialPort::SerialPortError* code);
  QString port_name() const { return name_; }

  bool isSequential() const override { return true; }
  qint64 bytesAvailable() const override;
  void close() override;
  // Bytes received but not yet read (the UI thread's backlog).
  qint64 backlog() const { return bytesAvailable(); }

  // link::ThreadedTransport: any thread may queue; the worker writes the
  // queue in order; the beat runs on the worker.
  bool queue_bytes(const char* data, qint64 size) override;
  void start_heartbeat(std::function<void()> beat, int interval_ms) override;
  void stop_heartbeat() override;

 signals:
  // From the worker's QSerialPort (ResourceError: the port vanished).
  void portError(QSerialPort::SerialPortError code, const QString& message);

 protected:
  qint64 readData(char* data, qint64 max) override;
  qint64 writeData(const char* data, qint64 size) override;

 private:
  friend class SerialWorker;
  void deliver(const QByteArray& bytes);  // worker thread
  void close_worker();

  QThread thread_;
  SerialWorker* worker_ = nullptr;
  mutable QMutex mutex_;
  QByteArray incoming_;
  std::atomic<bool> notify_pending_{false};
  QMutex outgoing_mutex_;
  QByteArray outgoing_;         // queued, not yet handed to the QSerialPort
  bool flush_pending_ = false;  // under outgoing_mutex_
  std::atomic<bool> writable_{false};
  QString name_;
};

// Lives in ThreadedSerialPort's thread; owns the QSerialPort.
class SerialWorker : public QObject {
  Q_OBJECT

 public:
  explicit SerialWorker(ThreadedSerialPort* owner) : owner_(owner) {}
  bool open(const QString& name, qint32 baud, QString* error, QSerialPort::SerialPortError* code);
  void write(const QByteArray& bytes);
  void close();
  void start_beating(std::function<void()> beat, int interval_ms);
  void stop_beating();

 signals:
  void failed(QSerialPort::SerialPortError code, const QString& message);

 private:
  void read();
  ThreadedSerialPort* owner_;
  QSerialPort* port_ = nullptr;
  QTimer* beat_timer_ = nullptr;
};

}  // namespace ropegrip::studio::app
