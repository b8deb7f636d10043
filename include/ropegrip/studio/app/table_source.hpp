// What the studio's "Upload tables…" sends: a sensing-table blob read from a
// file (`ropegrip tables --blob F`), or one built here from a gripper config
// (TOML), the way `ropegrip tables` builds it. Either is checked with the
// firmware's own parser before a byte goes on the wire.
#pragma once

#include <QtCore/QByteArray>
#include <QtCore/QString>

namespace ropegrip::studio::app {

struct TableSource {
  bool ok = false;
  QByteArray blob;  // the bytes to upload
  QString summary;  // e.g. "from my.toml: 5703 bytes, CRC-32 0x0b7d829b"
  QString error;    // names the file and what is wrong with it
};

// A path ending in .toml is a gripper config (building its tables takes a
// second or two: call it off the UI thread); anything else a blob.
TableSource load_table_source(const QString& path);

}  // namespace ropegrip::studio::app
