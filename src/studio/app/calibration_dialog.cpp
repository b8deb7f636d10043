#include "ropegrip/studio/app/calibration_dialog.hpp"

#include <QtCore/QFile>
#include <QtCore/QFileInfo>
#include <QtWidgets/QCheckBox>
#include <QtWidgets/QComboBox>
#include <QtWidgets/QDoubleSpinBox>
#include <QtWidgets/QFileDialog>
#include <QtWidgets/QFormLayout>
#include <QtWidgets/QHBoxLayout>
#include <QtWidgets/QLineEdit>
#include <QtWidgets/QListWidget>
#include <QtWidgets/QPlainTextEdit>
#include <QtWidgets/QPushButton>
#include <QtWidgets/QVBoxLayout>
#include <exception>
#include <string>
#include <vector>

#include "ropegrip/model/gripper_config.hpp"

namespace ropegrip::studio::app {

CalibrationDialog::CalibrationDialog(QWidget* parent) : QDialog(parent) {
  setWindowTitle(QStringLiteral("Calibrate the TPU modulus"));
  auto* v = new QVBoxLayout(this);
  list_ = new QListWidget;
  list_->setToolTip(
      QStringLiteral("studio recordings (telemetry every 1 tick) or ropegrip simulate / "
                     "experiment logs of calibration grasps"));
  v->addWidget(list_);
  auto* files = new QHBoxLayout;
  auto* add = new QPushButton(QStringLiteral("Add recordings…"));
  auto* remove = new QPushButton(QStringLiteral("Remove"));
  files->addWidget(add);
  files->addWidget(remove);
  files->addStretch();
  v->addLayout(files);
  connect(add, &QPushButton::clicked, this, [this] {
    for (const QString& p :
         QFileDialog::getOpenFileNames(this, QStringLiteral("Calibration grasps"), {},
                                       QStringLiteral("Grasp recordings (*.csv);;All files (*)")))
      add_recording(p);
  });
  connect(remove, &QPushButton::clicked, this, [this] {
    delete list_->takeItem(list_->currentRow());
    update_controls();
  });

  auto* form = new QFormLayout;
  config_edit_ = new QLineEdit;
  config_edit_->setPlaceholderText(QStringLiteral("the paper preset"));
  form->addRow(QStringLiteral("Config to calibrate"), config_edit_);
  mode_combo_ = new QComboBox;
  mode_combo_->addItem(QStringLiteral("reference force (the object's force sensor)"));
  mode_combo_->addItem(QStringLiteral("known object stiffness (no force sensor)"));
  mode_combo_->addItem(
      QStringLiteral("rigid object of known diameter (no force sensor; pulley radius only)"));
  form->addRow(QStringLiteral("Reference"), mode_combo_);
  stiffness_spin_ = new QDoubleSpinBox;
  stiffness_spin_->setRange(0.1, 100.0);
  stiffness_spin_->setDecimals(2);
  stiffness_spin_->setValue(2.0);
  stiffness_spin_->setSuffix(QStringLiteral(" N/mm"));
  form->addRow(QStringLiteral("Object stiffness"), stiffness_spin_);
  diameter_spin_ = new QDoubleSpinBox;
  diameter_spin_->setRange(10.0, 300.0);
  diameter_spin_->setDecimals(1);
  diameter_spin_->setValue(90.0);
  diameter_spin_->setSuffix(QStringLiteral(" mm"));
  form->addRow(QStringLiteral("Object diameter"), diameter_spin_);
  pulley_check_ = new QCheckBox(QStringLiteral("also fit the rope's effective pulley radius"));
  pulley_check_->setToolTip(
      QStringLiteral("Needs the reference force; poorly determined with few grasps (about 2 % "
                     "with six): leave it off if the radius is known."));
  form->addRow(QStringLiteral("Pulley radius"), pulley_check_);
  per_finger_check_ = new QCheckBox(QStringLiteral("also fit each finger's own modulus"));
  per_finger_check_->setToolTip(
      QStringLiteral("Needs the reference force and recordings of one gripper (printed fingers "
                     "differ by a few per cent): material.finger_modulus_factors."));
  form->addRow(QStringLiteral("Per finger"), per_finger_check_);
  v->addLayout(form);
  connect(mode_combo_, &QComboBox::currentIndexChanged, this, [this] { update_controls(); });

  result_ = new QPlainTextEdit;
  result_->setReadOnly(true);
  result_->setPlaceholderText(QStringLiteral("the fit appears here"));
  v->addWidget(result_);
  auto* actions = new QHBoxLayout;
  fit_button_ = new QPushButton(QStringLiteral("Fit"));
  save_button_ = new QPushButton(QStringLiteral("Save config…"));
  upload_button_ = new QPushButton(QStringLiteral("Upload to the gripper"));
  actions->addWidget(fit_button_);
  actions->addWidget(save_button_);
  actions->addWidget(upload_button_);
  v->addLayout(actions);
  connect(fit_button_, &QPushButton::clicked, this, [this] {
    QString why;
    if (!start_fit(&why)) result_->setPlainText(why);
  });
  connect(save_button_, &QPushButton::clicked, this, [this] {
    const QString path = QFileDialog::getSaveFileName(this, QStringLiteral("Calibrated config"),
                                                      QStringLiteral("calibrated.toml"),
                                                      QStringLiteral("Gripper configs (*.toml)"));
    if (path.isEmpty()) return;
    QString why;
    if (!save_config(path, &why)) result_->appendPlainText(why);
  });
  connect(upload_button_, &QPushButton::clicked, this,
          [this] { emit uploadRequested(saved_path_); });
  update_controls();
  resize(620, 480);
}

CalibrationDialog::~CalibrationDialog() {
  // The worker posts its result to this dialog: it must end first.
  if (worker_ != nullptr) worker_->wait();
}

void CalibrationDialog::add_recording(const QString& path) {
  if (path.isEmpty() || !list_->findItems(path, Qt::MatchExactly).isEmpty()) return;
  list_->addItem(path);
  update_controls();
}

QStringList CalibrationDialog::recordings() const {
  QStringList out;
  for (int i = 0; i < list_->count(); ++i) out << list_->item(i)->text();
  return out;
}

void CalibrationDialog::set_config_path(const QString& path) {
  config_edit_->setText(path);
}

void CalibrationDialog::set_mode(Mode mode, double value) {
  mode_combo_->setCurrentIndex(static_cast<int>(mode));
  if (mode == Mode::kKnownStiffness) stiffness_spin_->setValue(value);
  if (mode == Mode::kKnownDiameter) diameter_spin_->setValue(value);
  update_controls();
}

void CalibrationDialog::set_fit_pulley_radius(bool on) {
  pulley_check_->setChecked(on);
}

void CalibrationDialog::set_fit_per_finger(bool on) {
  per_finger_check_->setChecked(on);
}

QString CalibrationDialog::result_text() const {
  return result_->toPlainText();
}

bool CalibrationDialog::start_fit(QString* why) {
  const auto refuse = [why](const QString& text) {
    if (why) *why = text;
    return false;
  };
  if (worker_ != nullptr) return refuse(QStringLiteral("a fit is running"));
  const QStringList paths = recordings();
  if (paths.isEmpty()) return refuse(QStringLiteral("no recordings: add calibration grasps"));
  const QString config_path = config_edit_->text().trimmed();
  const bool known = mode_combo_->currentIndex() == static_cast<int>(Mode::kKnownStiffness);
  const bool pipe = mode_combo_->currentIndex() == static_cast<int>(Mode::kKnownDiameter);
  const double k = stiffness_spin_->value();
  const double diameter_mm = diameter_spin_->value();
  const bool pulley = !known && !pipe && pulley_check_->isChecked();
  const bool per_finger = !known && !pipe && per_finger_check_->isChecked();
  fit_.reset();
  saved_path_.clear();
  result_->setPlainText(QStringLiteral("fitting %1 grasps (the tables are built a few times: "
                                       "some seconds)…")
                            .arg(paths.size()));
  std::vector<std::string> files;
  for (const QString& p : paths) files.push_back(p.toStdString());
  worker_ =
      QThread::create([this, files, config_path, known, pipe, k, diameter_mm, pulley, per_finger] {
        bool ok = false;
        QString message, text, source;
        calibration::ModulusFit fit;
        try {
          std::string config_text;
          model::GripperConfig config;
          if (config_path.isEmpty()) {
            config_text = std::string(model::preset_text("paper"));
            config = model::load_preset("paper");
          } else {
            config_text = model::read_config_text(config_path.toStdString());
            config = model::parse_gripper_config(config_text, config_path.toStdString());
          }
          std::vector<calibration::RecordedGrasp> grasps;
          for (const std::string& f : files) {
            grasps.push_back(
                calibration::read_grasp_csv(f, known || pipe ? calibration::Reference::kOptional
                                                             : calibration::Reference::kRequired));
          }
          if (pipe) {
            fit = calibration::fit_pulley_known_diameter(config, grasps, diameter_mm);
          } else if (known) {
            fit = calibration::fit_modulus_known_stiffness(config, grasps, k);
          } else {
            fit = calibration::fit_modulus(config, grasps, 2, {}, pulley, per_finger);
          }
          message = QString::fromStdString(calibration::describe_fit(fit, config, grasps.size()));
          text = QString::fromStdString(config_text);
          source = QString::fromStdString(config.source);
          ok = true;
        } catch (const std::exception& e) {
          message = QString::fromStdString(e.what());
        }
        QMetaObject::invokeMethod(
            this,
            [this, ok, message, fit, text, source] { on_fit_done(ok, message, fit, text, source); },
            Qt::QueuedConnection);
      });
  connect(worker_, &QThread::finished, worker_, &QObject::deleteLater);
  worker_->start();
  update_controls();
  return true;
}

void CalibrationDialog::on_fit_done(bool ok, const QString& message,
                                    const calibration::ModulusFit& fit, const QString& config_text,
                                    const QString& config_source) {
  if (worker_ != nullptr) worker_->wait();
  worker_ = nullptr;
  if (ok) {
    fit_ = fit;
    fit_config_text_ = config_text;
    fit_config_source_ = config_source;
  }
  result_->setPlainText(ok ? message : QStringLiteral("calibration failed: %1").arg(message));
  update_controls();
  emit fitFinished(ok, message);
}

bool CalibrationDialog::save_config(const QString& path, QString* why) {
  if (!fit_) {
    if (why) *why = QStringLiteral("no fit to save yet");
    return false;
  }
  std::string text;
  try {
    text = calibration::calibrated_config_text(fit_config_text_.toStdString(),
                                               fit_config_source_.toStdString(), *fit_);
  } catch (const std::exception& e) {
    if (why) *why = QString::fromStdString(e.what());
    return false;
  }
  QFile out(path);
  if (!out.open(QIODevice::WriteOnly | QIODevice::Truncate) ||
      out.write(text.data(), static_cast<qint64>(text.size())) !=
          static_cast<qint64>(text.size()) ||
      !out.flush()) {
    if (why) *why = QStringLiteral("%1: cannot write the file (%2)").arg(path, out.errorString());
    return false;
  }
  out.close();
  saved_path_ = path;
  result_->appendPlainText(QStringLiteral("wrote %1").arg(path));
  update_controls();
  return true;
}

void CalibrationDialog::update_controls() {
  const bool idle = worker_ == nullptr;
  fit_button_->setEnabled(idle && list_->count() > 0);
  save_button_->setEnabled(idle && fit_.has_value());
  upload_button_->setEnabled(idle && !saved_path_.isEmpty());
  const int mode = mode_combo_->currentIndex();
  stiffness_spin_->setEnabled(mode == static_cast<int>(Mode::kKnownStiffness));
  diameter_spin_->setEnabled(mode == static_cast<int>(Mode::kKnownDiameter));
  pulley_check_->setEnabled(mode == static_cast<int>(Mode::kReferenceForce));
  per_finger_check_->setEnabled(mode == static_cast<int>(Mode::kReferenceForce));
}

}  // namespace ropegrip::studio::app
