// tools/juggle.cpp: running the juggler and reporting what it did.
#include "juggle.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <png.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string_view>
#include <map>
#include <random>
#include <thread>
#include <stdexcept>

#include "csp/realtime.hpp"
#include "csp/threads.hpp"
#include "nodes/juggler.hpp"
#include "topology/topology.hpp"

namespace tools {

namespace {

// An output file, opened before the run so that a bad path is refused before anything
// runs (exit status 2), and closed after it with every write checked: a full disk is
// exit status 1, and the other outputs are still written.
class Output {
 public:
  Output(const std::string& path, std::string option) : path_(path), option_(std::move(option)) {
    if (path.empty()) return;
    file_ = std::fopen(path.c_str(), "wb");
    if (!file_) throw UsageError(fmt::format("{}: cannot open '{}': {}", option_, path, std::strerror(errno)));
  }
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;
  ~Output() {
    if (file_) std::fclose(file_);
  }
  bool open() const { return file_ != nullptr; }
  std::FILE* file() const { return file_; }
  void write(std::string_view s) {
    if (file_ && std::fwrite(s.data(), 1, s.size(), file_) != s.size() && !errno_) errno_ = errno;
  }
  /// Closes the file: what went wrong with it, in one line, or nothing.
  std::string close() {
    if (!file_) return {};
    if (std::fflush(file_) != 0 && !errno_) errno_ = errno;
    if (std::ferror(file_) && !errno_) errno_ = EIO;
    if (std::fclose(file_) != 0 && !errno_) errno_ = errno;
    file_ = nullptr;
    return errno_ ? fmt::format("{}: cannot write '{}': {}", option_, path_, std::strerror(errno_)) : std::string();
  }

 private:
  std::string path_, option_;
  std::FILE* file_ = nullptr;
  int errno_ = 0;
};

// An 8-bit BGR image as PNG, by libpng's simplified API. (OpenCV's imgcodecs would do it
// too, but it loads some 120 shared libraries, GDCM's and libheif's among them, whose
// start-up costs every run of patchpanel about 70 ms.)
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

// Virtual time: a signal asks the kernel to stop (request_stop is lock-free).
csp::Kernel* g_kernel = nullptr;
volatile std::sig_atomic_t g_interrupted = 0;
void on_signal(int) {
  g_interrupted = 1;
  if (g_kernel) g_kernel->request_stop();
}

// Every command that loads a file catches SIGINT and SIGTERM first: one that comes
// while the file is read or the network built ends the command in one line, not by
// the signal.
void catch_signals() {
  g_interrupted = 0;
  g_kernel = nullptr;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

int interrupted_start() {
  fmt::print(stderr, "patchpanel: interrupted before the run started; nothing ran\n");
  return 130;
}

struct ApexStats {
  std::size_t n = 0;
  double height_rms = 0, horizontal_rms = 0;
  double height_mean = 0;  // the bias: mean apex height minus the target's
};

ApexStats apex_stats(const nodes::Recorder& r, const sim::Vec3& target) {
  ApexStats s;
  double h2 = 0, x2 = 0, h = 0;
  for (const auto& a : r.apexes) {
    if (!a.in_run_after_20) continue;
    ++s.n;
    h += a.p.z() - target.z();
    h2 += std::pow(a.p.z() - target.z(), 2);
    x2 += std::pow(a.p.x() - target.x(), 2) + std::pow(a.p.y() - target.y(), 2);
  }
  if (s.n) {
    s.height_rms = std::sqrt(h2 / static_cast<double>(s.n));
    s.horizontal_rms = std::sqrt(x2 / static_cast<double>(s.n));
    s.height_mean = h / static_cast<double>(s.n);
  }
  return s;
}

// The paper's Figure 2: the ball's trajectory in the X-Y, X-Z and Y-Z planes.
void write_figure(std::FILE* file, const std::string& path, const nodes::Recorder& r, const sim::Vec3& target) {
  constexpr int kPanel = 420, kMargin = 50;
  cv::Mat img(kPanel + 2 * kMargin, 3 * kPanel + 4 * kMargin, CV_8UC3, cv::Scalar(255, 255, 255));
  struct Axis {
    int index;
    double lo, hi;
    const char* name;
  };
  const double h = 0.35;  // horizontal half-range around the target, m
  const Axis ax{0, target.x() - h, target.x() + h, "X (m)"}, ay{1, target.y() - h, target.y() + h, "Y (m)"};
  const Axis az{2, -0.05, target.z() + 0.2, "Z (m)"};
  const std::pair<Axis, Axis> panels[3] = {{ax, ay}, {ax, az}, {ay, az}};
  const char* titles[3] = {"(i) X-Y projection", "(ii) X-Z projection", "(iii) Y-Z projection"};
  for (int p = 0; p < 3; ++p) {
    // References, not a structured binding: clang before 16 cannot capture one in to_px.
    const Axis& u = panels[p].first;
    const Axis& v = panels[p].second;
    const cv::Point origin(kMargin + p * (kPanel + kMargin), kMargin);
    auto to_px = [&](const sim::Vec3& x) {
      const double fu = (x[u.index] - u.lo) / (u.hi - u.lo), fv = (x[v.index] - v.lo) / (v.hi - v.lo);
      return cv::Point(origin.x + static_cast<int>(fu * kPanel), origin.y + kPanel - static_cast<int>(fv * kPanel));
    };
    cv::rectangle(img, cv::Rect(origin, cv::Size(kPanel, kPanel)), cv::Scalar(0, 0, 0), 1);
    for (std::size_t i = 1; i < r.trajectory.size(); ++i) {
      if (r.trajectory[i].first - r.trajectory[i - 1].first > 0.05) continue;  // a re-serve
      cv::line(img, to_px(r.trajectory[i - 1].second), to_px(r.trajectory[i].second), cv::Scalar(160, 60, 20), 1, cv::LINE_AA);
    }
    cv::drawMarker(img, to_px(target), cv::Scalar(0, 0, 220), cv::MARKER_CROSS, 14, 2);
    cv::putText(img, titles[p], {origin.x, origin.y - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (int k = 0; k <= 4; ++k) {
      const double fu = u.lo + (u.hi - u.lo) * k / 4, fv = v.lo + (v.hi - v.lo) * k / 4;
      cv::putText(img, fmt::format("{:.2f}", fu), {origin.x + k * kPanel / 4 - 14, origin.y + kPanel + 16},
                  cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
      cv::putText(img, fmt::format("{:.2f}", fv), {origin.x - 42, origin.y + kPanel - k * kPanel / 4 + 4},
                  cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
    }
    cv::putText(img, u.name, {origin.x + kPanel / 2 - 20, origin.y + kPanel + 34}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(img, v.name, {origin.x + 4, origin.y + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  write_png(file, path, img);
}

}  // namespace

void check_writable(const std::string& path, const std::string& option) {
  Output test(path, option);
  if (const std::string e = test.close(); !e.empty()) throw UsageError(e);
}

int run(const RunOptions& o) {
  catch_signals();
  // Options that do not fit together, before anything is read.
  if (o.clock != "virtual" && o.clock != "realtime") {
    throw UsageError(fmt::format("--clock {}: not known; valid: virtual, realtime", o.clock));
  }
  // One kernel in virtual time; in real time one per thread, each processor on the
  // kernel of its thread (a pool of --threads; 0: a thread for every processor).
  const bool realtime = o.clock == "realtime";
  if (!realtime && (o.threads != 1 || o.spin_us != 0)) {
    throw UsageError("--threads and --spin-us apply to --clock realtime; virtual time runs on one thread");
  }
  topology::Registry registry;
  nodes::register_juggler(registry);
  topology::Topology topo = topology::load(o.topology, registry);  // everything checked, scenario included
  if (o.predictor_off) {
    for (auto& p : topo.processes) {
      if (p.type == "observer") p.params.insert_or_assign("predictor", false);
    }
  }
  const std::size_t n_kernels =
      realtime ? (o.threads == 0 ? topo.processors.size() : std::min<std::size_t>(o.threads, topo.processors.size())) : 1;
  if (n_kernels > 1 && !o.trace_path.empty()) throw UsageError("--trace: a trace needs one thread; add --threads 1");
  // Every output is opened now, so that a bad path costs no run.
  Output summary_file(o.summary_path, "--summary-json");
  Output figure_file(o.figure_path, "--figure");
  Output log(o.log_path, "--log");
  if (!o.trace_path.empty()) check_writable(o.trace_path, "--trace");

  auto run = std::make_unique<nodes::JugglerRun>();
  run->scenario = nodes::scenario_from(topo, o.seed);
  for (const auto& i : o.impulses) run->scenario.perturbations.push_back({i[0], sim::Vec3(i[1], i[2], i[3])});
  if (log.open()) {
    log.write("t_s,ball_x,ball_y,ball_z,est_x,est_y,est_z,q1,q2,q3,qref1,qref2,qref3,tau1,tau2,tau3,impacts\n");
    run->recorder.log_line = [&](const std::string& line) {
      log.write(line);
      log.write("\n");
    };
  }
  std::vector<std::unique_ptr<csp::Kernel>> kernels;
  for (std::size_t i = 0; i < n_kernels; ++i) kernels.push_back(std::make_unique<csp::Kernel>(o.seed));
  std::map<std::string, csp::Kernel*> kernel_of;
  for (std::size_t i = 0; i < topo.processors.size(); ++i) kernel_of[topo.processors[i].id] = kernels[i % n_kernels].get();
  topology::Network net([&](const std::string& id) -> csp::Kernel& { return *kernel_of.at(id); }, topo, registry, run.get());
  csp::Kernel& k = *kernels.front();
  if (!o.trace_path.empty()) k.trace_to(o.trace_path);
  std::unique_ptr<csp::KernelThreads> threads;
  if (realtime) {
    std::vector<csp::Kernel*> ks;
    for (auto& x : kernels) ks.push_back(x.get());
    threads = std::make_unique<csp::KernelThreads>(std::move(ks));
    for (std::size_t i = 0; i < threads->size(); ++i) threads->clock(i).set_spin(csp::round_ns(o.spin_us * 1e3));
  }
  // SIGINT and SIGTERM end the run cleanly: the emergency stop line is set, the
  // network runs on for kStopGrace so that every actuator goes torque-off, then stops;
  // summary, log and trace are written as for a run that reached its duration. One
  // that came before the run started ends the command here: nothing ran.
  if (g_interrupted) return interrupted_start();
  bool interrupted = false;
  g_kernel = realtime ? nullptr : &k;
  constexpr double kStopGrace = 0.02;
  auto order_torque_off = [&] { run->emergency_stop.store(true, std::memory_order_release); };
  auto now_s = [&] { return csp::seconds(threads ? threads->now() : k.now()); };

  const auto start = std::chrono::steady_clock::now();
  auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  const bool tty = isatty(2);
  double last_print = 0;
  const sim::Vec3 target = run->scenario.plant.target_apex_m;
  auto status = [&](double t) {
    const std::lock_guard lock(run->recorder.mutex);
    const ApexStats s = apex_stats(run->recorder, target);
    fmt::print(stderr, "{}t = {:.0f} / {:.0f} s: {} impacts, {} drops, longest run {}, apex error {:.1f} cm rms, {:.0f}x real time{}",
               tty ? "\r" : "", t, o.duration_s, run->recorder.impacts.size(), run->recorder.drops,
               run->recorder.longest_run_impacts, s.height_rms * 100, t / std::max(1e-9, wall()), tty ? "  " : "\n");
  };
  double t_end = o.duration_s;
  if (threads) {
    threads->start(csp::from_seconds(o.duration_s));
    while (threads->running()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (g_interrupted && !interrupted) {
        interrupted = true;
        order_torque_off();
        std::this_thread::sleep_for(std::chrono::duration<double>(kStopGrace));
        threads->request_stop();
      }
      if (o.progress && wall() - last_print > 1) {
        last_print = wall();
        status(now_s());
      }
    }
    threads->join();
    t_end = std::min(o.duration_s, now_s());
  } else {
    const double chunk_s = std::min(1.0, o.duration_s);
    for (double t = chunk_s;; t = std::min(o.duration_s, t + chunk_s)) {
      if (k.run_until(csp::from_seconds(t)) == csp::Kernel::Stop::stopped || g_interrupted) {
        interrupted = true;
        order_torque_off();
        k.run_until(k.now() + csp::from_seconds(kStopGrace));
        t_end = now_s();
        break;
      }
      if (o.progress && (wall() - last_print > 2 || t >= o.duration_s)) {
        last_print = wall();
        status(t);
      }
      if (t >= o.duration_s) break;
    }
  }
  if (o.progress && tty) fmt::print(stderr, "\n");
  g_kernel = nullptr;
  const double wall_s = wall();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                       static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
  const ApexStats s = apex_stats(run->recorder, target);
  const nodes::Recorder& r = run->recorder;

  nlohmann::ordered_json j;
  j["topology"] = o.topology;
  j["clock"] = o.clock;
  j["seed"] = o.seed;
  j["sim_seconds"] = t_end;
  j["wall_seconds"] = wall_s;
  j["speed_vs_real_time"] = t_end / wall_s;
  j["interrupted"] = interrupted;
  j["impacts"] = r.impacts.size();
  j["drops"] = r.drops;
  j["longest_run_impacts"] = r.longest_run_impacts;
  j["apex_height_error_rms_m"] = s.height_rms;
  j["apex_horizontal_error_rms_m"] = s.horizontal_rms;
  j["apex_height_error_mean_m"] = s.height_mean;
  j["apexes_counted"] = s.n;
  j["target_apex_m"] = {target.x(), target.y(), target.z()};
  j["predictor"] = !o.predictor_off;
  j["interlock_trips"] = r.interlock_trips;
  j["estimates"] = r.estimates;
  j["actuators_torque_off"] = r.actuators_off;
  j["threads"] = n_kernels;
  j["spin_us"] = o.spin_us;
  // Appended, not looked up: ordered_json's operator[] searches linearly, and the ids are
  // unique already (a network of 100,000 processors made this quadratic).
  nlohmann::ordered_json load = nlohmann::ordered_json::object();
  auto& load_entries = load.get_ref<nlohmann::ordered_json::object_t&>();
  for (const auto& p : topo.processors) {
    const csp::Kernel& pk = *kernel_of.at(p.id);
    const csp::Processor& cpu = pk.processor(p.id);
    load_entries.emplace_back(p.id, static_cast<double>(cpu.busy_ns(csp::Priority::high) + cpu.busy_ns(csp::Priority::low)) /
                                        static_cast<double>(std::max<csp::Time>(1, pk.now())));
  }
  j["processor_load"] = load;
  // Timing: the 1 kHz feedback loop's lateness after each period.
  {
    std::vector<float> late = r.loop_lateness_us;
    std::sort(late.begin(), late.end());
    auto pct = [&](double p) { return late.empty() ? 0.0 : late[static_cast<std::size_t>(p * static_cast<double>(late.size() - 1))]; };
    nlohmann::ordered_json timing;
    timing["feedback_loop_lateness_p50_us"] = pct(0.5);
    timing["feedback_loop_lateness_p99_us"] = pct(0.99);
    timing["feedback_loop_lateness_max_us"] = late.empty() ? 0.0 : late.back();
    timing["feedback_loop_deadline_misses"] = std::count_if(late.begin(), late.end(), [](float x) { return x > 1000; });
    timing["cpu_seconds"] = cpu_s;
    timing["cpu_fraction_of_one_core"] = cpu_s / wall_s;
    if (threads) {
      timing["clock_overruns"] = threads->overruns();
      timing["clock_worst_lateness_us"] = static_cast<double>(threads->worst_lateness_ns()) * 1e-3;
    }
    // Per process: timed wake-ups served more than 1 ms after their time.
    nlohmann::ordered_json misses;
    for (const auto& x : kernels) {
      for (const auto& pt : x->timing()) {
        misses[pt.process] = {{"wakeups", pt.wakeups},
                              {"deadline_misses", pt.late},
                              {"worst_lateness_us", static_cast<double>(pt.worst_late_ns) * 1e-3}};
      }
    }
    timing["processes"] = misses;
    j["timing"] = timing;
  }
  // Each output is written and checked on its own: one that fails does not stop the others.
  std::vector<std::string> failed;
  auto check = [&](const std::string& e) {
    if (!e.empty()) failed.push_back(e);
    return e.empty();
  };
  summary_file.write(j.dump(2) + "\n");
  const bool summary_ok = check(summary_file.close());
  bool figure_ok = figure_file.open();
  if (figure_ok) {
    try {
      write_figure(figure_file.file(), o.figure_path, r, target);
    } catch (const std::exception& e) {
      figure_ok = check(e.what());
    }
    figure_ok = check(figure_file.close()) && figure_ok;
  }
  const bool log_ok = check(log.close());
  const bool trace_ok = check(k.close_trace());
  fmt::print("{}: {:.0f} s simulated in {:.1f} s ({:.0f}x real time){}: {} impacts, {} drops, longest run {} impacts; "
             "apex error {:.1f} cm rms in height, {:.1f} cm horizontally (after the first 20 impacts of each run)\n",
             topo.name, t_end, wall_s, t_end / wall_s, interrupted ? ", interrupted" : "", r.impacts.size(), r.drops,
             r.longest_run_impacts, s.height_rms * 100, s.horizontal_rms * 100);
  if (!o.summary_path.empty() && summary_ok) fmt::print("summary: {}\n", o.summary_path);
  if (!o.figure_path.empty() && figure_ok) fmt::print("figure:  {}\n", o.figure_path);
  if (!o.log_path.empty() && log_ok) fmt::print("log:     {}\n", o.log_path);
  if (!o.trace_path.empty() && trace_ok) fmt::print("trace:   {}\n", o.trace_path);
  if (!failed.empty()) {
    std::string line;
    for (const auto& f : failed) line += (line.empty() ? "" : "; ") + f;
    fmt::print(stderr, "patchpanel: {}\n", topology::one_line(line));
    return 1;
  }
  return 0;
}

int trials(const TrialOptions& o) {
  catch_signals();
  topology::Registry registry;
  nodes::register_juggler(registry);
  const topology::Topology topo = topology::load(o.topology, registry);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u(-1, 1), z(o.z_min_m, o.z_max_m);
  int steady = 0;
  const auto start = std::chrono::steady_clock::now();
  if (g_interrupted) return interrupted_start();
  for (int i = 0; i < o.trials; ++i) {
    if (g_interrupted) {  // between trials: the tally so far
      fmt::print("interrupted: {} of {} trials done, {} reached steady juggling within 20 impacts\n", i, o.trials, steady);
      return 130;
    }
    auto run = std::make_unique<nodes::JugglerRun>();
    run->scenario = nodes::scenario_from(topo, o.seed * 1000 + static_cast<std::uint64_t>(i));
    const sim::Vec3 target = run->scenario.plant.target_apex_m;
    run->scenario.ball_start_m = sim::Vec3(target.x() + o.box_xy_m * u(rng), target.y() + o.box_xy_m * u(rng), z(rng));
    run->scenario.ball_velocity_m_s = sim::Vec3(o.v_xy_m_s * u(rng), o.v_xy_m_s * u(rng), o.v_z_m_s * u(rng));
    run->scenario.reserve_after_s = 1e9;  // one ball per trial
    csp::Kernel k(o.seed * 1000 + static_cast<std::uint64_t>(i));
    topology::Network net(k, topo, registry, run.get());
    k.run_until(csp::from_seconds(o.duration_s));
    // Steady juggling within 20 impacts: no drop, and the apexes after impacts 20-24
    // within 5 cm of the target's height and 10 cm of it horizontally.
    const auto& r = run->recorder;
    int good = 0;
    for (const auto& a : r.apexes) {
      if (a.impact >= 19 && a.impact < 24 && std::abs(a.p.z() - target.z()) < 0.05 &&
          std::hypot(a.p.x() - target.x(), a.p.y() - target.y()) < 0.10) {
        ++good;
      }
    }
    const bool ok = r.drops == 0 && good == 5;
    steady += ok;
    const sim::Vec3& b = run->scenario.ball_start_m;
    const sim::Vec3& v = run->scenario.ball_velocity_m_s;
    fmt::print("trial {:3}: start ({:.3f}, {:.3f}, {:.3f}) m, ({:+.2f}, {:+.2f}, {:+.2f}) m/s: {} impacts, {} drops: {}\n", i,
               b.x(), b.y(), b.z(), v.x(), v.y(), v.z(), r.impacts.size(), r.drops, ok ? "steady" : "NOT steady");
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  fmt::print("{} of {} trials ({:.0f} %) reached steady juggling within 20 impacts ({:.1f} s wall)\n", steady, o.trials,
             100.0 * steady / std::max(1, o.trials), wall);
  return 0;
}

int topo(const std::string& path, const std::string& dot_path) {
  catch_signals();
  topology::Registry registry;
  nodes::register_juggler(registry);
  const topology::Topology t = topology::load(path, registry);  // the same validation as `run`
  if (g_interrupted) {
    fmt::print(stderr, "patchpanel: interrupted while loading; nothing printed\n");
    return 130;
  }
  Output dot(dot_path, "--dot");
  fmt::print("{}", topology::summary(t));
  if (dot.open()) {
    dot.write(topology::dot(t, registry));
    if (const std::string e = dot.close(); !e.empty()) {
      fmt::print(stderr, "patchpanel: {}\n", topology::one_line(e));
      return 1;
    }
    fmt::print("DOT written to {}\n", dot_path);
  }
  return 0;
}

}  // namespace tools
