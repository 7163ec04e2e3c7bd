// hmesh batch MANIFEST --log RESULTS.jsonl: run operations on many mesh files,
// one JSON line per item in the log.
//
// Items run in a pool of forked worker processes (at most --jobs), each reused
// for item after item, so a crash, an out-of-memory or a hang in one file
// costs one log line, never the night: a worker that dies or is killed for its
// --timeout takes only its current item with it and the next item gets a fresh
// worker. Reuse saves the fork/exit/reap and the page faults of a fresh
// process per item (several ms each on a small mesh). The parent (one thread,
// poll + wait4) sends a worker the position of its next item over a pipe, one
// item ahead (see Worker); the worker answers each with one framed JSON
// record, the parent appends one line per finished item to the log with a
// single write(), so an interrupted run leaves only complete lines. The parent never calls the library's parallel code:
// oneTBB starts its worker threads only in the workers (forking a process that
// has threads is unsafe).
#include <fcntl.h>
#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>


#include "commands.h"
#include "common.h"
#include "hmesh/threads.h"

namespace hmesh::cli {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// ---------------------------------------------------------------- manifest

struct Item {
  std::size_t index = 0;           // 0-based among the manifest's items (for --shard)
  std::string input, output;       // as written in the manifest (logged, resume key)
  std::string input_path, output_path;  // resolved against the manifest's folder
  std::vector<std::string> ops;
  std::string error;               // non-empty: malformed line, recorded without running
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string resolve(const std::filesystem::path& dir, const std::string& p) {
  if (p.empty() || std::filesystem::path(p).is_absolute() || dir.empty()) return p;
  return (dir / p).string();
}

// JSON lines when the first item line starts with '{', else a list of paths.
// Blank lines and lines starting with '#' are skipped in both forms.
std::vector<Item> read_manifest(const std::string& path, const std::vector<std::string>& global_ops) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read manifest: " + std::strerror(errno));
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::vector<Item> items;
  std::optional<bool> json_form;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    if (!json_form) json_form = (t[0] == '{');
    Item it;
    it.index = items.size();
    it.ops = global_ops;
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    if (!*json_form) {
      it.input = t;
    } else {
      try {
        const Json j = Json::parse(t);
        if (!j.is_object()) throw std::runtime_error("not a JSON object");
        if (!j.contains("input") || !j["input"].is_string() || j["input"].get<std::string>().empty())
          throw std::runtime_error("\"input\" must be a non-empty string");
        it.input = j["input"].get<std::string>();
        if (j.contains("output") && !j["output"].is_null()) {
          if (!j["output"].is_string()) throw std::runtime_error("\"output\" must be a string");
          it.output = j["output"].get<std::string>();
        }
        if (j.contains("ops")) {
          if (!j["ops"].is_array()) throw std::runtime_error("\"ops\" must be an array of strings");
          it.ops.clear();
          for (const auto& op : j["ops"]) {
            if (!op.is_string()) throw std::runtime_error("\"ops\" must be an array of strings");
            it.ops.push_back(op.get<std::string>());
          }
        }
      } catch (const std::exception& e) {
        // The raw line stands in for the input, so --resume recognises it.
        it = Item{};
        it.index = items.size();
        it.input = t;
        it.error = where + "malformed manifest line: " + e.what();
      }
    }
    it.input_path = resolve(dir, it.input);
    it.output_path = resolve(dir, it.output);
    items.push_back(std::move(it));
  }
  if (in.bad()) throw InputError(path + ": cannot read manifest");
  return items;
}

std::string item_key(const std::string& input, const std::string& output) {
  return input + '\0' + output;
}

// How many times each item key appears in the log. A last line cut short (power loss
// mid-write) is dropped from the file so that appending starts on a fresh line.
std::map<std::string, std::size_t> read_done(const std::string& log_path) {
  std::map<std::string, std::size_t> done;
  std::ifstream in(log_path, std::ios::binary);
  if (!in) return done;
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  if (!text.empty() && text.back() != '\n') {
    const auto nl = text.find_last_of('\n');
    text.resize(nl == std::string::npos ? 0 : nl + 1);
    std::filesystem::resize_file(log_path, text.size());
  }
  std::size_t pos = 0;
  while (pos < text.size()) {
    const auto nl = text.find('\n', pos);
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    const Json j = Json::parse(line, nullptr, false);
    if (!j.is_object() || !j.contains("input") || !j["input"].is_string()) continue;
    const std::string out = j.contains("output") && j["output"].is_string()
                                ? j["output"].get<std::string>() : std::string();
    ++done[item_key(j["input"].get<std::string>(), out)];
  }
  return done;
}

// ---------------------------------------------------------------- child

Json base_record(const Item& it) {
  Json r = Json::object();
  r["input"] = it.input;
  r["output"] = it.output.empty() ? Json(nullptr) : Json(it.output);
  r["status"] = "error";
  r["error"] = nullptr;
  r["info_before"] = nullptr;
  r["info_after"] = nullptr;
  r["seconds"] = Json::object();
  r["peak_rss_bytes"] = nullptr;
  return r;
}

// HMESH_BATCH_TEST_SLEEP=SECONDS[:SUBSTRING] (undocumented outside the README's
// testing note): the child sleeps before loading an input whose path contains
// SUBSTRING (every input without one), to simulate a hang in the tests.
void test_sleep(const std::string& input) {
  const char* env = std::getenv("HMESH_BATCH_TEST_SLEEP");
  if (!env || !*env) return;
  const std::string s = env;
  const auto colon = s.find(':');
  if (colon != std::string::npos && input.find(s.substr(colon + 1)) == std::string::npos) return;
  const double secs = std::atof(s.substr(0, colon).c_str());
  if (secs > 0) std::this_thread::sleep_for(std::chrono::duration<double>(secs));
}

// A second thread of the worker for the work beside the critical path (the
// summaries): jobs run in the order posted, and finish() runs on the calling
// thread every job the helper has not started, then waits for the one it is
// running, so no job ever waits on another and nothing waits for the helper
// to wake up. A plain thread that sleeps on a condition variable when idle,
// rather than oneTBB tasks: a oneTBB worker spins for a while after each
// task, which slowed this thread's next load by about 14 % on the 2-vCPU test
// machine (1.68 -> 1.92 ms per bunny, more than the summaries it hid).
class Helper {
 public:
  Helper() : thread_([this] { loop(); }) {}
  ~Helper() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  Helper(const Helper&) = delete;
  Helper& operator=(const Helper&) = delete;

  /// Queue f (which must not throw) to run on the helper thread.
  void post(std::function<void()> f) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(f));
    }
    wake_.notify_one();
  }
  /// Every posted job done: the ones not started run here.
  void finish() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!jobs_.empty()) {
      std::function<void()> f = std::move(jobs_.front());
      jobs_.pop_front();
      lock.unlock();
      f();
      lock.lock();
    }
    idle_.wait(lock, [this] { return !running_; });
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      wake_.wait(lock, [this] { return quit_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // quit
      std::function<void()> f = std::move(jobs_.front());
      jobs_.pop_front();
      running_ = true;
      lock.unlock();
      f();
      lock.lock();
      running_ = false;
      idle_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable wake_, idle_;
  std::deque<std::function<void()>> jobs_;
  bool running_ = false, quit_ = false;
  std::thread thread_;  // last: starts once the members above exist
};

// The worker's helper, started on first use (the worker is forked from a
// single-threaded parent and makes its threads itself); null where the thread
// could not be made (then everything runs on the calling thread).
Helper* helper() {
  static const std::unique_ptr<Helper> h = []() -> std::unique_ptr<Helper> {
    try {
      return std::make_unique<Helper>();
    } catch (...) {
      return nullptr;
    }
  }();
  return h.get();
}

// Meshes with fewer allocated halfedges than this get their input summary
// computed on a copy beside the operations (at most about 2 MB to copy).
constexpr std::size_t kCopyBelow = std::size_t{1} << 16;

Json run_item(const Item& it, const OperationRegistry& registry) {
  Json r = base_record(it);
  Json seconds = Json::object();
  Json op_times = Json::array();
  const auto t0 = Clock::now();
  auto finish = [&](const std::string& error) {
    seconds["ops"] = op_times;
    seconds["total"] = since(t0);
    r["seconds"] = seconds;
    r["status"] = error.empty() ? "ok" : "error";
    r["error"] = error.empty() ? Json(nullptr) : Json(error);
    return r;
  };
  try {
    std::vector<std::pair<const Operation*, OpArgs>> steps;
    for (const std::string& spec : it.ops) steps.push_back(registry.parse(spec));
    if (!it.output.empty()) check_output_extension(it.output_path);
    test_sleep(it.input_path);
    BuildReport report;
    auto t = Clock::now();
    Manifold m = load_input(it.input_path, &report);
    const double load_s = since(t);
    seconds["load"] = load_s;
    auto run_ops = [&](Manifold& target) {
      for (std::size_t i = 0; i < steps.size(); ++i) {
        const auto& [op, args] = steps[i];
        const auto ts = Clock::now();
        try {
          op->run(target, args);
        } catch (const std::bad_alloc&) {
          throw;
        } catch (const std::exception& e) {
          throw Failure("operation " + std::to_string(i + 1) + " (" + it.ops[i] +
                        ") failed: " + e.what());
        }
        op_times.push_back(Json{{"op", it.ops[i]}, {"seconds", since(ts)}});
      }
    };
    // The two summaries only read a mesh, so where the worker has a second
    // thread they run on the helper, off the critical path: the input's on a
    // copy of the freshly loaded mesh (hot in cache; the operations change m)
    // while this thread runs the operations, the output's beside the save.
    // The kernel's loops run on the calling thread on small meshes, so the
    // second core is otherwise idle at --jobs 1. Errors keep the serial
    // order's precedence: the input's summary, the operations, the output's
    // summary, the save; a failed item leaves no output file.
    const std::string after_name = it.output.empty() ? it.input : it.output;
    Helper* const side = num_threads() >= 2 ? helper() : nullptr;
    const bool beside = side != nullptr;
    // A job for the helper; run here if it cannot be queued (no memory).
    auto post = [&](auto&& job) {
      try {
        side->post(job);
      } catch (...) {
        job();
      }
    };
    // The input's summary goes beside the operations only on a mesh small
    // enough that its copy is cheap (the kernel's own loops then run on one
    // thread); on a larger one the operations use both threads themselves.
    const bool before_beside = beside && (steps.empty() || m.no_allocated_halfedges() < kCopyBelow);
    Json before, after;
    std::exception_ptr before_error, ops_error, after_error, save_error;
    auto summarize_into = [&](Json& out, std::exception_ptr& error, const std::string& name,
                              const Manifold& mesh) {
      try {
        out = info_json(name, mesh, report, load_s);
      } catch (...) {
        error = std::current_exception();
      }
    };
    if (!before_beside) summarize_into(before, before_error, it.input, m);
    if (before_error) std::rethrow_exception(before_error);
    // The helper's jobs read these until finish() returns.
    std::optional<Manifold> input_copy;
    if (before_beside && !steps.empty()) input_copy.emplace(m);
    double save_s = -1;
    bool saved = false;
    {
      if (before_beside) {
        const Manifold& input_mesh = input_copy ? *input_copy : m;
        post([&] { summarize_into(before, before_error, it.input, input_mesh); });
      }
      try {
        run_ops(m);
      } catch (...) {
        ops_error = std::current_exception();
      }
      if (!ops_error) {
        if (beside) post([&] { summarize_into(after, after_error, after_name, m); });
        if (!it.output.empty()) {
          try {
            const auto parent = std::filesystem::path(it.output_path).parent_path();
            std::error_code ec;  // a failure here shows up as save's error
            if (!parent.empty()) std::filesystem::create_directories(parent, ec);
            const auto ts = Clock::now();
            save_output(it.output_path, m);
            save_s = since(ts);
            saved = true;
          } catch (...) {
            save_error = std::current_exception();
          }
        }
        if (!beside) summarize_into(after, after_error, after_name, m);
      }
      if (beside) side->finish();  // every job catches its own exceptions
    }
    // The record a serial run would leave: what was summarized before the
    // first failure is kept.
    if (before_error) {
      op_times = Json::array();  // serially the operations would not have run
      std::rethrow_exception(before_error);
    }
    r["info_before"] = std::move(before);
    if (ops_error) std::rethrow_exception(ops_error);
    if (after_error || save_error) {
      if (saved) {
        std::error_code ec;
        std::filesystem::remove(it.output_path, ec);
      }
      if (after_error) std::rethrow_exception(after_error);
      r["info_after"] = std::move(after);
      std::rethrow_exception(save_error);
    }
    r["info_after"] = std::move(after);
    if (saved) seconds["save"] = save_s;
    return finish({});
  } catch (const std::bad_alloc&) {
    return finish("out of memory");
  } catch (const std::exception& e) {
    return finish(e.what());
  } catch (...) {
    return finish("unknown error");
  }
}

bool write_all(int fd, const std::string& s) {
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = ::write(fd, s.data() + done, s.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}

// ---------------------------------------------------------------- parent

volatile sig_atomic_t g_signals = 0;
volatile sig_atomic_t g_last_signal = 0;
int g_wake_fd = -1;  // write end of the self-pipe that wakes poll()

extern "C" void on_signal(int sig) {
  const int saved = errno;
  g_last_signal = sig;
  g_signals = g_signals + 1;
  const char c = 1;
  [[maybe_unused]] const ssize_t n = ::write(g_wake_fd, &c, 1);
  errno = saved;
}

// One worker process of the pool. The parent writes the position of an item
// (uint32) to `to`; the worker runs it and answers on `from` with one frame:
// a FrameHeader, then the record as JSON text. The parent keeps up to
// kQueueDepth positions in a worker's pipe, so that a worker finds its next
// item waiting when it answers instead of waiting for the parent to wake up,
// read the answer and reply (two wake-ups per item, about 0.2 ms on the
// 2-vCPU test machine, 6 % of a bunny item). `queue` holds them in order: the
// front is running (since `start`), the others have not started.
struct Worker {
  int to = -1, from = -1;
  std::string buffer;
  std::deque<std::size_t> queue;  // positions in todo
  Clock::time_point start;
  bool timed_out = false;
  bool retiring = false;  // said it exits after its last answer; gets no more items
  bool busy() const { return !queue.empty(); }
};
constexpr std::size_t kQueueDepth = 2;

// The exit code of a worker that found the stop flag set (the parent got a
// terminal signal) when it read its next position: it ran nothing more.
constexpr int kExitStopped = 6;

struct FrameHeader {
  std::uint64_t size = 0;  // bytes of JSON that follow
  std::uint32_t last = 0;  // 1: the worker exits after this answer (see worker_main)
  std::uint32_t ok = 0;    // 1: the record's status is "ok", 0: "error"
};

bool read_exact(int fd, void* data, std::size_t n) {
  auto* p = static_cast<char*>(data);
  std::size_t done = 0;
  while (done < n) {
    const ssize_t got = ::read(fd, p + done, n - done);
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) return false;
    done += static_cast<std::size_t>(got);
  }
  return true;
}

// The worker's two /proc files, opened once (after the fork, so "self" is the
// worker) and reused for every item: a read from offset 0 formats the status
// afresh, a write to clear_refs acts each time. -1 where unavailable.
struct ProcFiles {
  int status = -1, clear_refs = -1;
};

// The "VmHWM:" (peak) and "VmRSS:" (current) lines of /proc/self/status in
// bytes, from one read of the file (the kernel formats all of it on every
// read); -1 where unknown.
struct Rss {
  long long peak = -1, current = -1;
};
Rss proc_rss(const ProcFiles& files) {
  Rss r;
  const int fd = files.status;
  if (fd < 0) return r;
  char buf[4096];
  std::size_t len = 0;
  for (;;) {  // the whole file (about 1.5 KB), so no line is cut
    const std::size_t want = sizeof buf - 1 - len;
    const ssize_t got = ::pread(fd, buf + len, want, static_cast<off_t>(len));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) break;
    len += static_cast<std::size_t>(got);
    // A short read is the end: the kernel formats the whole file for each
    // read, so asking again to see 0 bytes would cost as much as the first.
    if (static_cast<std::size_t>(got) < want || len == sizeof buf - 1) break;
  }
  buf[len] = '\0';
  auto field = [&](const char* key) -> long long {
    for (const char* p = buf; (p = std::strstr(p, key)) != nullptr; p += std::strlen(key))
      if (p == buf || p[-1] == '\n') {
        const long long kib = std::atoll(p + std::strlen(key));
        return kib < 0 ? -1 : kib * 1024;
      }
    return -1;
  };
  r.peak = field("VmHWM:");
  r.current = field("VmRSS:");
  return r;
}

// Reset the peak-RSS mark (VmHWM) to the current RSS, so that it measures one
// item. false where the kernel does not offer it (then VmHWM is the worker's
// peak so far).
bool reset_peak_rss(const ProcFiles& files) {
  return files.clear_refs >= 0 && ::write(files.clear_refs, "5", 1) == 1;
}

// A worker retires (exits after its answer) once it holds this much memory, so
// that one huge item does not pin its heap for the rest of the batch.
constexpr long long kRetireRssBytes = 1LL << 30;

// Blocks at least this big get their own mmap in a worker (glibc's largest
// adaptive value on 64-bit systems).
constexpr int kWorkerMmapThreshold = 32 << 20;

// The worker's life: run items until the parent closes the pipe. Never returns.
[[noreturn]] void worker_main(int in, int out, const std::vector<const Item*>& todo,
                              const OperationRegistry& registry, int threads,
                              const std::atomic<int>* stop) {
  // The worker lives for many items: keep freed memory in the heap rather than
  // hand it back to the kernel and fault it in again (each brk shrink or munmap
  // is a TLB flush, and a first touch costs a page fault). Setting one
  // threshold turns off glibc's adaptation of the other, so the mmap
  // threshold is set too, to the top of that adaptation (32 MiB): left at its
  // start value (128 KiB) every block of a mesh above a few thousand faces
  // would get its own mmap, and be faulted in afresh and unmapped per item
  // (on 200 loop-subdivided, simplified bunnies that was 1.3-1.9 s of system
  // time, +50 % on the in-process loop).
  ::mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
  ::mallopt(M_MMAP_THRESHOLD, kWorkerMmapThreshold);
  if (threads >= 0) set_num_threads(threads);
  ProcFiles proc;
  proc.status = ::open("/proc/self/status", O_RDONLY | O_CLOEXEC);
  proc.clear_refs = ::open("/proc/self/clear_refs", O_WRONLY | O_CLOEXEC);
  for (;;) {
    std::uint32_t pos = 0;
    if (!read_exact(in, &pos, sizeof pos)) ::_exit(0);  // parent closed: no more items
    if (pos >= todo.size()) ::_exit(5);
    // Stopping: a position queued ahead is not started (see Worker).
    if (stop && stop->load(std::memory_order_acquire) != 0) ::_exit(kExitStopped);
    std::string text;
    bool retire = false, ok = false;
    try {
      reset_peak_rss(proc);
      Json r = run_item(*todo[pos], registry);
      const Rss rss = proc_rss(proc);
      if (rss.peak >= 0) r["peak_rss_bytes"] = rss.peak;
      retire = r["error"] == "out of memory" || rss.current > kRetireRssBytes;
      ok = r["status"] == "ok";
      // The log line itself: the parent appends it as it is.
      text = r.dump(-1, ' ', false, Json::error_handler_t::replace);
    } catch (...) {
      ::_exit(3);
    }
    FrameHeader h;
    h.size = text.size();
    h.last = retire ? 1 : 0;
    h.ok = ok ? 1 : 0;
    std::string frame(reinterpret_cast<const char*>(&h), sizeof h);
    frame += text;
    if (!write_all(out, frame)) ::_exit(4);
    if (retire) ::_exit(0);  // _exit: no atexit, no TBB teardown
  }
}

std::string signal_name(int sig) {
  const char* abbrev = sigabbrev_np(sig);
  return abbrev ? std::string("SIG") + abbrev : "signal " + std::to_string(sig);
}

class Progress {
 public:
  Progress(std::size_t total, bool tty) : total_(total), tty_(tty) {}
  void update(std::size_t done, std::size_t failed, bool force = false) {
    const double el = since(t0_);
    if (tty_) {
      if (!force && done != total_ && since(last_) < 0.2) return;
      const int width = 30;
      const int fill = total_ ? static_cast<int>(width * done / total_) : width;
      std::fprintf(stderr, "\r[%s%s] %s\x1b[K", std::string(fill, '#').c_str(),
                   std::string(width - fill, '.').c_str(), line(done, failed, el).c_str());
    } else {
      const std::size_t step = std::max<std::size_t>(1, (total_ + 9) / 10);
      const bool tenth = done / step != last_done_ / step || done == total_;
      if (!force && !tenth && since(last_) < 5.0) return;
      if (done == last_done_ && !force && since(last_) < 5.0) return;
      std::fprintf(stderr, "hmesh batch: %s\n", line(done, failed, el).c_str());
    }
    std::fflush(stderr);
    last_ = Clock::now();
    last_done_ = done;
  }
  void end_line(std::size_t done, std::size_t failed) {  // the bar's final state
    if (!tty_) return;
    update(done, failed, true);
    std::fprintf(stderr, "\n");
  }
  double elapsed() const { return since(t0_); }

 private:
  std::string line(std::size_t done, std::size_t failed, double el) const {
    const double rate = el > 0 ? done / el : 0;
    char eta[32] = "?";
    if (done == total_) std::snprintf(eta, sizeof eta, "0 s");
    else if (rate > 0) std::snprintf(eta, sizeof eta, "%.0f s", (total_ - done) / rate);
    char buf[160];
    std::snprintf(buf, sizeof buf, "%zu/%zu done, %zu failed, %.1f items/s, ETA %s", done, total_,
                  failed, rate, eta);
    return buf;
  }
  std::size_t total_;
  bool tty_;
  Clock::time_point t0_ = Clock::now();
  Clock::time_point last_ = Clock::now();
  std::size_t last_done_ = 0;
};

std::pair<int, int> parse_shard(const std::string& s) {
  int i = -1, n = -1;
  char tail = 0;
  if (std::sscanf(s.c_str(), "%d/%d%c", &i, &n, &tail) != 2 || n < 1 || i < 0 || i >= n)
    throw UsageError("--shard " + s + ": expected I/N with 0 <= I < N");
  return {i, n};
}

}  // namespace

int run_batch(const BatchOptions& o, const OperationRegistry& registry) {
  // A typo in --ops is a usage error before anything runs; per-item ops are
  // checked per item (an error line for that item).
  for (const std::string& spec : o.ops) {
    try {
      registry.parse(spec);
    } catch (const std::exception& e) {
      throw UsageError(std::string("--ops: ") + e.what());
    }
  }
  std::pair<int, int> shard{0, 1};
  if (!o.shard.empty()) shard = parse_shard(o.shard);
  if (o.timeout < 0 || !std::isfinite(o.timeout)) throw UsageError("--timeout must be >= 0");
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const int jobs = o.jobs > 0 ? o.jobs : static_cast<int>(cores);
  // Children share the cores: by default each gets cores/jobs oneTBB threads.
  const int threads = o.threads >= 0 ? o.threads
                      : jobs > 1    ? std::max(1, static_cast<int>(cores) / jobs)
                                    : -1;

  const std::vector<Item> items = read_manifest(o.manifest, o.ops);
  // An item listed k times is done once the log has k lines for it.
  std::map<std::string, std::size_t> done_before;
  if (o.resume) done_before = read_done(o.log);
  std::vector<const Item*> todo;
  std::size_t skipped = 0;
  for (const Item& it : items) {
    if (static_cast<int>(it.index % static_cast<std::size_t>(shard.second)) != shard.first) continue;
    if (auto d = done_before.find(item_key(it.input, it.output));
        d != done_before.end() && d->second > 0) {
      --d->second;
      ++skipped;
      continue;
    }
    todo.push_back(&it);
  }

  const int log_fd = ::open(o.log.c_str(),
                            O_WRONLY | O_CREAT | O_CLOEXEC | (o.resume ? O_APPEND : O_TRUNC), 0644);
  if (log_fd < 0) throw Failure("cannot open log " + o.log + ": " + std::strerror(errno));

  int wake[2];
  if (::pipe2(wake, O_CLOEXEC | O_NONBLOCK) != 0) throw Failure("pipe: " + std::string(std::strerror(errno)));
  g_wake_fd = wake[1];
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll returns EINTR
  struct sigaction old_int {}, old_term {};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  // A worker that died while idle must not kill the parent when it is handed
  // an item: the write fails with EPIPE instead.
  struct sigaction ignore {}, old_pipe {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  sigaction(SIGPIPE, &ignore, &old_pipe);

  Progress progress(todo.size(), ::isatty(STDERR_FILENO) != 0);
  if (skipped)
    std::fprintf(stderr, "hmesh batch: %zu items already in %s, %zu to run\n", skipped,
                 o.log.c_str(), todo.size());
  std::map<pid_t, Worker> workers;  // the pool: at most `jobs`, forked on demand
  // The stop flag the workers check before they start a queued item, in
  // memory shared with them. Without it no item is queued ahead.
  void* const shared = ::mmap(nullptr, sizeof(std::atomic<int>), PROT_READ | PROT_WRITE,
                              MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  std::atomic<int>* const stop_flag = shared == MAP_FAILED ? nullptr : new (shared) std::atomic<int>(0);
  const std::size_t depth = stop_flag ? kQueueDepth : 1;
  std::size_t next = 0, finished = 0, failed = 0, n_ok = 0, n_error = 0, n_timeout = 0;
  std::deque<std::size_t> requeued;  // items whose hand-over to a worker failed
  bool log_failed = false;
  int seen_signals = 0;

  // One finished item: its log line (one JSON object, no newline) with one
  // write(), the counts and the progress.
  auto record_line = [&](const std::string& status, std::string line) {
    ++finished;
    if (status == "ok") ++n_ok;
    else if (status == "timeout") ++n_timeout, ++failed;
    else ++n_error, ++failed;
    line += '\n';
    if (!write_all(log_fd, line)) log_failed = true;
    progress.update(finished, failed);
  };
  auto record = [&](const Json& r) {
    record_line(r["status"].get<std::string>(), r.dump(-1, ' ', false, Json::error_handler_t::replace));
  };

  auto error_record = [&](const Item& it, const std::string& error) {
    Json r = base_record(it);
    r["error"] = error;
    record(std::move(r));
  };

  // Fork a worker; its pid, or -1 (errno set).
  auto spawn = [&]() -> pid_t {
    int to[2], from[2];
    if (::pipe2(to, O_CLOEXEC) != 0) return -1;
    if (::pipe2(from, O_CLOEXEC) != 0) {
      const int e = errno;
      ::close(to[0]);
      ::close(to[1]);
      errno = e;
      return -1;
    }
    std::fflush(stderr);
    const pid_t pid = ::fork();
    if (pid < 0) {
      const int e = errno;
      for (int fd : {to[0], to[1], from[0], from[1]}) ::close(fd);
      errno = e;
      return -1;
    }
    if (pid == 0) {
      // Worker: terminal signals are the parent's business (it lets running
      // items finish on the first one). Close every descriptor of the parent's
      // side, above all the other workers' pipes: a worker holding another's
      // write end would keep it from seeing the end of its input.
      ::signal(SIGINT, SIG_IGN);
      ::signal(SIGTERM, SIG_IGN);
      ::signal(SIGPIPE, SIG_DFL);
      ::close(to[1]);
      ::close(from[0]);
      ::close(wake[0]);
      ::close(wake[1]);
      ::close(log_fd);
      for (const auto& [p, w] : workers) {
        if (w.to >= 0) ::close(w.to);
        if (w.from >= 0) ::close(w.from);
      }
      worker_main(to[0], from[1], todo, registry, threads, stop_flag);
    }
    ::close(to[0]);
    ::close(from[1]);
    Worker w;
    w.to = to[1];
    w.from = from[0];
    workers.emplace(pid, std::move(w));
    return pid;
  };

  // Complete frames in a worker's buffer: one record each; the worker is idle again.
  auto take_frames = [&](Worker& w) {
    while (w.buffer.size() >= sizeof(FrameHeader)) {
      FrameHeader h;
      std::memcpy(&h, w.buffer.data(), sizeof h);
      if (w.buffer.size() - sizeof h < h.size) break;
      // The worker's record is the log line, written by our own code and
      // framed, so it is passed on without parsing it again (a parse and
      // dump cost the parent about 20 us per item on the bunny's record).
      std::string text = w.buffer.substr(sizeof h, h.size);
      w.buffer.erase(0, sizeof h + h.size);
      if (h.last) w.retiring = true;
      if (!w.busy()) continue;  // nothing asked: ignore
      const Item* it = todo[w.queue.front()];
      w.queue.pop_front();
      w.start = Clock::now();  // the next queued item starts now
      if (h.last && w.busy()) {
        // It exits after this answer: what was queued behind runs elsewhere.
        requeued.insert(requeued.begin(), w.queue.begin(), w.queue.end());
        w.queue.clear();
      }
      if (text.size() < 2 || text.front() != '{' || text.back() != '}' ||
          text.find('\n') != std::string::npos) {
        error_record(*it, "worker sent a malformed result");
        continue;
      }
      record_line(h.ok ? "ok" : "error", std::move(text));
    }
  };

  auto reap = [&](pid_t pid, int wstatus, const rusage& ru) {
    auto found = workers.find(pid);
    if (found == workers.end()) return;
    Worker w = std::move(found->second);
    workers.erase(found);
    if (w.to >= 0) ::close(w.to);
    // The writer is gone: drain what is left in the pipe.
    if (w.from >= 0) {
      char buf[65536];
      for (;;) {
        const ssize_t n = ::read(w.from, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        w.buffer.append(buf, static_cast<std::size_t>(n));
      }
      ::close(w.from);
    }
    if (!w.timed_out) take_frames(w);
    if (!w.busy()) return;  // an idle worker that ended (retired): nothing lost
    // The items queued behind the running one never started: they go back
    // to the queue (a stopping run does not hand them out again).
    const std::size_t head = w.queue.front();
    w.queue.pop_front();
    requeued.insert(requeued.begin(), w.queue.begin(), w.queue.end());
    const bool by_signal = WIFSIGNALED(wstatus);
    const int sig = by_signal ? WTERMSIG(wstatus) : 0;
    // Stopping and the worker saw the stop flag before starting its next
    // item, or was killed from outside (e.g. the whole process group got the
    // signal): record nothing, --resume will run the item.
    if (seen_signals > 0 && !w.timed_out &&
        ((WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == kExitStopped) || sig == SIGINT ||
         sig == SIGTERM || sig == SIGKILL))
      return;
    Json r = base_record(*todo[head]);
    if (w.timed_out) {
      r["status"] = "timeout";
      char msg[96];
      std::snprintf(msg, sizeof msg, "timed out after %g s (killed)", o.timeout);
      r["error"] = msg;
    } else if (by_signal) {
      r["error"] = "killed by " + signal_name(sig) + (WCOREDUMP(wstatus) ? " (core dumped)" : "");
    } else {
      r["error"] = "child exited with code " + std::to_string(WEXITSTATUS(wstatus)) +
                   " without a result";
    }
    r["seconds"] = Json{{"total", since(w.start)}};
    r["peak_rss_bytes"] = static_cast<std::int64_t>(ru.ru_maxrss) * 1024;  // Linux: KiB
    record(std::move(r));
  };

  // Hand out items to idle workers, forking workers up to `jobs`.
  auto dispatch = [&]() {
    while (!requeued.empty() || next < todo.size()) {
      const bool from_queue = !requeued.empty();
      const std::size_t pos = from_queue ? requeued.front() : next;
      const Item* it = todo[pos];
      if (!it->error.empty()) {  // malformed manifest line: nothing to run
        from_queue ? requeued.pop_front() : void(++next);
        Json r = base_record(*it);
        r["error"] = it->error;
        record(std::move(r));
        continue;
      }
      // An idle worker first, then a new one (up to --jobs), then a place
      // in a running worker's queue.
      auto open = [](const Worker& w) { return !w.retiring && w.to >= 0 && w.from >= 0; };
      pid_t pid = -1;
      for (const auto& [p, w] : workers)
        if (!w.busy() && open(w)) {
          pid = p;
          break;
        }
      std::size_t live = 0;
      for (const auto& [p, w] : workers) live += !w.retiring;
      if (pid < 0 && static_cast<int>(live) >= jobs) {
        std::size_t shortest = depth;
        for (const auto& [p, w] : workers)
          if (open(w) && !w.timed_out && w.queue.size() < shortest) {
            pid = p;
            shortest = w.queue.size();
          }
      }
      if (pid < 0 && static_cast<int>(live) < jobs) {
        pid = spawn();
        if (pid < 0) {
          from_queue ? requeued.pop_front() : void(++next);
          error_record(*it, std::string("fork: ") + std::strerror(errno));
          continue;
        }
      }
      if (pid < 0) return;  // every worker is busy
      from_queue ? requeued.pop_front() : void(++next);
      Worker& w = workers[pid];
      const auto p32 = static_cast<std::uint32_t>(pos);
      if (!write_all(w.to, std::string(reinterpret_cast<const char*>(&p32), sizeof p32))) {
        // The worker died while idle (EPIPE): retire it, the item goes to another.
        ::close(w.to);
        w.to = -1;
        w.retiring = true;
        ::kill(pid, SIGKILL);
        requeued.push_front(pos);
        continue;
      }
      if (!w.busy()) {
        w.start = Clock::now();
        w.timed_out = false;
      }
      w.queue.push_back(pos);
    }
  };

  while (true) {
    if (static_cast<int>(g_signals) != seen_signals) {
      seen_signals = g_signals;
      std::size_t busy = 0;
      for (const auto& [pid, w] : workers) busy += w.busy();
      if (stop_flag) stop_flag->store(1, std::memory_order_release);
      if (seen_signals == 1) {
        std::fprintf(stderr, "%shmesh batch: %s: no new items; waiting for %zu running (send it "
                     "again to abandon them)\n", ::isatty(STDERR_FILENO) ? "\n" : "",
                     signal_name(g_last_signal).c_str(), busy);
      } else {
        for (const auto& [pid, w] : workers) ::kill(pid, SIGKILL);
      }
    }
    if (seen_signals == 0) dispatch();
    const bool busy = std::any_of(workers.begin(), workers.end(),
                                  [](const auto& kv) { return kv.second.busy(); });
    const bool more = seen_signals == 0 && (next < todo.size() || !requeued.empty());
    if (!busy && !more) break;

    // Retiring workers get no more input: closing it ends them once idle.
    for (auto& [pid, w] : workers)
      if (w.retiring && !w.busy() && w.to >= 0) {
        ::close(w.to);
        w.to = -1;
      }

    // Wait for output, a worker's end, a signal, a deadline or a progress tick.
    int wait_ms = 1000;
    if (o.timeout > 0) {
      for (const auto& [pid, w] : workers) {
        if (!w.busy() || w.timed_out) continue;
        const double left = o.timeout - since(w.start);
        wait_ms = std::min(wait_ms, std::max(0, static_cast<int>(std::ceil(left * 1000))));
      }
    }
    std::vector<pollfd> pfds;
    std::vector<pid_t> pids;
    pfds.push_back({wake[0], POLLIN, 0});
    for (const auto& [pid, w] : workers)
      if (w.from >= 0) {
        pfds.push_back({w.from, POLLIN, 0});
        pids.push_back(pid);
      }
    const int n = ::poll(pfds.data(), pfds.size(), wait_ms);
    if (n < 0 && errno != EINTR) throw Failure(std::string("poll: ") + std::strerror(errno));
    if (n > 0) {
      if (pfds[0].revents) {
        char buf[64];
        while (::read(wake[0], buf, sizeof buf) > 0) {
        }
      }
      for (std::size_t i = 1; i < pfds.size(); ++i) {
        if (!pfds[i].revents) continue;
        Worker& w = workers[pids[i - 1]];
        char buf[65536];
        const ssize_t got = ::read(w.from, buf, sizeof buf);
        if (got > 0) {
          w.buffer.append(buf, static_cast<std::size_t>(got));
          if (!w.timed_out) take_frames(w);
        } else if (got == 0 || errno != EINTR) {
          ::close(w.from);  // EOF: the worker is exiting; wait4 below reaps it
          w.from = -1;
        }
      }
    }
    if (o.timeout > 0)
      for (auto& [pid, w] : workers)
        if (w.busy() && !w.timed_out && since(w.start) >= o.timeout) {
          ::kill(pid, SIGKILL);
          w.timed_out = true;
        }
    // Reap every worker that has ended. One whose pipe hit EOF is about to
    // end, so wait for it rather than spin.
    for (;;) {
      int wstatus = 0;
      rusage ru{};
      const bool eof_pending = std::any_of(workers.begin(), workers.end(),
                                           [](const auto& kv) { return kv.second.from < 0; });
      const pid_t pid = ::wait4(-1, &wstatus, eof_pending ? 0 : WNOHANG, &ru);
      if (pid < 0 && errno == EINTR) break;
      if (pid <= 0) break;
      reap(pid, wstatus, ru);
    }
    progress.update(finished, failed);
  }

  // Every item is done (or the run was interrupted): close the workers' input,
  // which ends them, and reap them.
  for (auto& [pid, w] : workers)
    if (w.to >= 0) {
      ::close(w.to);
      w.to = -1;
    }
  while (!workers.empty()) {
    int wstatus = 0;
    rusage ru{};
    const pid_t pid = ::wait4(-1, &wstatus, 0, &ru);
    if (pid < 0 && errno == EINTR) continue;
    if (pid < 0) break;
    reap(pid, wstatus, ru);
  }

  progress.end_line(finished, failed);
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  sigaction(SIGPIPE, &old_pipe, nullptr);
  ::close(wake[0]);
  ::close(wake[1]);
  g_wake_fd = -1;
  if (stop_flag) ::munmap(shared, sizeof(std::atomic<int>));
  const bool closed_ok = ::close(log_fd) == 0;

  const double el = progress.elapsed();
  std::fprintf(stderr,
               "hmesh batch: %zu of %zu items: %zu ok, %zu error, %zu timeout in %.1f s "
               "(%.1f items/s)%s\n",
               finished, todo.size(), n_ok, n_error, n_timeout, el, el > 0 ? finished / el : 0.0,
               skipped ? (", " + std::to_string(skipped) + " skipped (--resume)").c_str() : "");
  if (log_failed || !closed_ok) throw Failure("cannot write log " + o.log);
  if (seen_signals > 0) {
    std::fprintf(stderr, "hmesh batch: interrupted; %zu items not run (use --resume)\n",
                 todo.size() - finished);
    return 128 + g_last_signal;
  }
  return failed ? kExitFailure : kExitOk;
}

}  // namespace hmesh::cli
