// tools/output.cpp: output files opened first and checked at the end; PNG by libpng.
#include "output.hpp"

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <png.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "juggle.hpp"

namespace tools {

Output::Output(const std::string& path, std::string option) : path_(path), option_(std::move(option)) {
  if (path.empty()) return;
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw UsageError(fmt::format("{}: cannot open '{}': {}", option_, path, std::strerror(errno)));
}

Output::~Output() {
  if (file_) std::fclose(file_);
}

void Output::write(std::string_view s) {
  if (file_ && std::fwrite(s.data(), 1, s.size(), file_) != s.size() && !errno_) errno_ = errno;
}

std::string Output::close() {
  if (!file_) return {};
  if (std::fflush(file_) != 0 && !errno_) errno_ = errno;
  if (std::ferror(file_) && !errno_) errno_ = EIO;
  if (std::fclose(file_) != 0 && !errno_) errno_ = errno;
  file_ = nullptr;
  return errno_ ? fmt::format("{}: cannot write '{}': {}", option_, path_, std::strerror(errno_)) : std::string();
}

// libpng's simplified API. (OpenCV's imgcodecs would do it too, but it loads some 120
// shared libraries, GDCM's and libheif's among them, whose start-up costs every run of
// patchpanel about 70 ms.)
void write_png(std::FILE* file, const std::string& path, const cv::Mat& bgr) {
  CV_Assert(bgr.type() == CV_8UC3 && bgr.isContinuous());
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(bgr.cols);
  image.height = static_cast<png_uint_32>(bgr.rows);
  image.format = PNG_FORMAT_BGR;
  if (!png_image_write_to_stdio(&image, file, 0, bgr.data, static_cast<png_int_32>(bgr.step), nullptr)) {
    const std::string why = image.message;
    png_image_free(&image);
    throw std::runtime_error(fmt::format("--figure: cannot write '{}': {}", path, why));
  }
}

}  // namespace tools
