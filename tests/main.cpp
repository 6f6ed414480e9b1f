// tests/main.cpp: the one doctest main, with a deadline on every test case.
//
// A test that hangs (a scheduler bug, a lost wake-up) aborts with its name instead
// of stalling CI. PATCHPANEL_TEST_DEADLINE_S overrides the default of 60 s.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>

namespace {

class Deadline {
 public:
  Deadline() : thread_([this] { watch(); }) {}
  ~Deadline() {
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void start(const std::string& name) {
    std::lock_guard lock(mutex_);
    name_ = name;
    due_ = std::chrono::steady_clock::now() + limit();
    armed_ = true;
    cv_.notify_all();
  }
  void stop() {
    std::lock_guard lock(mutex_);
    armed_ = false;
  }
  static Deadline& get() {
    static Deadline d;
    return d;
  }

 private:
  static std::chrono::seconds limit() {
    const char* s = std::getenv("PATCHPANEL_TEST_DEADLINE_S");
    return std::chrono::seconds(s ? std::atoi(s) : 60);
  }
  void watch() {
    std::unique_lock lock(mutex_);
    while (!quit_) {
      if (!armed_) {
        cv_.wait(lock);
        continue;
      }
      if (cv_.wait_until(lock, due_) == std::cv_status::timeout && armed_ &&
          std::chrono::steady_clock::now() >= due_) {
        std::fprintf(stderr, "test '%s' exceeded its deadline of %lld s: aborting\n", name_.c_str(),
                     static_cast<long long>(limit().count()));
        std::fflush(stderr);
        std::abort();
      }
    }
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::string name_;
  std::chrono::steady_clock::time_point due_;
  bool armed_ = false;
  bool quit_ = false;
  std::thread thread_;
};

struct DeadlineListener : doctest::IReporter {
  explicit DeadlineListener(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats&) override {}
  void test_case_start(const doctest::TestCaseData& t) override { Deadline::get().start(t.m_name); }
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override { Deadline::get().stop(); }
  void test_case_exception(const doctest::TestCaseException&) override {}
  void subcase_start(const doctest::SubcaseSignature&) override {}
  void subcase_end() override {}
  void log_assert(const doctest::AssertData&) override {}
  void log_message(const doctest::MessageData&) override {}
  void test_case_skipped(const doctest::TestCaseData&) override {}
};
DOCTEST_REGISTER_LISTENER("deadline", 1, DeadlineListener);

}  // namespace

int main(int argc, char** argv) {
  doctest::Context context(argc, argv);
  return context.run();
}
