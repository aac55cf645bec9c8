#include "output_file.h"

#include <cerrno>
#include <cstring>

#include "swsph/error.hpp"

namespace swsph {

OutputFile::OutputFile(std::string path) : path_(std::move(path)), temp_(path_ + ".part") {}

OutputFile::~OutputFile() {
  if (done_) return;
  if (f_) std::fclose(f_);
  std::remove(temp_.c_str());
}

FILE* OutputFile::open(const char* mode) {
  f_ = std::fopen(temp_.c_str(), mode);
  if (!f_) throw Error(path_ + ": cannot open for writing (" + std::strerror(errno) + ")");
  return f_;
}

void OutputFile::commit() {
  if (f_) {
    const bool bad = std::ferror(f_) != 0;
    const int e = errno;
    const bool closed = std::fclose(f_) == 0;
    f_ = nullptr;
    if (bad || !closed)
      throw Error(path_ + ": write failed (" + std::strerror(bad ? e : errno) + ")");
  }
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw Error(path_ + ": cannot move " + temp_ + " there (" + std::strerror(errno) + ")");
  done_ = true;
}

}  // namespace swsph
