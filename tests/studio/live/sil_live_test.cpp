// The studio against the virtual gripper, live: the main window starts
// ropegrip-sil on a pty, opens it as a serial port, handshakes, records, runs
// a grasp to the force limit at the link's full telemetry rate (1 kHz), and
// then checks that no frame was lost (sequence numbers, the SIL's own drop
// count), that the plotted series are the recorded ones (CSV → replay gives
// the same figures), and that they agree with the SIL's own plant_truth.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <QtCore/QDir>
#include <QtCore/QFile>
#include <QtCore/QRegularExpression>
#include <QtGui/QImage>
#include <QtTest/QSignalSpy>
#include <QtTest/QTest>
#include <QtWidgets/QApplication>
#include <cmath>
#include <cstdio>

#include "../support/widgets_app.hpp"
#include "ropegrip/studio/app/main_window.hpp"
#include "ropegrip/studio/plots/session_charts.hpp"
#include "ropegrip/studio/record/csv_recording.hpp"

namespace ropegrip::studio::app {
namespace {

namespace p = ropegrip::protocol;
using link::LinkState;

QApplication& app() {
  return testing::widgets_app();
}

QString artifact(const QString& name) {
  QString dir = qEnvironmentVariable("ROPEGRIP_ARTIFACT_DIR");
  if (dir.isEmpty()) dir = QStringLiteral(ROPEGRIP_TEST_ARTIFACT_DIR);
  QDir().mkpath(dir);
  return QDir(dir).filePath(name);
}

p::GripperState last_state(const model::SessionModel& m) {
  return m.empty() ? p::GripperState::kIdle : m.samples().back().state;
}

bool same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

TEST(SilLive, GraspAtFullRateWithNoLostFrameRecordedAndPlotted) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  w.show();
  VirtualGripperOptions o;
  o.program = QStringLiteral(ROPEGRIP_SIL_PROGRAM);
  o.diameter_mm = 90.0;
  o.contact_node = 13;
  o.seed = 1;
  o.telemetry_every = 1;  // 1 kHz: the link's full rate
#ifdef ROPEGRIP_SIL_FAST
  // Under the sanitizers the studio runs several times slower than in a
  // release build and cannot draw at 1 kHz in real time; the SIL then waits
  // for it (--fast: no frame dropped by design), and the test checks the
  // same path for memory errors. The real-time claim is the release build's.
  o.fast = true;
#endif
  w.connect_virtual_gripper(o);
  ASSERT_TRUE(QTest::qWaitFor([&] { return w.client().state() == LinkState::kConnected; }, 20000))
      << w.client().state_message().toStdString() << "\n"
      << w.log_text().toStdString();
  EXPECT_EQ(w.client().peer().protocol_version, p::kProtocolVersion);
  EXPECT_TRUE(w.client().peer_firmware().startsWith(QStringLiteral("ropegrip-")));

  // Homing first (the SIL boots short of the open limit), then idle.
  ASSERT_TRUE(QTest::qWaitFor(
      [&] { return !w.model().empty() && last_state(w.model()) == p::GripperState::kIdle; }, 20000))
      << w.log_text().toStdString();

  const std::string csv = QDir::temp()
                              .filePath(QStringLiteral("ropegrip_sil_live_%1.csv").arg(::getpid()))
                              .toStdString();
  QString why;
  ASSERT_TRUE(w.start_recording(QString::fromStdString(csv), &why)) << why.toStdString();
  const std::uint64_t telemetry_before = w.model().counters().telemetry;
  // The studio may have joined the stream mid-frame (the SIL writes from
  // boot): that frame's plant_truth then had no telemetry. The claim is for
  // every frame since the recording began.
  const std::uint64_t unmatched_before = w.model().counters().unmatched_truth;

  QSignalSpy done(&w.client(), &link::LinkClient::commandFinished);
  const auto seq = w.client().start_grasp_to_force(10.0f, 10.0f);
  ASSERT_TRUE(seq.has_value()) << w.client().last_error().toStdString();
  ASSERT_TRUE(QTest::qWaitFor([&] { return !done.isEmpty(); }, 2000));
  ASSERT_TRUE(done.at(0).at(2).toBool()) << done.at(0).at(3).toString().toStdString() << "\n"
                                         << w.log_text().toStdString();
  // Mid-grasp, for the CI artifact: 0.3 s into contact (of about 0.6 s), or
  // as contact ends if it was shorter. Taken from the stream, not by polling
  // the window: a loaded machine decodes in long bursts and a poll may fall
  // only before and after the contact phase.
  bool shot_taken = false;
  int contact_frames = 0;
  QObject shooter;  // ends the connection on every way out of this test
  QObject::connect(
      &w.client().reader(), &link::LinkReader::telemetryReceived, &shooter,
      [&](const p::Telemetry& t, quint16) {
        if (shot_taken) return;
        if (t.state == p::GripperState::kContact) ++contact_frames;
        const bool ended = contact_frames > 0 && t.state != p::GripperState::kContact;
        if (contact_frames < 300 && !ended) return;
        shot_taken = true;
        const QImage shot = w.screenshot();  // the window already has this frame
        EXPECT_TRUE(shot.save(artifact(QStringLiteral("studio_sil_grasp.png")), "PNG"));
      });
  ASSERT_TRUE(QTest::qWaitFor(
      [&] {
        const p::GripperState s = last_state(w.model());
        return s == p::GripperState::kHolding || s == p::GripperState::kFault;
      },
      60000))
      << w.log_text().toStdString();
  ASSERT_EQ(last_state(w.model()), p::GripperState::kHolding) << w.log_text().toStdString();
  QTest::qWait(200);  // some holding
  // Holding still, the fingers estimate the object (docs/sensing.md §7):
  // the studio shows it (a rigid object here).
  EXPECT_TRUE(
      QTest::qWaitFor([&] { return w.object_text().startsWith(QStringLiteral("rigid")); }, 10000))
      << w.object_text().toStdString();
  w.stop_recording();
  const model::SessionModel live = w.model();  // a copy, as recorded
  const link::LinkCounters counters = w.client().reader().counters();
  QImage final_shot = w.screenshot();
  ASSERT_TRUE(final_shot.save(artifact(QStringLiteral("studio_sil_holding.png")), "PNG"));

  // Open the gripper again, then end the SIL: its summary line is its account.
  ASSERT_TRUE(w.client().open_gripper());
  QTest::qWait(100);
  QSignalSpy link_states(&w, &MainWindow::linkStateChanged);
  w.disconnect_link(QStringLiteral("test over"));
  ASSERT_TRUE(QTest::qWaitFor(
      [&] { return w.log_text().contains(QRegularExpression(QStringLiteral("frames dropped"))); },
      5000))
      << w.log_text().toStdString();

  // 1. No lost frame, on either side.
  EXPECT_EQ(counters.decoder.dropped_frames, 0u);
  EXPECT_EQ(counters.decoder.sequence_gaps, 0u);
  EXPECT_EQ(counters.refused(), 0u) << w.log_text().toStdString();
  const QRegularExpression summary(QStringLiteral("tx (\\d+) bytes, (\\d+) frames dropped"));
  const QRegularExpressionMatch m = summary.match(w.log_text());
  ASSERT_TRUE(m.hasMatch()) << w.log_text().toStdString();
  EXPECT_EQ(m.captured(2).toInt(), 0) << "the SIL dropped frames";
  EXPECT_LE(counters.bytes, m.captured(1).toULongLong());
  // Every telemetry had its plant_truth, and the grasp ran at 1 kHz.
  EXPECT_EQ(live.counters().unmatched_truth, unmatched_before) << w.log_text().toStdString();
  EXPECT_LE(live.counters().truths, live.counters().telemetry);
  for (std::size_t k = 1; k < live.samples().size(); ++k)
    ASSERT_EQ(live.samples()[k].t_us - live.samples()[k - 1].t_us, 1000) << "sample " << k;

  // 2. The CSV holds every frame since the recording began and replays into
  // the same series and figures.
  const record::Recording rec = record::read_recording(csv);
  EXPECT_EQ(rec.metadata.firmware_version, w.client().peer_firmware().toStdString());
  EXPECT_EQ(rec.metadata.protocol_version, 1);
  EXPECT_NE(rec.metadata.source.find("virtual gripper"), std::string::npos);
  std::size_t telemetry_rows = 0;
  for (const record::RecordedFrame& f : rec.frames)
    telemetry_rows += f.kind == record::RecordedFrame::Kind::kTelemetry ? 1 : 0;
  EXPECT_EQ(telemetry_rows, live.counters().telemetry - telemetry_before);
  model::SessionModel replayed(live.options());
  record::replay(rec, replayed);
  ASSERT_EQ(replayed.samples().size(), telemetry_rows);
  // The live model holds the whole session (less than its 60 s window).
  ASSERT_GE(live.samples().size(), telemetry_rows);
  const std::size_t offset = live.samples().size() - telemetry_rows;
  // Every recorded telemetry had its plant_truth (the SIL sends it in the
  // same write, right after).
  for (std::size_t k = offset; k < live.samples().size(); ++k)
    ASSERT_TRUE(live.samples()[k].has_truth) << "sample " << k;
  for (std::size_t k = 0; k < telemetry_rows; ++k) {
    const model::Sample& a = live.samples()[offset + k];
    const model::Sample& b = replayed.samples()[k];
    ASSERT_EQ(a.time_us, b.time_us) << k;
    ASSERT_EQ(a.sequence, b.sequence) << k;
    ASSERT_TRUE(same(a.average_n, b.average_n)) << k;
    ASSERT_TRUE(same(a.actual_average_n, b.actual_average_n)) << k;
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(a.fingers[i].force_n, b.fingers[i].force_n) << k;
      ASSERT_EQ(a.fingers[i].node, b.fingers[i].node) << k;
    }
  }
  plots::PlotRange r;
  r.from_s = live.samples()[offset].t_s;
  const charts::ChartSpec plotted = plots::average_chart(live, r);
  plots::PlotRange all;
  const charts::ChartSpec from_csv = plots::average_chart(replayed, all);
  ASSERT_EQ(plotted.series[0].y.size(), from_csv.series[0].y.size());
  EXPECT_EQ(plotted.series[0].y, from_csv.series[0].y);
  EXPECT_EQ(plotted.series[1].y, from_csv.series[1].y);

  // 3. Against the SIL's own account of the grasp (its plant_truth): the
  // grasp reached the limit and the estimate tracks the reference sensor.
  const model::Sample& held = live.samples().back();
  double in_contact = 0.0, count = 0.0;
  for (const model::FingerSample& f : held.fingers) {
    if (f.contact) {
      in_contact += f.force_n;
      count += 1.0;
    }
  }
  ASSERT_GT(count, 0.0);
  EXPECT_GE(in_contact / count, 9.5);
  EXPECT_NEAR(held.average_n, held.actual_average_n, 0.05 * held.actual_average_n);
  for (const model::FingerSample& f : held.fingers)
    EXPECT_NEAR(f.force_n, f.reference_force_n, 0.1 * f.reference_force_n + 0.2);
  std::size_t contacts = 0;
  for (const model::LogEntry& e : live.log())
    contacts += e.kind == model::LogEntry::Kind::kEvent && e.event.kind == p::EventKind::kContact;
  EXPECT_GE(contacts, 1u);  // the firmware's contact event(s)
  for (const model::FingerSample& f : held.fingers) {
    EXPECT_EQ(f.contact, 1);
    EXPECT_GE(f.node, 10);  // a contact node (DESIGN.md §2.1)
    EXPECT_LE(f.node, 16);
  }
  EXPECT_TRUE(shot_taken);  // mid-grasp
  EXPECT_GT(contact_frames, 0);
  // The recording is a CI artifact too (docs/studio.md replays it).
  const QString kept = artifact(QStringLiteral("studio_sil_grasp.csv"));
  QFile::remove(kept);
  EXPECT_TRUE(QFile::copy(QString::fromStdString(csv), kept));
  std::remove(csv.c_str());
}

TEST(SilLive, SaysSoWhenTheVirtualGripperEnds) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  VirtualGripperOptions o;
  o.program = QStringLiteral(ROPEGRIP_SIL_PROGRAM);
  w.connect_virtual_gripper(o);
  ASSERT_TRUE(QTest::qWaitFor([&] { return w.client().state() == LinkState::kConnected; }, 20000))
      << w.log_text().toStdString();
  // The SIL dies behind the studio's back (by its pid): the port vanishes.
  const qint64 pid = w.virtual_gripper().process_id();
  ASSERT_GT(pid, 0);
  ASSERT_EQ(::kill(static_cast<pid_t>(pid), SIGKILL), 0);
  ASSERT_TRUE(QTest::qWaitFor([&] { return w.client().state() == LinkState::kLost; }, 5000))
      << w.client().state_message().toStdString();
  EXPECT_FALSE(w.client().state_message().isEmpty());
  EXPECT_FALSE(w.client().stop().has_value());
  EXPECT_TRUE(w.client().last_error().contains(QStringLiteral("not connected")));
}

TEST(SilLive, NamesAProgramThatIsNotThere) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  VirtualGripperOptions o;
  o.program = QStringLiteral("/nonexistent/ropegrip-sil");
  w.connect_virtual_gripper(o);
  ASSERT_TRUE(QTest::qWaitFor(
      [&] { return w.log_text().contains(QStringLiteral("cannot start the virtual gripper")); },
      5000))
      << w.log_text().toStdString();
  EXPECT_NE(w.client().state(), LinkState::kConnected);
}

}  // namespace
}  // namespace ropegrip::studio::app
