// The studio's calibration dialog (docs/calibration.md "In the studio"):
// studio recordings of grasps on a twin 15 % stiffer than the config are
// fitted, reviewed, saved and handed to the upload; bad input is named.
#include "ropegrip/studio/app/calibration_dialog.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <QtCore/QDir>
#include <QtTest/QSignalSpy>
#include <QtTest/QTest>
#include <QtWidgets/QApplication>
#include <QtWidgets/QCheckBox>
#include <QtWidgets/QDoubleSpinBox>
#include <QtWidgets/QPushButton>
#include <string>

#include "../support/widgets_app.hpp"
#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/studio/app/main_window.hpp"
#include "ropegrip/studio/record/csv_recording.hpp"
#include "ropegrip/twin/gripper_twin.hpp"

namespace ropegrip::studio::app {
namespace {

namespace p = ropegrip::protocol;

QApplication& app() {
  return testing::widgets_app();
}

QString temp_path(const QString& name) {
  return QDir::temp().filePath(QStringLiteral("ropegrip_cal_%1_%2").arg(::getpid()).arg(name));
}

// A studio recording of one twin grasp: telemetry and plant_truth every
// 1 ms tick, as the studio records the virtual gripper.
QString record_grasp(const twin::GraspCase& g, const QString& name) {
  const twin::GraspRun run = twin::simulate_grasp(ropegrip::model::load_preset("paper"), g);
  const QString path = temp_path(name);
  record::CsvRecorder rec;
  record::RecordingMetadata meta;
  meta.source = "twin (test)";
  rec.open(path.toStdString(), meta);
  std::uint16_t seq = 0;
  for (std::size_t k = 0; k < run.samples.size(); ++k) {
    const twin::TwinSample& s = run.samples[k];
    p::Telemetry t;
    t.time_us = static_cast<std::uint32_t>(1000000 + 1000 * k);
    t.state = p::GripperState::kClosing;
    t.microsteps = static_cast<std::int32_t>(s.microsteps);
    p::PlantTruth truth;
    truth.time_us = t.time_us;
    for (int i = 0; i < 3; ++i) {
      const twin::FingerSample& f = s.fingers[static_cast<std::size_t>(i)];
      t.fingers[static_cast<std::size_t>(i)].adc_code = static_cast<std::uint16_t>(f.adc_code);
      truth.fingers[static_cast<std::size_t>(i)].reference_force_n =
          static_cast<float>(f.reference_force_n);
      truth.fingers[static_cast<std::size_t>(i)].true_force_n = static_cast<float>(f.true_force_n);
    }
    rec.write_telemetry(1e-3 * static_cast<double>(k), seq++, t);
    rec.write_truth(1e-3 * static_cast<double>(k), seq++, truth);
  }
  rec.close();
  return path;
}

QPushButton* button(QWidget& w, const QString& text) {
  for (QPushButton* b : w.findChildren<QPushButton*>())
    if (b->text() == text) return b;
  return nullptr;
}

TEST(CalibrationDialog, FitsStudioRecordingsSavesTheConfigAndHandsItToTheUpload) {
  app();
  CalibrationDialog d;
  for (const auto& [diameter, node, seed] : {std::tuple{85.0, 12, 11}, {95.0, 14, 12}}) {
    twin::GraspCase g;
    g.diameter_mm = diameter;
    g.contact_node = node;
    g.seed = static_cast<std::uint64_t>(seed);
    g.modulus_error = 0.15;
    d.add_recording(record_grasp(g, QStringLiteral("d%1.csv").arg(diameter)));
  }
  ASSERT_EQ(d.recordings().size(), 2);
  QSignalSpy done(&d, &CalibrationDialog::fitFinished);
  QString why;
  ASSERT_TRUE(d.start_fit(&why)) << why.toStdString();
  EXPECT_TRUE(d.fitting());
  EXPECT_FALSE(d.start_fit(&why));  // one at a time
  EXPECT_EQ(why, QStringLiteral("a fit is running"));
  ASSERT_TRUE(done.wait(300000));
  ASSERT_TRUE(done.at(0).at(0).toBool()) << done.at(0).at(1).toString().toStdString();
  ASSERT_TRUE(d.fit().has_value());
  std::printf("%s", d.result_text().toStdString().c_str());
  EXPECT_NEAR(d.fit()->factor, 1.15, 0.02 * 1.15);
  EXPECT_TRUE(d.result_text().contains(QStringLiteral("TPU modulus: 35.000 MPa -> ")));
  EXPECT_TRUE(d.result_text().contains(QStringLiteral("reference - model estimate")));

  // Save, then "Upload to the gripper" hands the saved config on.
  QPushButton* upload = button(d, QStringLiteral("Upload to the gripper"));
  ASSERT_NE(upload, nullptr);
  EXPECT_FALSE(upload->isEnabled());  // nothing saved yet
  const QString out = temp_path(QStringLiteral("calibrated.toml"));
  ASSERT_TRUE(d.save_config(out, &why)) << why.toStdString();
  const ropegrip::model::GripperConfig saved =
      ropegrip::model::load_gripper_config(out.toStdString());
  EXPECT_NEAR(saved.material.youngs_modulus_mpa, 35.0 * d.fit()->factor, 1e-3);
  EXPECT_TRUE(upload->isEnabled());
  QSignalSpy uploads(&d, &CalibrationDialog::uploadRequested);
  upload->click();
  ASSERT_EQ(uploads.count(), 1);
  EXPECT_EQ(uploads.at(0).at(0).toString(), out);
  EXPECT_FALSE(d.save_config(QStringLiteral("/nonexistent-dir/x.toml"), &why));
  EXPECT_TRUE(why.contains(QStringLiteral("/nonexistent-dir/x.toml: cannot write")))
      << why.toStdString();

  // Again with the pulley radius: fitted, shown, and saved with the modulus.
  EXPECT_FALSE(d.fit()->pulley_radius_fitted);
  d.set_fit_pulley_radius(true);
  ASSERT_TRUE(d.start_fit(&why)) << why.toStdString();
  ASSERT_TRUE(done.wait(300000));
  ASSERT_TRUE(done.at(1).at(0).toBool()) << done.at(1).at(1).toString().toStdString();
  ASSERT_TRUE(d.fit().has_value());
  EXPECT_TRUE(d.fit()->pulley_radius_fitted);
  EXPECT_TRUE(
      d.result_text().contains(QStringLiteral("pulley radius (the rope's effective radius)")))
      << d.result_text().toStdString();
  const QString both = temp_path(QStringLiteral("calibrated_pulley.toml"));
  ASSERT_TRUE(d.save_config(both, &why)) << why.toStdString();
  EXPECT_NEAR(ropegrip::model::load_gripper_config(both.toStdString()).rope.pulley_radius_mm,
              d.fit()->pulley_radius_mm, 1e-4);

  // And each finger (the twin's recordings above are of different grippers,
  // so the factors are only near 1 here: the path is what is checked).
  d.set_fit_pulley_radius(false);
  d.set_fit_per_finger(true);
  ASSERT_TRUE(d.start_fit(&why)) << why.toStdString();
  ASSERT_TRUE(done.wait(300000));
  ASSERT_TRUE(done.at(2).at(0).toBool()) << done.at(2).at(1).toString().toStdString();
  ASSERT_TRUE(d.fit()->per_finger_fitted);
  EXPECT_TRUE(d.result_text().contains(QStringLiteral("each finger's modulus over it")))
      << d.result_text().toStdString();
  const QString per_finger = temp_path(QStringLiteral("calibrated_per_finger.toml"));
  ASSERT_TRUE(d.save_config(per_finger, &why)) << why.toStdString();
  const auto factors = ropegrip::model::load_gripper_config(per_finger.toStdString())
                           .material.finger_modulus_factors;
  for (std::size_t f = 0; f < 3; ++f) {
    EXPECT_NEAR(factors[f], d.fit()->finger_modulus_factors[f], 1e-4) << f;
    EXPECT_NEAR(factors[f], 1.0, 0.1) << f;
  }
}

TEST(CalibrationDialog, NamesWhatIsMissingOrWrongAndKeepsNoFit) {
  app();
  CalibrationDialog d;
  QString why;
  EXPECT_FALSE(d.start_fit(&why));
  EXPECT_TRUE(why.startsWith(QStringLiteral("no recordings")));
  QString why_save;
  EXPECT_FALSE(d.save_config(temp_path(QStringLiteral("none.toml")), &why_save));
  EXPECT_EQ(why_save, QStringLiteral("no fit to save yet"));
  // A file that is no grasp log: the fit ends with the reader's message.
  const QString bad = temp_path(QStringLiteral("bad.csv"));
  {
    QFile f(bad);
    ASSERT_TRUE(f.open(QIODevice::WriteOnly));
    f.write("time_s,microsteps\n0,0\n");
  }
  d.add_recording(bad);
  d.add_recording(bad);  // once only
  EXPECT_EQ(d.recordings().size(), 1);
  QSignalSpy done(&d, &CalibrationDialog::fitFinished);
  ASSERT_TRUE(d.start_fit(&why));
  ASSERT_TRUE(done.wait(30000));
  EXPECT_FALSE(done.at(0).at(0).toBool());
  EXPECT_TRUE(done.at(0).at(1).toString().contains(QStringLiteral("no column 'f1_adc_code'")))
      << done.at(0).at(1).toString().toStdString();
  EXPECT_TRUE(d.result_text().startsWith(QStringLiteral("calibration failed: ")));
  EXPECT_FALSE(d.fit().has_value());
  // The known-stiffness mode on the same file: still named, no crash; the
  // pulley radius and the per-finger fit need a reference force, so they
  // are not offered there.
  d.set_mode(CalibrationDialog::Mode::kKnownStiffness, 2.0);
  const auto boxes = d.findChildren<QCheckBox*>();
  ASSERT_EQ(boxes.size(), 2);
  for (const QCheckBox* box : boxes) EXPECT_FALSE(box->isEnabled()) << box->text().toStdString();
  ASSERT_TRUE(d.start_fit(&why));
  ASSERT_TRUE(done.wait(30000));
  EXPECT_FALSE(done.at(1).at(0).toBool());
  // The known-diameter mode too; only its own input is enabled.
  d.set_mode(CalibrationDialog::Mode::kKnownDiameter, 90.0);
  for (const QCheckBox* box : boxes) EXPECT_FALSE(box->isEnabled()) << box->text().toStdString();
  const auto spins = d.findChildren<QDoubleSpinBox*>();
  ASSERT_EQ(spins.size(), 2);
  EXPECT_NE(spins[0]->isEnabled(), spins[1]->isEnabled());
  ASSERT_TRUE(d.start_fit(&why));
  ASSERT_TRUE(done.wait(30000));
  EXPECT_FALSE(done.at(2).at(0).toBool());
  EXPECT_TRUE(done.at(2).at(1).toString().contains(QStringLiteral("no column 'f1_adc_code'")))
      << done.at(2).at(1).toString().toStdString();
  // A config that does not parse is named too.
  d.set_mode(CalibrationDialog::Mode::kReferenceForce);
  d.set_config_path(QStringLiteral("/nonexistent.toml"));
  ASSERT_TRUE(d.start_fit(&why));
  ASSERT_TRUE(done.wait(30000));
  EXPECT_TRUE(done.at(3).at(1).toString().contains(QStringLiteral("/nonexistent.toml")));
}

TEST(CalibrationDialog, TheMainWindowOffersTheSessionsRecordings) {
  app();
  MainWindow w;
  w.set_quiet_errors(true);
  const QString path = temp_path(QStringLiteral("session.csv"));
  QString why;
  ASSERT_TRUE(w.start_recording(path, &why)) << why.toStdString();
  w.stop_recording();
  CalibrationDialog* d = w.open_calibration();
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->recordings(), QStringList{path});
  EXPECT_EQ(w.open_calibration(), d);  // one dialog
  // Recordings made while it is open join it.
  const QString second = temp_path(QStringLiteral("session2.csv"));
  ASSERT_TRUE(w.start_recording(second, &why)) << why.toStdString();
  w.stop_recording();
  EXPECT_EQ(d->recordings(), (QStringList{path, second}));
}

}  // namespace
}  // namespace ropegrip::studio::app
