// `--json` of `run`, `reproduce serial` and `reproduce parallel`: stdout carries only
// JSON objects, one per line (docs/config.md, "JSON lines"):
//   {"type":"iteration","iteration":3,"beta":6,"max_abs_e_rad":[..],
//    "max_abs_edot_rad_s":[..],"rms_e_rad":[..],"wall_s":0.0123}   one per iteration
//   {"type":"summary","exit_code":0,"status":"ok","cause":"","iterations":9,"wall_s":1.2}
// The summary is the last line of every run that got past argument parsing, failed or
// not. Numbers are printed with %.17g (they read back to the same double); a value that
// is not finite is printed as null (JSON has no NaN or infinity).
//
// begin() takes stdout for the stream and points file descriptor 1 at /dev/null, so
// that no human-readable line printed anywhere (tables, progress, counters) can end up
// between the JSON lines; errors and warnings still go to stderr. Not on any tick path:
// it formats after each iteration.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>

#include "aslpd/executive.hpp"

namespace aslpd::cli {

class JsonLines {
 public:
  JsonLines() = default;
  JsonLines(const JsonLines&) = delete;
  JsonLines& operator=(const JsonLines&) = delete;
  ~JsonLines() {
    if (out_ != nullptr) std::fclose(out_);
  }

  // False (and inactive) if stdout cannot be taken over.
  bool begin() {
    std::fflush(stdout);
    const int json_fd = ::dup(STDOUT_FILENO);
    if (json_fd < 0) return false;
    const int null_fd = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (null_fd < 0 || ::dup2(null_fd, STDOUT_FILENO) < 0) {
      if (null_fd >= 0) ::close(null_fd);
      ::close(json_fd);
      return false;
    }
    ::close(null_fd);
    out_ = ::fdopen(json_fd, "w");
    return out_ != nullptr;
  }
  bool active() const { return out_ != nullptr; }

  // The first cause given is kept: it is the one that ended the run.
  void cause(const std::string& text) {
    if (cause_.empty()) cause_ = text;
  }
  void clear_cause() { cause_.clear(); }

  void iteration(const IterationReport& r, double wall_s, const char* variant = nullptr) {
    if (out_ == nullptr) return;
    std::fprintf(out_, "{\"type\":\"iteration\"");
    if (variant != nullptr) {
      std::fprintf(out_, ",\"variant\":");
      string(variant);
    }
    std::fprintf(out_, ",\"iteration\":%d,\"beta\":", r.iteration);
    number(r.beta);
    const int n = r.metrics.joints;
    list("max_abs_e_rad", n, [&](int i) { return r.metrics.max_abs_e_rad[i]; });
    list("max_abs_edot_rad_s", n, [&](int i) { return r.metrics.max_abs_edot_rad_s[i]; });
    list("rms_e_rad", n, [&](int i) { return r.metrics.rms_e_rad(i); });
    // The production loop (issue 20): overruns and the latest wake (paced; 0 otherwise),
    // held stale ticks, and whether the iteration was committed to the feedforward store.
    std::fprintf(out_, ",\"overruns\":%lld,\"max_wake_late_ns\":%lld,\"stale_ticks\":%lld,"
                 "\"committed\":%s",
                 static_cast<long long>(r.overruns), static_cast<long long>(r.max_wake_late_ns),
                 static_cast<long long>(r.stale_ticks), r.committed ? "true" : "false");
    std::fprintf(out_, ",\"wall_s\":");
    number(wall_s);
    std::fprintf(out_, "}\n");
    std::fflush(out_);
    ++iterations_;
  }

  void summary(int exit_code, double wall_s) {
    if (out_ == nullptr) return;
    std::fprintf(out_, "{\"type\":\"summary\",\"exit_code\":%d,\"status\":", exit_code);
    string(status(exit_code));
    std::fprintf(out_, ",\"cause\":");
    string(cause_.c_str());
    std::fprintf(out_, ",\"iterations\":%d,\"wall_s\":", iterations_);
    number(wall_s);
    std::fprintf(out_, "}\n");
    std::fflush(out_);
  }

  static const char* status(int exit_code) {
    switch (exit_code) {
      case 0:
        return "ok";
      case 1:
        return "io-error";
      case 2:
        return "config-error";
      case 3:
        return "fault";
      case 4:
        return "bus-unavailable";
      case 5:
        return "safe-stop-unconfirmed";
      case 6:
        return "realtime-refused";
      default:
        return exit_code > 128 ? "signal" : "error";
    }
  }

 private:
  void number(double v) {
    if (std::isfinite(v)) {
      std::fprintf(out_, "%.17g", v);
    } else {
      std::fprintf(out_, "null");
    }
  }
  template <class F>
  void list(const char* key, int n, F value) {
    std::fprintf(out_, ",\"%s\":[", key);
    for (int i = 0; i < n; ++i) {
      if (i > 0) std::fputc(',', out_);
      number(value(i));
    }
    std::fputc(']', out_);
  }
  void string(const char* s) {
    std::fputc('"', out_);
    for (; *s != '\0'; ++s) {
      const auto c = static_cast<unsigned char>(*s);
      if (c == '"' || c == '\\') {
        std::fputc('\\', out_);
        std::fputc(c, out_);
      } else if (c == '\n') {
        std::fputs("\\n", out_);
      } else if (c < 0x20) {
        std::fprintf(out_, "\\u%04x", c);
      } else {
        std::fputc(c, out_);
      }
    }
    std::fputc('"', out_);
  }

  std::FILE* out_ = nullptr;
  std::string cause_;
  int iterations_ = 0;
};

// Runs `body(json)` with the JSON stream taken over when `enabled`, and ends the stream
// with the summary (exit code, cause, wall time). Exit 1 if stdout cannot be taken.
template <class Body>
int run_with_json(bool enabled, Body body) {
  JsonLines json;
  if (enabled && !json.begin()) {
    std::fprintf(stderr, "aslpd: error: --json: cannot take over stdout\n");
    return 1;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = body(json);
  json.summary(rc, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return rc;
}

}  // namespace aslpd::cli
