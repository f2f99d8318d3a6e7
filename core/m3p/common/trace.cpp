#include "m3p/common/trace.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string_view>
#include <tuple>

namespace m3p::trace {

namespace {

using Clock = std::chrono::steady_clock;

struct ThreadBuffer {
  int thread = 0;
  std::uint64_t generation = 0;  // the recording this buffer's events belong to
  std::vector<Event> events;
};

std::atomic<bool> g_enabled{false};
std::mutex g_mutex;
std::vector<std::unique_ptr<ThreadBuffer>> g_buffers;  // guarded by g_mutex
std::uint64_t g_generation = 0;                         // guarded by g_mutex; read by threads at first use
Clock::time_point g_origin;

thread_local ThreadBuffer* t_buffer = nullptr;
thread_local std::vector<const char*> t_phases;
thread_local int t_task_depth = 0;  // tasks open on this thread: an executor call inside a task is part of it

ThreadBuffer* Buffer() {
  if (t_buffer == nullptr) {
    std::lock_guard<std::mutex> lock(g_mutex);
    auto b = std::make_unique<ThreadBuffer>();
    b->thread = static_cast<int>(g_buffers.size());
    b->generation = g_generation;
    t_buffer = b.get();
    g_buffers.push_back(std::move(b));
  }
  return t_buffer;
}

double NowUs() { return std::chrono::duration<double, std::micro>(Clock::now() - g_origin).count(); }

void AppendEscaped(std::string* out, const char* s) {
  for (; *s; ++s) {
    const char c = *s;
    if (c == '"' || c == '\\') {
      out->push_back('\\');
      out->push_back(c);
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      *out += buf;
    } else {
      out->push_back(c);
    }
  }
}

}  // namespace

void Start() {
  std::lock_guard<std::mutex> lock(g_mutex);
  ++g_generation;
  for (auto& b : g_buffers) {
    b->events.clear();
    b->generation = g_generation;
  }
  g_origin = Clock::now();
  g_enabled.store(true, std::memory_order_release);
}

std::vector<Event> Stop() {
  g_enabled.store(false, std::memory_order_release);
  std::lock_guard<std::mutex> lock(g_mutex);
  std::vector<Event> out;
  for (auto& b : g_buffers) {
    if (b->generation == g_generation) out.insert(out.end(), b->events.begin(), b->events.end());
    b->events.clear();
  }
  std::sort(out.begin(), out.end(), [](const Event& a, const Event& b) {
    return std::make_tuple(a.begin_us, a.thread, -a.end_us) < std::make_tuple(b.begin_us, b.thread, -b.end_us);
  });
  return out;
}

bool Enabled() { return g_enabled.load(std::memory_order_relaxed); }

const char* CurrentPhase() { return t_phases.empty() ? "" : t_phases.back(); }

Span::Span(const char* name, const char* category) {
  if (!g_enabled.load(std::memory_order_relaxed)) return;
  phase_ = std::string_view(category) == "phase";
  if (!phase_ && t_task_depth > 0) return;
  on_ = true;
  if (!phase_) ++t_task_depth;
  e_.name = name;
  e_.category = category;
  if (phase_) t_phases.push_back(name);
  e_.begin_us = NowUs();
}

Span& Span::Arg(const char* key, long long value) {
  if (on_ && e_.nargs < 4) {
    e_.arg_names[e_.nargs] = key;
    e_.arg_values[e_.nargs] = value;
    ++e_.nargs;
  }
  return *this;
}

Span::~Span() {
  if (!on_) return;
  e_.end_us = NowUs();
  if (phase_ && !t_phases.empty()) t_phases.pop_back();
  if (!phase_) --t_task_depth;
  ThreadBuffer* b = Buffer();
  e_.thread = b->thread;
  // A span that began in a recording that has since stopped is dropped with it.
  if (g_enabled.load(std::memory_order_relaxed)) b->events.push_back(e_);
}

std::string ToChromeJson(const std::vector<Event>& events, const std::string& metadata) {
  std::string out = "{\"displayTimeUnit\":\"ms\",\"traceEvents\":[";
  int threads = 0;
  for (const Event& e : events) threads = std::max(threads, e.thread + 1);
  bool first = true;
  char buf[128];
  for (int t = 0; t < threads; ++t) {
    std::snprintf(buf, sizeof buf,
                  "%s\n{\"ph\":\"M\",\"pid\":1,\"tid\":%d,\"name\":\"thread_name\",\"args\":{\"name\":\"thread %d\"}}",
                  first ? "" : ",", t, t);
    out += buf;
    first = false;
  }
  for (const Event& e : events) {
    out += first ? "\n{\"name\":\"" : ",\n{\"name\":\"";
    first = false;
    AppendEscaped(&out, e.name);
    out += "\",\"cat\":\"";
    AppendEscaped(&out, e.category);
    std::snprintf(buf, sizeof buf, "\",\"ph\":\"X\",\"pid\":1,\"tid\":%d,\"ts\":%.3f,\"dur\":%.3f", e.thread, e.begin_us,
                  e.duration_us());
    out += buf;
    if (e.nargs > 0) {
      out += ",\"args\":{";
      for (int k = 0; k < e.nargs; ++k) {
        out += k ? ",\"" : "\"";
        AppendEscaped(&out, e.arg_names[k]);
        std::snprintf(buf, sizeof buf, "\":%lld", e.arg_values[k]);
        out += buf;
      }
      out += "}";
    }
    out += "}";
  }
  out += "\n]";
  if (!metadata.empty()) out += ",\"otherData\":" + metadata;
  out += "}\n";
  return out;
}

}  // namespace m3p::trace
