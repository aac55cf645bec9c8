// A file written under a temporary name beside its final one (PATH.part) and renamed onto PATH
// once complete, so that no reader, and no interrupted run, ever leaves half a file under the
// final name. Every file the library writes (frames, meshes, pictures, saved states) goes
// through it.
#pragma once
#include <cstdio>
#include <string>

namespace swsph {

class OutputFile {
 public:
  explicit OutputFile(std::string path);
  ~OutputFile();  // not committed: the temporary is closed and removed
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  const std::string& temp_path() const { return temp_; }
  // Opens the temporary with fopen's mode; throws swsph::Error with the OS's reason.
  FILE* open(const char* mode);
  // Closes the temporary (if open here) and renames it onto the path; throws swsph::Error naming
  // the path and the reason (a failed write, disk full, a rename refused).
  void commit();

 private:
  std::string path_, temp_;
  FILE* f_ = nullptr;
  bool done_ = false;
};

}  // namespace swsph
