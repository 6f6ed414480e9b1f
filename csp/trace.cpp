// csp/trace.cpp: Chrome trace-event JSON, written in chunks as the run goes.
#include "csp/trace.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace csp {

namespace {
std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) out += fmt::format("\\u{:04x}", c); else out += static_cast<char>(c);
    }
  }
  return out + "\"";
}
// Microseconds with nanosecond decimals, as the format wants.
std::string us(Time t) { return fmt::format("{}.{:03}", t / 1000, t % 1000); }
}  // namespace

Trace::Trace(const std::string& path) : path_(path) {
  if (!path.empty()) {
    file_ = std::fopen(path.c_str(), "w");
    if (!file_) throw std::runtime_error(fmt::format("trace: cannot open '{}': {}", path, std::strerror(errno)));
    buffer_ = "{\"displayTimeUnit\":\"ns\",\"traceEvents\":[\n";
  }
}

Trace::~Trace() { (void)close(); }

void Trace::emit(const std::string& record) {
  for (unsigned char c : record) hash_ = (hash_ ^ c) * 1099511628211ull;
  ++records_;
  if (!file_) return;
  if (records_ > 1) buffer_ += ",\n";
  buffer_ += record;
  if (buffer_.size() > (1u << 20)) flush();
}

void Trace::flush() {
  if (file_ && !buffer_.empty()) {
    if (std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size() && write_errno_ == 0) {
      write_errno_ = errno ? errno : EIO;
    }
    buffer_.clear();
  }
}

void Trace::name_track(std::uint64_t pid, std::string_view name) {
  emit(fmt::format(R"({{"ph":"M","name":"process_name","pid":{},"args":{{"name":{}}}}})", pid, json_string(name)));
}

void Trace::name_lane(std::uint64_t pid, std::uint64_t tid, std::string_view name) {
  emit(fmt::format(R"({{"ph":"M","name":"thread_name","pid":{},"tid":{},"args":{{"name":{}}}}})", pid, tid,
                   json_string(name)));
}

void Trace::slice(std::uint64_t pid, std::uint64_t tid, std::string_view name, Time start, Time dur,
                  std::string_view category) {
  emit(fmt::format(R"({{"ph":"X","name":{},"cat":"{}","pid":{},"tid":{},"ts":{},"dur":{}}})", json_string(name),
                   category, pid, tid, us(start), us(dur)));
}

void Trace::flow(std::uint64_t pid, std::uint64_t tid, Time at, std::uint64_t id, bool begin) {
  emit(fmt::format(R"({{"ph":"{}","name":"link","cat":"link","id":{},"pid":{},"tid":{},"ts":{}{}}})",
                   begin ? "s" : "f", id, pid, tid, us(at), begin ? "" : R"(,"bp":"e")"));
}

std::string Trace::close() {
  if (!closed_) {
    closed_ = true;
    if (file_) {
      buffer_ += "\n]}\n";
      flush();
      if (std::fclose(file_) != 0 && write_errno_ == 0) write_errno_ = errno ? errno : EIO;
      file_ = nullptr;
    }
  }
  if (write_errno_ == 0) return {};
  return fmt::format("trace: cannot write '{}': {}", path_, std::strerror(write_errno_));
}

}  // namespace csp
