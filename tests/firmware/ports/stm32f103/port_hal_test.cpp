// The port's Hal on the fake chip, alone and under the real firmware core
// and link: what the core's calls do to the registers, and a table upload
// over the UART into the flash table store, frame by frame.
#include "ropegrip/firmware/ports/stm32f103/port_hal.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "fake_chip.hpp"
#include "ropegrip/firmware/core/core_link.hpp"
#include "ropegrip/firmware/core/gripper_core.hpp"
#include "ropegrip/firmware/default_tables.hpp"
#include "ropegrip/firmware/ports/stm32f103/board.hpp"
#include "ropegrip/firmware/ports/stm32f103/table_store.hpp"
#include "ropegrip/firmware/ports/stm32f103/usart.hpp"
#include "ropegrip/protocol/framing.hpp"
#include "ropegrip/protocol/messages.hpp"

namespace ropegrip::firmware::stm32f103 {
namespace {

using testing::FakeChip;
namespace p = ropegrip::protocol;

TEST(Debouncer, ChangesAfterEnoughEqualSamples) {
  Debouncer d(3);
  d.reset(false);
  EXPECT_FALSE(d.update(true));
  EXPECT_FALSE(d.update(true));
  EXPECT_TRUE(d.update(true));
  EXPECT_TRUE(d.update(false));  // a glitch
  EXPECT_TRUE(d.update(true));   // resets the run
  EXPECT_TRUE(d.update(false));
  EXPECT_TRUE(d.update(false));
  EXPECT_FALSE(d.update(false));
}

class PortHalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(step.init(board::kStepConfig), StepStatus::kOk);
    ASSERT_EQ(adc.start(board::kAdcSequence, samples, 24, 0, 0), AdcStatus::kOk);
    ASSERT_TRUE(clock.start(72'000'000));
  }
  PortHalParts parts(bool home_closed) {
    chip.gpiob.IDR = home_closed ? 0u : 1u << board::kHomePin;  // active low
    PortHalParts p;
    p.step = &step;
    p.adc = &adc;
    p.clock = &clock;
    p.iwdg = &chip.iwdg;
    p.enable = {&chip.gpiob, board::kEnablePin, board::kEnableActiveLow};
    p.home = {&chip.gpiob, board::kHomePin, board::kHomeActiveLow};
    p.home_debounce_ticks = board::kHomeDebounceTicks;
    return p;
  }

  FakeChip chip;
  StepTimer step{chip.tim1, chip.gpiob, board::kDirPin};
  AdcScanner adc{chip.adc, chip.dma.channel[0]};
  MicrosClock clock{chip.tim2, chip.tim3};
  volatile std::uint16_t samples[24] = {};
};

TEST_F(PortHalTest, EnableIsActiveLowAndStopsTheTimerFirst) {
  PortHal hal(parts(false));
  hal.set_motor_enabled(true);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << (board::kEnablePin + 16));  // low: enabled
  hal.command_position(10);
  EXPECT_NE(chip.tim1.CR1 & tim::kCr1Cen, 0u);
  hal.set_motor_enabled(false);
  EXPECT_EQ(chip.gpiob.BSRR, 1u << board::kEnablePin);  // high: disabled
  EXPECT_EQ(chip.tim1.CR1 & tim::kCr1Cen, 0u);
  chip.tim1.EGR = 0;
  hal.command_position(20);  // ignored while disabled
  EXPECT_EQ(chip.tim1.EGR, 0u);
}

TEST_F(PortHalTest, ReadsTheAveragedSensors) {
  PortHal hal(parts(false));
  for (int scan = 0; scan < 8; ++scan) {
    samples[scan * 3 + 0] = 1000;
    samples[scan * 3 + 1] = static_cast<std::uint16_t>(2000 + scan);  // 2003.5
    samples[scan * 3 + 2] = 3000;
  }
  std::uint16_t codes[3] = {};
  hal.read_adc(codes);
  EXPECT_EQ(codes[0], 1000);
  EXPECT_EQ(codes[1], 2004);
  EXPECT_EQ(codes[2], 3000);
  PortHalParts no_adc = parts(false);
  no_adc.adc = nullptr;
  PortHal dead(no_adc);
  dead.read_adc(codes);
  EXPECT_EQ(codes[0], AdcScanner::kNoReading);
}

TEST_F(PortHalTest, ClockWatchdogAndResetCause) {
  PortHalParts p = parts(false);
  p.watchdog_reset_at_boot = true;
  PortHal hal(p);
  chip.tim3.CNT = 2;
  chip.tim2.CNT = 5;
  EXPECT_EQ(hal.now_us(), 2u << 16 | 5u);
  hal.kick_watchdog();
  EXPECT_EQ(chip.iwdg.KR, 0xAAAAu);
  EXPECT_TRUE(hal.watchdog_reset_at_boot());
}

TEST_F(PortHalTest, HomeSwitchIsDebouncedButKnownAtBoot) {
  PortHal open(parts(false));
  EXPECT_FALSE(open.open_limit_active());
  PortHal closed(parts(true));
  EXPECT_TRUE(closed.open_limit_active());  // before any sample
  chip.gpiob.IDR = 1u << board::kHomePin;   // released
  closed.sample_inputs();
  closed.sample_inputs();
  EXPECT_TRUE(closed.open_limit_active());
  closed.sample_inputs();
  EXPECT_FALSE(closed.open_limit_active());
}

TEST_F(PortHalTest, TheCoreHomesThroughTheStepTimer) {
  PortHal hal(parts(false));
  core::GripperCore gripper(hal, core::CoreParams{});
  gripper.boot(kDefaultTables);
  ASSERT_EQ(gripper.state(), core::State::kHoming);
  EXPECT_TRUE(hal.motor_enabled());
  for (int i = 0; i < 100; ++i) {
    for (auto& s : samples) s = static_cast<std::uint16_t>(2048 + i % 3);
    hal.sample_inputs();
    gripper.tick();
    chip.tim1.CR1 = chip.tim1.CR1 & ~tim::kCr1Cen;  // each burst ends within its tick
  }
  EXPECT_EQ(gripper.state(), core::State::kHoming);
  EXPECT_LT(step.position(), 0);  // driving open
  EXPECT_EQ(chip.gpiob.BSRR & (1u << (board::kDirPin + 16)), 1u << (board::kDirPin + 16));
  // The switch closes: debounced, the core calls it 0 and goes idle.
  chip.gpiob.IDR = 0;
  for (int i = 0; i < 5; ++i) {
    hal.sample_inputs();
    gripper.tick();
    chip.tim1.CR1 = chip.tim1.CR1 & ~tim::kCr1Cen;
  }
  EXPECT_EQ(gripper.state(), core::State::kIdle);
  EXPECT_EQ(chip.step_burst_ends, true);
  EXPECT_EQ(step.overruns(), 0u);
}

// ---- A table upload over the UART into flash ---------------------------------

class UploadTest : public PortHalTest {
 protected:
  UploadTest() {
    chip.resize_flash(board::kTableAreaBytes);
    chip.flash_bus_address = board::kTableAreaBase;
    serial.configure(72'000'000, board::kBaud);
  }

  // The host sends one message; the firmware polls; its replies come back.
  template <class Message>
  std::vector<p::Frame> exchange(core::CoreLink& link, const Message& m) {
    std::vector<std::uint8_t> bytes(p::kMaxFrameBytes);
    const p::EncodeResult r = p::encode_message(m, host_sequence_++, bytes.data(), bytes.size());
    EXPECT_EQ(r.status, p::Status::kOk);
    for (std::size_t i = 0; i < r.size; ++i) {
      chip.usart.SR = usart::kSrRxne;
      chip.usart.DR = bytes[i];
      serial.on_interrupt();
      link.poll(8);  // a few bytes at a time, as the main loop does
    }
    link.poll(64);
    std::vector<p::Frame> frames;
    while ((chip.usart.CR1 & usart::kCr1TxeIe) != 0) {
      chip.usart.SR = usart::kSrTxe;
      chip.usart.DR = FakeChip::kNoByte;
      serial.on_interrupt();
      if (chip.usart.DR == FakeChip::kNoByte) continue;
      if (decoder_.push(static_cast<std::uint8_t>(chip.usart.DR)) == p::Status::kFrame)
        frames.push_back(decoder_.frame());
    }
    return frames;
  }

  UsartPort serial{chip.usart};
  std::uint16_t host_sequence_ = 1;
  std::uint8_t decode_buffer_[p::kMaxPayloadBytes] = {};
  p::FrameDecoder decoder_{decode_buffer_, sizeof decode_buffer_};
};

TEST_F(UploadTest, ChunksAreStoredInFlashAndCommitted) {
  PortHal hal(parts(true));  // at the open limit: idle after boot
  FlashController table_flash(chip.flash, chip.flash_memory.data(), board::kTableAreaBase,
                              board::kTableAreaBytes);
  FlashTableStore store(table_flash);
  static sensing::SensingTables active, staging;
  active = kDefaultTables;
  core::GripperCore gripper(hal, core::CoreParams{});
  core::CoreLink link(gripper, serial, 0, core::TableUpload{&store, &staging, &active});
  gripper.boot(active);
  ASSERT_EQ(gripper.state(), core::State::kIdle);

  // The uploaded tables differ from the built-in ones in one checked field.
  sensing::SensingTables uploaded = kDefaultTables;
  uploaded.noise_counts = kDefaultTables.noise_counts + 0.25f;
  std::vector<std::uint8_t> blob(sensing::tables_blob_size());
  std::size_t size = 0;
  ASSERT_EQ(sensing::serialize_tables(uploaded, blob.data(), blob.size(), &size),
            sensing::TablesStatus::kOk);
  // Chunks of 199 bytes: odd, so most chunks end on half a flash word.
  for (std::size_t at = 0; at < size; at += 199) {
    p::TableChunk chunk;
    chunk.offset = static_cast<std::uint32_t>(at);
    chunk.total_bytes = static_cast<std::uint32_t>(size);
    chunk.data_bytes = static_cast<std::uint8_t>(std::min<std::size_t>(199, size - at));
    std::copy_n(blob.begin() + static_cast<std::ptrdiff_t>(at), chunk.data_bytes,
                chunk.data.begin());
    const std::vector<p::Frame> replies = exchange(link, chunk);
    ASSERT_EQ(replies.size(), 1u) << "chunk at " << at;
    ASSERT_EQ(replies[0].header.type, p::MessageType::kAck) << "chunk at " << at;
  }
  p::TableCommit commit;
  commit.total_bytes = static_cast<std::uint32_t>(size);
  commit.crc32 = sensing::crc32(blob.data(), size);
  const std::vector<p::Frame> replies = exchange(link, commit);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_EQ(replies[0].header.type, p::MessageType::kAck);
  EXPECT_FLOAT_EQ(active.noise_counts, uploaded.noise_counts);
  EXPECT_EQ(
      std::equal(blob.begin(), blob.begin() + static_cast<std::ptrdiff_t>(size), store.data()),
      true);
  EXPECT_EQ(chip.flash_violations, 0);
  EXPECT_EQ(serial.counters().tx_dropped, 0u);
}

}  // namespace
}  // namespace ropegrip::firmware::stm32f103
