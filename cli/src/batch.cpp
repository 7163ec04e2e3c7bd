// hmesh batch MANIFEST --log RESULTS.jsonl: run operations on many mesh files,
// one JSON line per item in the log.
//
// Every item runs in a forked child process, so a crash, an out-of-memory or a
// hang in one file costs one log line, never the night. The child writes its
// result as one JSON object to a pipe and _exit()s; the parent (one thread,
// poll + wait4) reads the pipes, enforces --timeout with SIGKILL, takes peak
// memory from the child's rusage and appends one line per finished item to the
// log with a single write(), so an interrupted run leaves only complete lines.
// The parent never calls the library's parallel code: oneTBB starts its worker
// threads only in children (forking a process that has threads is unsafe).
#include <fcntl.h>
#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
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
    r["info_before"] = info_json(it.input, m, report, load_s);
    for (std::size_t i = 0; i < steps.size(); ++i) {
      const auto& [op, args] = steps[i];
      t = Clock::now();
      try {
        op->run(m, args);
      } catch (const std::bad_alloc&) {
        throw;
      } catch (const std::exception& e) {
        throw Failure("operation " + std::to_string(i + 1) + " (" + it.ops[i] +
                      ") failed: " + e.what());
      }
      op_times.push_back(Json{{"op", it.ops[i]}, {"seconds", since(t)}});
    }
    r["info_after"] = info_json(it.output.empty() ? it.input : it.output, m, report, load_s);
    if (!it.output.empty()) {
      t = Clock::now();
      const auto parent = std::filesystem::path(it.output_path).parent_path();
      std::error_code ec;  // a failure here shows up as save's error
      if (!parent.empty()) std::filesystem::create_directories(parent, ec);
      save_output(it.output_path, m);
      seconds["save"] = since(t);
    }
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

struct Running {
  const Item* item = nullptr;
  int fd = -1;
  std::string buffer;
  Clock::time_point start;
  bool timed_out = false;
};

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

  Progress progress(todo.size(), ::isatty(STDERR_FILENO) != 0);
  if (skipped)
    std::fprintf(stderr, "hmesh batch: %zu items already in %s, %zu to run\n", skipped,
                 o.log.c_str(), todo.size());
  std::map<pid_t, Running> running;
  std::size_t next = 0, finished = 0, failed = 0, n_ok = 0, n_error = 0, n_timeout = 0;
  bool log_failed = false;
  int seen_signals = 0;

  auto record = [&](Json r) {
    const std::string status = r["status"].get<std::string>();
    ++finished;
    if (status == "ok") ++n_ok;
    else if (status == "timeout") ++n_timeout, ++failed;
    else ++n_error, ++failed;
    if (!write_all(log_fd, r.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n"))
      log_failed = true;
    progress.update(finished, failed);
  };

  auto start = [&](const Item* it) {
    if (!it->error.empty()) {  // malformed manifest line: nothing to run
      Json r = base_record(*it);
      r["error"] = it->error;
      record(std::move(r));
      return;
    }
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) {
      Json r = base_record(*it);
      r["error"] = std::string("pipe: ") + std::strerror(errno);
      record(std::move(r));
      return;
    }
    std::fflush(stderr);
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(fds[0]);
      ::close(fds[1]);
      Json r = base_record(*it);
      r["error"] = std::string("fork: ") + std::strerror(errno);
      record(std::move(r));
      return;
    }
    if (pid == 0) {
      // Child: terminal signals are the parent's business (it lets running
      // items finish on the first one).
      ::signal(SIGINT, SIG_IGN);
      ::signal(SIGTERM, SIG_IGN);
      ::close(fds[0]);
      ::close(wake[0]);
      ::close(wake[1]);
      ::close(log_fd);
      for (const auto& [p, run] : running) ::close(run.fd);
      // The child lives for one item: never hand memory back to the kernel
      // (each brk shrink or munmap is a TLB flush, the main cost of a small item).
      ::mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
      if (threads >= 0) set_num_threads(threads);
      std::string out;
      try {
        out = run_item(*it, registry).dump(-1, ' ', false, Json::error_handler_t::replace);
      } catch (...) {
        ::_exit(3);
      }
      ::_exit(write_all(fds[1], out) ? 0 : 4);  // _exit: no atexit, no TBB teardown
    }
    ::close(fds[1]);
    Running r;
    r.item = it;
    r.fd = fds[0];
    r.start = Clock::now();
    running.emplace(pid, std::move(r));
  };

  auto reap = [&](pid_t pid, int wstatus, const rusage& ru) {
    auto found = running.find(pid);
    if (found == running.end()) return;
    Running run = std::move(found->second);
    running.erase(found);
    // The writer is gone: drain what is left in the pipe.
    if (run.fd >= 0) {
      char buf[65536];
      for (;;) {
        const ssize_t n = ::read(run.fd, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        run.buffer.append(buf, static_cast<std::size_t>(n));
      }
      ::close(run.fd);
    }
    const bool by_signal = WIFSIGNALED(wstatus);
    const int sig = by_signal ? WTERMSIG(wstatus) : 0;
    // Stopping and the child was killed from outside (e.g. the whole process
    // group got the signal): record nothing, --resume will run it.
    if (seen_signals > 0 && !run.timed_out &&
        (sig == SIGINT || sig == SIGTERM || sig == SIGKILL))
      return;
    Json r;
    if (run.timed_out) {
      r = base_record(*run.item);
      r["status"] = "timeout";
      char msg[96];
      std::snprintf(msg, sizeof msg, "timed out after %g s (killed)", o.timeout);
      r["error"] = msg;
      r["seconds"] = Json{{"total", since(run.start)}};
    } else if (by_signal) {
      r = base_record(*run.item);
      r["error"] = "killed by " + signal_name(sig) + (WCOREDUMP(wstatus) ? " (core dumped)" : "");
      r["seconds"] = Json{{"total", since(run.start)}};
    } else {
      r = Json::parse(run.buffer, nullptr, false);
      if (!r.is_object() || !r.contains("status")) {
        r = base_record(*run.item);
        r["error"] = "child exited with code " + std::to_string(WEXITSTATUS(wstatus)) +
                     " without a result";
        r["seconds"] = Json{{"total", since(run.start)}};
      }
    }
    r["peak_rss_bytes"] = static_cast<std::int64_t>(ru.ru_maxrss) * 1024;  // Linux: KiB
    record(std::move(r));
  };

  while (true) {
    if (static_cast<int>(g_signals) != seen_signals) {
      seen_signals = g_signals;
      if (seen_signals == 1) {
        std::fprintf(stderr, "%shmesh batch: %s: no new items; waiting for %zu running (send it "
                     "again to abandon them)\n", ::isatty(STDERR_FILENO) ? "\n" : "",
                     signal_name(g_last_signal).c_str(), running.size());
      } else {
        for (const auto& [pid, run] : running) ::kill(pid, SIGKILL);
      }
    }
    while (seen_signals == 0 && next < todo.size() && static_cast<int>(running.size()) < jobs)
      start(todo[next++]);
    if (running.empty()) break;

    // Wait for output, a child's end, a signal, a deadline or a progress tick.
    int wait_ms = 1000;
    if (o.timeout > 0) {
      for (const auto& [pid, run] : running) {
        if (run.timed_out) continue;
        const double left = o.timeout - since(run.start);
        wait_ms = std::min(wait_ms, std::max(0, static_cast<int>(std::ceil(left * 1000))));
      }
    }
    std::vector<pollfd> pfds;
    std::vector<pid_t> pids;
    pfds.push_back({wake[0], POLLIN, 0});
    for (const auto& [pid, run] : running)
      if (run.fd >= 0) {
        pfds.push_back({run.fd, POLLIN, 0});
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
        Running& run = running[pids[i - 1]];
        char buf[65536];
        const ssize_t got = ::read(run.fd, buf, sizeof buf);
        if (got > 0) {
          run.buffer.append(buf, static_cast<std::size_t>(got));
        } else if (got == 0 || errno != EINTR) {
          ::close(run.fd);  // EOF: the child is exiting; wait4 below reaps it
          run.fd = -1;
        }
      }
    }
    if (o.timeout > 0)
      for (auto& [pid, run] : running)
        if (!run.timed_out && since(run.start) >= o.timeout) {
          ::kill(pid, SIGKILL);
          run.timed_out = true;
        }
    // Reap every child that has ended. A child whose pipe hit EOF is about to
    // end, so wait for it rather than spin.
    for (;;) {
      int wstatus = 0;
      rusage ru{};
      const bool eof_pending = std::any_of(running.begin(), running.end(),
                                           [](const auto& kv) { return kv.second.fd < 0; });
      const pid_t pid = ::wait4(-1, &wstatus, eof_pending ? 0 : WNOHANG, &ru);
      if (pid < 0 && errno == EINTR) break;
      if (pid <= 0) break;
      reap(pid, wstatus, ru);
    }
    progress.update(finished, failed);
  }

  progress.end_line(finished, failed);
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  ::close(wake[0]);
  ::close(wake[1]);
  g_wake_fd = -1;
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
