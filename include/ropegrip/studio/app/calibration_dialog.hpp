// The studio's calibration (issue 8 item 1; docs/calibration.md): pick the
// recordings of calibration grasps, fit the TPU modulus on them (with the
// reference force of their plant_truth or the object's sensor, or
// reference-free against an object of known stiffness), review the fit,
// save the calibrated config, and hand it to "Upload tables". The fit is
// the library's (`ropegrip calibrate` runs the same), off the UI thread.
#pragma once

#include <QtCore/QString>
#include <QtCore/QStringList>
#include <QtCore/QThread>
#include <QtWidgets/QDialog>
#include <optional>

#include "ropegrip/calibration/calibration.hpp"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLineEdit;
class QListWidget;
class QPlainTextEdit;
class QPushButton;

namespace ropegrip::studio::app {

class CalibrationDialog : public QDialog {
  Q_OBJECT

 public:
  enum class Mode { kReferenceForce = 0, kKnownStiffness = 1, kKnownDiameter = 2 };

  explicit CalibrationDialog(QWidget* parent = nullptr);
  ~CalibrationDialog() override;

  void add_recording(const QString& path);
  QStringList recordings() const;
  // Empty: the paper preset (the virtual gripper's default).
  void set_config_path(const QString& path);
  // `value`: the object's stiffness (N/mm) or diameter (mm) for those modes.
  void set_mode(Mode mode, double value = 0.0);
  // With a reference force: also fit the rope's effective pulley radius
  // (docs/calibration.md "The pulley radius").
  void set_fit_pulley_radius(bool on);
  // With a reference force: also each finger's own modulus (recordings of
  // one gripper; docs/calibration.md "One gripper, finger by finger").
  void set_fit_per_finger(bool on);
  // Starts the fit (false and a reason if one is running or the input is
  // incomplete); fitFinished says how it ended.
  bool start_fit(QString* why = nullptr);
  bool fitting() const { return worker_ != nullptr; }
  const std::optional<calibration::ModulusFit>& fit() const { return fit_; }
  QString result_text() const;
  // Writes the calibrated config (the input's text with the new modulus).
  bool save_config(const QString& path, QString* why);
  QString saved_path() const { return saved_path_; }

 signals:
  void fitFinished(bool ok, const QString& message);
  // "Upload to the gripper": the saved config, for MainWindow::upload_tables_from.
  void uploadRequested(const QString& config_path);

 private:
  void on_fit_done(bool ok, const QString& message, const calibration::ModulusFit& fit,
                   const QString& config_text, const QString& config_source);
  void update_controls();

  QListWidget* list_ = nullptr;
  QLineEdit* config_edit_ = nullptr;
  QComboBox* mode_combo_ = nullptr;
  QDoubleSpinBox* stiffness_spin_ = nullptr;
  QDoubleSpinBox* diameter_spin_ = nullptr;
  QCheckBox* pulley_check_ = nullptr;
  QCheckBox* per_finger_check_ = nullptr;
  QPushButton* fit_button_ = nullptr;
  QPushButton* save_button_ = nullptr;
  QPushButton* upload_button_ = nullptr;
  QPlainTextEdit* result_ = nullptr;
  QThread* worker_ = nullptr;
  std::optional<calibration::ModulusFit> fit_;
  QString fit_config_text_;  // the TOML the fit started from
  QString fit_config_source_;
  QString saved_path_;
};

}  // namespace ropegrip::studio::app
