// tools/output.hpp: an output file of a command, opened first and checked at the end.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

namespace cv {
class Mat;
}

namespace tools {

/// An output file, opened before the work so that a bad path is refused before anything
/// runs (UsageError: exit status 2), and closed after it with every write checked: a
/// full disk is exit status 1, and the other outputs are still written. An empty path
/// is an output not asked for: nothing is opened and writes do nothing.
class Output {
 public:
  Output(const std::string& path, std::string option);
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;
  ~Output();
  bool open() const { return file_ != nullptr; }
  std::FILE* file() const { return file_; }
  const std::string& path() const { return path_; }
  void write(std::string_view s);
  /// Closes the file: what went wrong with it, in one line, or nothing.
  std::string close();

 private:
  std::string path_, option_;
  std::FILE* file_ = nullptr;
  int errno_ = 0;
};

/// Writes an 8-bit BGR image to `file` as PNG; throws std::runtime_error naming `path`.
void write_png(std::FILE* file, const std::string& path, const cv::Mat& bgr);

}  // namespace tools
