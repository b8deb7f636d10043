#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "commands.hpp"

namespace ropegrip::cli {

// The whole text goes to a sibling temporary file, which is renamed over the
// target only once it is complete: a full disk, a file size limit or a
// failure half-way leaves the old file (or none) in place, never a truncated
// one a later command would read as whole.
PendingFile::PendingFile(std::string option, std::string path)
    : option_(std::move(option)), path_(std::move(path)), temporary_(path_ + ".partial") {}

PendingFile::~PendingFile() {
  // Only a temporary this file made (an unused PendingFile has no path).
  if (started_ && !committed_) std::remove(temporary_.c_str());
}

void PendingFile::write(const std::string& content, bool binary) {
  if (path_.empty()) throw UsageError(option_ + ": expected a file path, got an empty one");
  std::ofstream out(temporary_, binary ? std::ios::out | std::ios::binary : std::ios::out);
  if (!out)
    throw UsageError(option_ + " " + path_ + ": cannot write the file (" + std::strerror(errno) +
                     ")");
  started_ = true;  // from here the temporary is this file's own
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  out.close();  // an error that shows only on close counts too
  if (out.fail())
    throw UsageError(option_ + " " + path_ + ": writing failed after " +
                     std::to_string(content.size()) + " bytes were due; the file is untouched");
  written_ = true;
}

void PendingFile::commit() {
  if (!written_) return;
  std::error_code ec;
  std::filesystem::rename(temporary_, path_, ec);
  if (ec)
    throw UsageError(option_ + " " + path_ + ": cannot replace the file (" + ec.message() + ")");
  committed_ = true;
}

void write_output_file(const std::string& option, const std::string& path,
                       const std::string& content, bool binary) {
  PendingFile file(option, path);
  file.write(content, binary);
  file.commit();
}

}  // namespace ropegrip::cli
