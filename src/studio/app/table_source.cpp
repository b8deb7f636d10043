#include "ropegrip/studio/app/table_source.hpp"

#include <QtCore/QFile>
#include <QtCore/QFileInfo>
#include <exception>
#include <vector>

#include "ropegrip/model/gripper_config.hpp"
#include "ropegrip/sensing/offline/table_generator.hpp"
#include "ropegrip/sensing/sensing_tables.hpp"

namespace ropegrip::studio::app {

TableSource load_table_source(const QString& path) {
  TableSource out;
  const QString name = QFileInfo(path).fileName();
  QByteArray blob;
  if (path.endsWith(QStringLiteral(".toml"), Qt::CaseInsensitive)) {
    try {
      const model::GripperConfig config = model::load_gripper_config(path.toStdString());
      const std::vector<std::uint8_t> bytes =
          sensing::tables_blob(sensing::build_sensing_tables(config));
      blob = QByteArray(reinterpret_cast<const char*>(bytes.data()),
                        static_cast<qsizetype>(bytes.size()));
    } catch (const std::exception& e) {
      out.error = QStringLiteral("%1: %2").arg(path, QString::fromStdString(e.what()));
      return out;
    }
  } else {
    QFile file(path);
    if (!file.open(QIODevice::ReadOnly)) {
      out.error = QStringLiteral("cannot read %1: %2").arg(path, file.errorString());
      return out;
    }
    blob = file.readAll();
  }
  // The firmware's own parser: a wrong file is refused here, by field.
  sensing::SensingTables tables;
  const sensing::TablesCheck check =
      sensing::parse_tables(reinterpret_cast<const std::uint8_t*>(blob.constData()),
                            static_cast<std::size_t>(blob.size()), &tables);
  if (check.status != sensing::TablesStatus::kOk) {
    out.error = QStringLiteral("%1 is not a valid sensing-table blob: %2%3")
                    .arg(path, QString::fromLatin1(sensing::to_string(check.status)),
                         check.field[0] != '\0'
                             ? QStringLiteral(" (field %1%2)")
                                   .arg(QString::fromLatin1(check.field),
                                        check.index >= 0 ? QStringLiteral("[%1]").arg(check.index)
                                                         : QString())
                             : QString());
    return out;
  }
  const std::uint32_t crc = sensing::crc32(reinterpret_cast<const std::uint8_t*>(blob.constData()),
                                           static_cast<std::size_t>(blob.size()));
  out.ok = true;
  out.summary = QStringLiteral("%1 %2: %3 bytes, CRC-32 0x%4")
                    .arg(path.endsWith(QStringLiteral(".toml"), Qt::CaseInsensitive)
                             ? QStringLiteral("tables built from")
                             : QStringLiteral("blob"),
                         name)
                    .arg(blob.size())
                    .arg(crc, 8, 16, QLatin1Char('0'));
  out.blob = blob;
  return out;
}

}  // namespace ropegrip::studio::app
