// The threaded serial port on a real pty: the link's heartbeat keeps going
// from the port's thread while the UI thread is held (a long redraw on a
// loaded machine), in one sequence with the commands, and bytes written from
// the UI thread keep their order.
#include "ropegrip/studio/app/threaded_serial_port.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <QtTest/QTest>
#include <array>
#include <cstdlib>
#include <vector>

#include "../support/fake_device.hpp"
#include "ropegrip/studio/link/link_client.hpp"

namespace ropegrip::studio::app {
namespace {

namespace p = ropegrip::protocol;

// The device's end of a pty; the port opens the other end.
class PtyDevice {
 public:
  PtyDevice() {
    master_ = ::posix_openpt(O_RDWR | O_NOCTTY);
    if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) return;
    const char* name = ::ptsname(master_);
    if (name) slave_path_ = QString::fromLocal8Bit(name);
    ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
  }
  ~PtyDevice() {
    if (master_ >= 0) ::close(master_);
  }
  bool ok() const { return !slave_path_.isEmpty(); }
  QString slave_path() const { return slave_path_; }
  void send(const QByteArray& bytes) {
    ASSERT_EQ(::write(master_, bytes.data(), bytes.size()), bytes.size());
  }
  // Decodes everything the host wrote so far.
  void drain() {
    std::array<char, 4096> chunk{};
    for (;;) {
      const ssize_t n = ::read(master_, chunk.data(), chunk.size());
      if (n <= 0) return;
      for (ssize_t i = 0; i < n; ++i) {
        if (decoder_.push(static_cast<std::uint8_t>(chunk[static_cast<std::size_t>(i)])) ==
            p::Status::kFrame)
          received.push_back(decoder_.frame().header);
      }
    }
  }
  int count(p::MessageType type) const {
    int n = 0;
    for (const p::FrameHeader& h : received) n += h.type == type ? 1 : 0;
    return n;
  }
  const p::DecoderCounters& counters() const { return decoder_.counters(); }
  std::vector<p::FrameHeader> received;

 private:
  int master_ = -1;
  QString slave_path_;
  std::array<std::uint8_t, p::kMaxPayloadBytes> buffer_{};
  p::FrameDecoder decoder_{buffer_.data(), buffer_.size()};
};

TEST(ThreadedSerialPort, TheHeartbeatGoesOnWhileTheUiThreadIsHeld) {
  studio::testing::ensure_core_app();
  PtyDevice device;
  ASSERT_TRUE(device.ok()) << "no pty";
  ThreadedSerialPort port;
  QString why;
  QSerialPort::SerialPortError code = QSerialPort::NoError;
  ASSERT_TRUE(port.open_port(device.slave_path(), 115200, &why, &code)) << why.toStdString();

  link::LinkOptions o;
  o.heartbeat_ms = 100;
  link::LinkClient client(o);
  client.open_link(&port);
  ASSERT_TRUE(QTest::qWaitFor(
      [&] {
        device.drain();
        return device.count(p::MessageType::kHello) == 1;
      },
      5000));
  device.send(studio::testing::frame_of(studio::testing::device_hello(), 0));
  ASSERT_TRUE(QTest::qWaitFor([&] { return client.state() == link::LinkState::kConnected; }, 5000))
      << client.state_message().toStdString();

  // The UI thread is held for 1.2 s: no event of its own runs.
  device.drain();
  const int beats_before = device.count(p::MessageType::kAck);
  QTest::qSleep(1200);
  device.drain();
  const int beats_held = device.count(p::MessageType::kAck) - beats_before;
  EXPECT_GE(beats_held, 6) << "the firmware faults after 1 s without a frame";
  EXPECT_LE(beats_held, 14);

  // Commands from the UI thread interleave with the beats in one sequence.
  for (int k = 0; k < 20; ++k) {
    ASSERT_TRUE(client.open_gripper().has_value()) << client.last_error().toStdString();
    QTest::qWait(15);
  }
  QTest::qWait(200);
  device.drain();
  EXPECT_EQ(device.count(p::MessageType::kOpen), 20);
  EXPECT_EQ(device.counters().sequence_gaps, 0u);
  EXPECT_EQ(device.counters().sequence_restarts, 0u);
  EXPECT_EQ(device.counters().errors(), 0u);
  EXPECT_EQ(client.heartbeats_sent(),
            static_cast<std::uint32_t>(device.count(p::MessageType::kAck)));

  // Closed: the beat stops with the link.
  client.close_link();
  QTest::qWait(50);
  device.drain();
  const int beats_at_close = device.count(p::MessageType::kAck);
  QTest::qSleep(300);
  QTest::qWait(10);
  device.drain();
  EXPECT_EQ(device.count(p::MessageType::kAck), beats_at_close);
}

}  // namespace
}  // namespace ropegrip::studio::app
