// The main window, headless: a replayed grasp drawn and saved as a
// screenshot (checked non-blank), a live link on an in-memory device with
// the emergency stop reachable from the keyboard, PNG export, and a bad
// recording refused without harm.
#include "ropegrip/studio/app/main_window.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <QtCore/QDir>
#include <QtGui/QImage>
#include <QtTest/QSignalSpy>
#include <QtTest/QTest>
#include <QtWidgets/QApplication>
#include <cstdio>
#include <fstream>
#include <set>

#include "../support/fake_device.hpp"
#include "../support/widgets_app.hpp"
#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"
#include "ropegrip/studio/charts/chart_builder.hpp"

namespace ropegrip::studio::app {
namespace {

namespace p = ropegrip::protocol;

QApplication& app() {
  return testing::widgets_app();
}

std::string temp_file(const std::string& name, const std::string& ext) {
  return ::testing::TempDir() + "ropegrip_" + name + "_" + std::to_string(::getpid()) + ext;
}

// Where CI picks up the screenshots (ROPEGRIP_ARTIFACT_DIR, else the build tree).
QString artifact(const QString& name) {
  QString dir = qEnvironmentVariable("ROPEGRIP_ARTIFACT_DIR");
  if (dir.isEmpty()) dir = QStringLiteral(ROPEGRIP_TEST_ARTIFACT_DIR);
  QDir().mkpath(dir);
  return QDir(dir).filePath(name);
}

std::string synthetic_recording() {
  const std::string path = temp_file("grasp", ".csv");
  record::CsvRecorder rec;
  record::RecordingMetadata m;
  m.date = "2026-12-14T10:00:00Z";
  m.source = "synthetic";
  m.config = "none";
  m.firmware_version = "ropegrip-0.1.0";
  rec.open(path, m);
  for (int k = 0; k < 1500; ++k) {
    const p::Telemetry t = testing::synthetic_telemetry(k);
    rec.write_telemetry(0.001 * k, static_cast<std::uint16_t>(2 * k), t);
    rec.write_truth(0.001 * k, static_cast<std::uint16_t>(2 * k + 1), testing::synthetic_truth(t));
  }
  rec.close();
  return path;
}

int pixels_near(const QImage& image, QColor colour) {
  int n = 0;
  for (int y = 0; y < image.height(); y += 2) {
    for (int x = 0; x < image.width(); x += 2) {
      const QColor c = image.pixelColor(x, y);
      n += std::abs(c.red() - colour.red()) + std::abs(c.green() - colour.green()) +
                       std::abs(c.blue() - colour.blue()) <=
                   30
               ? 1
               : 0;
    }
  }
  return n;
}

void expect_not_blank(const QImage& image) {
  ASSERT_FALSE(image.isNull());
  EXPECT_GE(image.width(), 800);
  std::set<QRgb> colours;
  for (int y = 0; y < image.height(); y += 4)
    for (int x = 0; x < image.width(); x += 4) colours.insert(image.pixel(x, y) & 0xffffff);
  EXPECT_GT(colours.size(), 100u);
  // The first series' colour (the estimates) is drawn.
  EXPECT_GT(pixels_near(image, charts::series_colour(0)), 200);
}

TEST(MainWindow, ScreenshotOfAReplayedGraspIsNotBlank) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  w.show();
  const std::string csv = synthetic_recording();
  QString why;
  ASSERT_TRUE(w.replay_file(QString::fromStdString(csv), &why)) << why.toStdString();
  EXPECT_EQ(w.model().samples().size(), 1500u);
  EXPECT_TRUE(w.model().has_actual());
  EXPECT_TRUE(w.log_text().contains(QStringLiteral("replayed 3000 frames")));
  QTest::qWait(50);
  const QImage shot = w.screenshot();
  const QString path = artifact(QStringLiteral("studio_replay.png"));
  ASSERT_TRUE(shot.save(path, "PNG")) << path.toStdString();
  expect_not_blank(shot);
  std::remove(csv.c_str());

  const std::string png = temp_file("figures", ".png");
  ASSERT_TRUE(w.export_png(QString::fromStdString(png), &why)) << why.toStdString();
  EXPECT_FALSE(QImage(QString::fromStdString(png)).isNull());
  std::remove(png.c_str());
  EXPECT_FALSE(w.export_png(QStringLiteral("/nonexistent/dir/f.png"), &why));
  EXPECT_TRUE(why.contains(QStringLiteral("/nonexistent/dir/f.png")));
}

TEST(MainWindow, RefusesABadRecordingAndKeepsWhatItShows) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  const std::string csv = synthetic_recording();
  ASSERT_TRUE(w.replay_file(QString::fromStdString(csv)));
  const std::string bad = temp_file("bad", ".csv");
  std::ofstream(bad) << "# ropegrip studio recording\n# format_version: 1\nnot,the,columns\n";
  QString why;
  EXPECT_FALSE(w.replay_file(QString::fromStdString(bad), &why));
  EXPECT_TRUE(why.contains(QStringLiteral(":3: column 1 = 'not': expected 'host_time_s'")))
      << why.toStdString();
  EXPECT_EQ(w.model().samples().size(), 1500u);
  EXPECT_TRUE(w.log_text().contains(QStringLiteral("expected 'host_time_s'")));
  std::remove(csv.c_str());
  std::remove(bad.c_str());
}

TEST(MainWindow, ShowsALiveLinkAndStopsOnEscapeAndSpace) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  w.show();
  testing::FakeDevice device;
  testing::FakeGripper gripper(device);
  gripper.answer = [&](const p::Frame& f) {
    if (f.header.type == p::MessageType::kHello) {
      gripper.send(testing::device_hello());
    } else if (f.header.type != p::MessageType::kAck) {
      gripper.ack(f.header.sequence);
    }
  };
  w.client().open_link(&device);
  ASSERT_EQ(w.client().state(), link::LinkState::kConnected);
  for (int k = 0; k < 400; ++k) {
    const p::Telemetry t = testing::synthetic_telemetry(k);
    gripper.send(t);
    gripper.send(testing::synthetic_truth(t));
  }
  EXPECT_EQ(w.model().samples().size(), 400u);
  QTest::qWait(1100);  // one status update
  EXPECT_TRUE(w.status_text().startsWith(QStringLiteral("connected | ")))
      << w.status_text().toStdString();
  EXPECT_TRUE(w.status_text().contains(QStringLiteral("dropped 0 · errors 0")))
      << w.status_text().toStdString();
  EXPECT_TRUE(w.log_text().contains(QStringLiteral("state closing → contact")));
  const QImage shot = w.screenshot();
  ASSERT_TRUE(shot.save(artifact(QStringLiteral("studio_live_fake.png")), "PNG"));
  expect_not_blank(shot);

  const int before = gripper.count(p::MessageType::kStop);
  QTest::keyClick(&w, Qt::Key_Escape);
  EXPECT_EQ(gripper.count(p::MessageType::kStop), before + 1);
  QTest::keyClick(QApplication::focusWidget() ? QApplication::focusWidget() : &w, Qt::Key_Space);
  EXPECT_EQ(gripper.count(p::MessageType::kStop), before + 2);
  EXPECT_TRUE(w.log_text().contains(QStringLiteral("EMERGENCY STOP confirmed")));
  // Ctrl+G starts a grasp with the panel's values (force limit, 10 N).
  QTest::keyClick(&w, Qt::Key_G, Qt::ControlModifier);
  ASSERT_EQ(gripper.count(p::MessageType::kStartGrasp), 1);
  w.client().close_link();
}

TEST(MainWindow, UploadsTheTablesBuiltFromAGripperConfigAndRefusesAFileThatIsNoBlob) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  testing::FakeDevice device;
  testing::FakeGripper gripper(device);
  gripper.answer = [&](const p::Frame& f) {
    if (f.header.type == p::MessageType::kHello) {
      gripper.send(testing::device_hello());
    } else if (f.header.type != p::MessageType::kAck) {
      gripper.ack(f.header.sequence);
    }
  };
  w.client().open_link(&device);
  ASSERT_EQ(w.client().state(), link::LinkState::kConnected);

  // A gripper config: its tables are built (off the UI thread) and sent.
  const std::string config = temp_file("gripper", ".toml");
  std::ofstream(config) << ropegrip::model::preset_text("paper");
  QSignalSpy done(&w, &MainWindow::tableSourceDone);
  QSignalSpy uploaded(&w.client(), &link::LinkClient::tableUploadFinished);
  w.upload_tables_from(QString::fromStdString(config));
  ASSERT_TRUE(done.wait(120000));
  EXPECT_TRUE(done.at(0).at(0).toBool()) << done.at(0).at(1).toString().toStdString();
  ASSERT_TRUE(uploaded.count() > 0 || uploaded.wait(30000));
  EXPECT_TRUE(uploaded.at(0).at(0).toBool()) << uploaded.at(0).at(1).toString().toStdString();
  // Exactly the generator's blob, in order, then one commit.
  const std::vector<std::uint8_t> expected =
      sensing::tables_blob(sensing::build_sensing_tables(ropegrip::model::load_preset("paper")));
  QByteArray sent;
  for (const auto& r : gripper.received) {
    if (r.header.type != p::MessageType::kTableChunk) continue;
    p::TableChunk chunk;
    ASSERT_EQ(p::decode_body(reinterpret_cast<const std::uint8_t*>(r.body.constData()),
                             static_cast<std::size_t>(r.body.size()), &chunk),
              p::Status::kOk);
    ASSERT_EQ(chunk.offset, static_cast<std::uint32_t>(sent.size()));
    sent.append(reinterpret_cast<const char*>(chunk.data.data()), chunk.data_bytes);
  }
  EXPECT_EQ(sent, QByteArray(reinterpret_cast<const char*>(expected.data()),
                             static_cast<qsizetype>(expected.size())));
  EXPECT_EQ(gripper.count(p::MessageType::kTableCommit), 1);

  // A file that is no blob is refused before anything goes out.
  const std::string junk = temp_file("junk", ".bin");
  std::ofstream(junk) << "not a table";
  const int chunks = gripper.count(p::MessageType::kTableChunk);
  w.upload_tables_from(QString::fromStdString(junk));
  ASSERT_TRUE(done.wait(30000));
  EXPECT_FALSE(done.at(1).at(0).toBool());
  EXPECT_TRUE(
      done.at(1).at(1).toString().contains(QStringLiteral("is not a valid sensing-table blob")))
      << done.at(1).at(1).toString().toStdString();
  EXPECT_EQ(gripper.count(p::MessageType::kTableChunk), chunks);
  w.client().close_link();
}

}  // namespace
}  // namespace ropegrip::studio::app
